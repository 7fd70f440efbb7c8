//! Reading a results file: one JSON record per line, each checked to be a
//! run of this program whose scene still means what it meant.

use super::*;

/// One complete line of a results file.
#[derive(Clone, Debug)]
pub struct Run {
    /// Its line number in the file (from 1).
    pub line: usize,
    pub key: String,
    /// The line exactly as it is in the file, without its newline: a
    /// rewrite copies it byte for byte.
    pub text: String,
    pub value: Value,
}

/// What a results file holds.
#[derive(Debug, Default)]
pub struct Results {
    /// Every complete run, in file order.
    pub runs: Vec<Run>,
    /// Byte length of the runs.
    pub complete_len: u64,
    /// An incomplete last line (no newline, not a whole record), as a run
    /// killed while writing leaves it: its line number and length in bytes.
    /// It is not a run.
    pub torn: Option<(usize, u64)>,
    /// The last run is a whole record without its final newline: it is a
    /// run (in `runs`), and the newline must be added before appending.
    pub unterminated: bool,
}

impl Results {
    pub fn keys(&self) -> std::collections::HashSet<&str> {
        self.runs.iter().map(|r| r.key.as_str()).collect()
    }
}

/// Why a line is not a run record, or `None` when it is one: a JSON object
/// with a 32-hex-digit `key`, a `granrec_version` and the `scene`.
pub(super) fn not_a_record(v: &Value) -> Option<&'static str> {
    let Some(o) = v.as_object() else {
        return Some("not a JSON object");
    };
    let key_ok = o
        .get("key")
        .and_then(Value::as_str)
        .is_some_and(|k| k.len() == 32 && k.bytes().all(|b| b.is_ascii_hexdigit()));
    if !key_ok {
        return Some("no granrec run key");
    }
    if !o.get("granrec_version").is_some_and(Value::is_string) {
        return Some("no granrec_version");
    }
    if !o.get("scene").is_some_and(Value::is_object) {
        return Some("no scene");
    }
    None
}

/// Why a run record cannot be read as the scene it names, or `None`: a run
/// of contact dynamics (`cd`, `ca-relax`) by granrec 0.1, where the step
/// solver's default was `nlgs`. Keys at their defaults are left out of the
/// scene and its key, so such a record's key and scene now name a `newton`
/// run (0.2 made it the default, issue #11): it would be taken for one. The
/// old records are not rewritten: the user sweeps them again into a new
/// file.
pub(super) fn stale_default(v: &Value) -> Option<String> {
    let version = v["granrec_version"].as_str()?;
    let method = v["scene"]["method"].as_str().unwrap_or("ca");
    (version.starts_with("0.1.") && method != "ca").then(|| {
        format!(
            "a {method} run of granrec {version}, whose CD solver defaulted to nlgs (since 0.2: \
             newton); sweep it again into a new results file"
        )
    })
}

/// Why a sweep with CD runs cannot append to a file holding this record,
/// or `None`: a run of contact dynamics (`cd`, `ca-relax`) by another minor
/// version of granrec. CD's defaults change only between minor versions
/// (0.2: the Newton solver; 0.3: the projection's rules), and a key leaves
/// defaults out, so an old run of a scene has this version's key: resumed,
/// the sweep would take it for done, and the file would mix the two
/// versions' CD runs. Such a record is still read as what it is (`figures`,
/// `merge`), and a sweep of CA runs alone still appends to its file.
pub(super) fn other_cd_version(v: &Value) -> Option<String> {
    let version = v["granrec_version"].as_str()?;
    let method = v["scene"]["method"].as_str().unwrap_or("ca");
    let minor = |x: &str| x.split('.').take(2).collect::<Vec<_>>().join(".");
    let ours = env!("CARGO_PKG_VERSION");
    (method != "ca" && minor(version) != minor(ours)).then(|| {
        format!(
            "a {method} run of granrec {version}, whose CD defaults differ from {ours}'s: this \
             sweep's CD runs would be mixed with it or take it for done; sweep them into a new \
             results file"
        )
    })
}

/// Reads a results file. Every complete line must be a granrec run record:
/// anything else (another program's file, a corrupt line anywhere) is an
/// error naming the file and the line, and the file is not touched. A last
/// line without a newline that is a whole run record is a run
/// (`unterminated`); only one that is not JSON but begins like a record,
/// after at least one complete run, is taken for a line torn by an
/// interrupted run (`torn`). A file that does not exist is empty. A CD run
/// of granrec 0.1 is refused too (`stale_default`).
pub fn read_results(path: &Path) -> Result<Results> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Results::default()),
        Err(e) => return Err(e).with_context(|| format!("cannot read results {}", path.display())),
    };
    read_results_from(f, path)
}

pub(super) fn read_results_from(mut f: std::fs::File, path: &Path) -> Result<Results> {
    let name = path.display();
    // A clone of a file open elsewhere shares its offset: read from the start.
    f.seek(std::io::SeekFrom::Start(0))
        .with_context(|| format!("reading {name}"))?;
    ensure!(
        !f.metadata().is_ok_and(|m| m.is_dir()),
        "results file {name} is a directory"
    );
    let mut reader = std::io::BufReader::new(f);
    let mut out = Results::default();
    let mut buf = Vec::new();
    for line in 1.. {
        buf.clear();
        let n = reader
            .read_until(b'\n', &mut buf)
            .with_context(|| format!("reading {name}"))?;
        if n == 0 {
            break;
        }
        let complete = buf.last() == Some(&b'\n');
        let text = std::str::from_utf8(if complete { &buf[..n - 1] } else { &buf });
        let json = text
            .map_err(|_| "not UTF-8".to_string())
            .and_then(|t| serde_json::from_str::<Value>(t).map_err(|e| e.to_string()));
        // A prefix of a JSON object is never JSON: a last line that parses
        // was not torn, and is judged as any other line.
        if !complete && json.is_err() {
            ensure!(
                !out.runs.is_empty(),
                "{name} is not a granrec results file: it holds no complete run, only an \
                 incomplete line (if a sweep was killed while writing its first run, remove \
                 the file to start again)"
            );
            ensure!(
                buf.starts_with(b"{"),
                "{name} line {line}: not a granrec run record (an incomplete last line that is \
                 not JSON); the file is left as it is"
            );
            out.torn = Some((line, n as u64));
            break;
        }
        let parsed = json.and_then(|v| match not_a_record(&v) {
            None => Ok(v),
            Some(why) => Err(why.to_string()),
        });
        if let Some(why) = parsed.as_ref().ok().and_then(stale_default) {
            bail!("{name} line {line}: {why}; the file is left as it is");
        }
        match parsed {
            Ok(value) => {
                let key = value["key"].as_str().unwrap_or_default().to_string();
                out.runs.push(Run {
                    line,
                    key,
                    text: text.unwrap_or_default().to_string(),
                    value,
                });
                out.complete_len += n as u64;
                out.unterminated = !complete;
            }
            Err(why) if out.runs.is_empty() => {
                bail!(
                    "{name} is not a granrec results file: line {line} is not a run record ({why})"
                )
            }
            Err(why) => {
                bail!(
                    "{name} line {line}: not a granrec run record ({why}); the file is left as it is"
                )
            }
        }
    }
    Ok(out)
}
