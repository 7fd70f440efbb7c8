//! Sweeps: methods × critical angles × seeds, run in parallel, each finished
//! run appended at once to a JSON-lines results file.
//!
//! A results file is append-only and never destroyed:
//! - Only granrec results files are written to: any complete line that is
//!   not a run record (another program's file, a corrupt line anywhere) is
//!   an error naming the file and the line, and nothing is written.
//! - Resuming: a sweep started again on the same file skips every run whose
//!   key (a SHA-256 of its full scene) is already there. The one line that
//!   may be cut is an incomplete last line (no newline) that is not a run
//!   record, after complete runs, which a sweep killed while writing leaves;
//!   the cut is reported. A last line that is a whole record without its
//!   newline (an editor, `head -c`) is a run: kept, and the newline added.
//! - One writer at a time per file: a sweep, and a merge into an existing
//!   file, hold an advisory lock on it; a second one is refused at once. An
//!   append that fails midway (a full disk) is cut back and stops the sweep.
//! - Canonical order: lines are appended in completion order while the sweep
//!   runs; once every run of the sweep is present the whole file — every run
//!   of every sweep it holds, each line byte for byte — is rewritten sorted
//!   by particles, width, substrate, method, θc, seed and key, through a
//!   temporary file and a rename. An interrupted-and-resumed sweep ends with
//!   the same lines as an uninterrupted one (up to each run's `wall_s`).
//! - Sharding: `--shard i/n` keeps runs whose index ≡ i (mod n), so shards run
//!   as a Slurm job array or under GNU parallel; `granrec merge` combines the
//!   shard files into the canonical file of the whole sweep, and refuses two
//!   different runs under one key.

use crate::app::report;
use crate::deposition;
use crate::scene::{Method, Scene};
use anyhow::{Context, Result, anyhow, bail, ensure};
use rayon::prelude::*;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{BufRead, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The most runs one sweep may list (methods × angles × seeds): a million
/// 1000-disk CA runs take about a quarter of an hour; more is a typo or
/// belongs in shards of separate sweeps.
pub const MAX_RUNS: usize = 1_000_000;

/// A list of critical angles: `a,b,c` or an inclusive range `start:stop:step`.
pub fn parse_angles(spec: &str) -> Result<Vec<f64>> {
    let spec = spec.trim();
    let parse = |s: &str| -> Result<f64> {
        let v: f64 = s
            .trim()
            .parse()
            .with_context(|| format!("--theta-c: `{s}` is not a number"))?;
        ensure!(
            v.is_finite() && (0.0..=90.0).contains(&v),
            "--theta-c: {v} is outside [0, 90] degrees"
        );
        Ok(v)
    };
    let out = if spec.contains(':') {
        let p: Vec<&str> = spec.split(':').collect();
        ensure!(
            p.len() == 3,
            "--theta-c: a range is start:stop:step, got `{spec}`"
        );
        let (a, b, step) = (parse(p[0])?, parse(p[1])?, p[2].trim().parse::<f64>().ok());
        let step = step
            .filter(|s| s.is_finite() && *s > 0.0)
            .with_context(|| format!("--theta-c: the step of `{spec}` must be positive"))?;
        ensure!(a <= b, "--theta-c: empty range `{spec}` (start after stop)");
        // Count before allocating: a tiny step must not become a huge list.
        let n = ((b - a) / step + 1e-9).floor();
        ensure!(
            n < MAX_RUNS as f64,
            "--theta-c: `{spec}` gives {n:.3e} angles, more than a sweep may hold ({MAX_RUNS})"
        );
        (0..=n as usize)
            .map(|k| (a + k as f64 * step).min(b))
            .collect()
    } else {
        spec.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(parse)
            .collect::<Result<Vec<_>>>()?
    };
    ensure!(!out.is_empty(), "--theta-c: no angle in `{spec}`");
    Ok(out)
}

/// Seeds: `N` (seeds 0..N) or a half-open range `A..B`.
pub fn parse_seeds(spec: &str) -> Result<Vec<i64>> {
    let spec = spec.trim();
    let num = |s: &str| -> Result<i64> {
        let v: i64 = s
            .trim()
            .parse()
            .with_context(|| format!("--seeds: `{}` is not an integer", s.trim()))?;
        ensure!(v >= 0, "--seeds: {v} is negative");
        Ok(v)
    };
    let (a, b) = match spec.split_once("..") {
        Some((a, b)) => (num(a)?, num(b)?),
        None => (0, num(spec)?),
    };
    ensure!(
        a < b,
        "--seeds: no seed in `{spec}` (an empty or reversed range)"
    );
    // Count before allocating.
    ensure!(
        (b - a) as u64 <= MAX_RUNS as u64,
        "--seeds: `{spec}` lists {} seeds, more than a sweep may hold ({MAX_RUNS})",
        b - a
    );
    Ok((a..b).collect())
}

/// `i/n` with 0 ≤ i < n.
pub fn parse_shard(spec: &str) -> Result<(usize, usize)> {
    let bad = || anyhow::anyhow!("--shard: expected i/n with 0 <= i < n, got `{spec}`");
    let (i, n) = spec.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Job {
    pub index: usize,
    pub scene: Scene,
    pub key: String,
}

/// The key of a scene: SHA-256 of its canonical TOML.
pub fn scene_key(scene: &Scene) -> String {
    let h = Sha256::digest(scene.to_toml().as_bytes());
    h.iter().take(16).map(|b| format!("{b:02x}")).collect()
}

/// Every run of the sweep, in run order (method, angle, seed): the order of
/// `index`. The same run listed twice (`--theta-c 10,10`, `--methods ca,ca`)
/// is an error, and so is a sweep of more than [`MAX_RUNS`] runs (counted
/// before anything is built).
pub fn jobs(base: &Scene, methods: &[Method], angles: &[f64], seeds: &[i64]) -> Result<Vec<Job>> {
    let total = methods
        .len()
        .saturating_mul(angles.len())
        .saturating_mul(seeds.len());
    ensure!(
        total <= MAX_RUNS,
        "--methods × --theta-c × --seeds: {} × {} × {} = {total} runs, more than a sweep may hold ({MAX_RUNS}); split it into several sweeps",
        methods.len(),
        angles.len(),
        seeds.len()
    );
    let mut out = Vec::with_capacity(total);
    let mut seen = std::collections::HashSet::with_capacity(total);
    for &m in methods {
        for &t in angles {
            for &seed in seeds {
                let mut s = base.clone();
                s.method = m;
                s.theta_c_deg = t;
                s.release.seed = seed;
                s.validate()?;
                let key = scene_key(&s);
                ensure!(
                    seen.insert(key.clone()),
                    "the sweep lists the run {} θc = {t} seed {seed} twice (a repeated --methods or --theta-c value)",
                    m.name()
                );
                out.push(Job {
                    index: out.len(),
                    scene: s,
                    key,
                });
            }
        }
    }
    Ok(out)
}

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
fn not_a_record(v: &Value) -> Option<&'static str> {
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
fn stale_default(v: &Value) -> Option<String> {
    let version = v["granrec_version"].as_str()?;
    let method = v["scene"]["method"].as_str().unwrap_or("ca");
    (version.starts_with("0.1.") && method != "ca").then(|| {
        format!(
            "a {method} run of granrec {version}, whose CD solver defaulted to nlgs (since 0.2: \
             newton); sweep it again into a new results file"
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
/// of granrec 0.1 is refused too ([`stale_default`]).
pub fn read_results(path: &Path) -> Result<Results> {
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Results::default()),
        Err(e) => return Err(e).with_context(|| format!("cannot read results {}", path.display())),
    };
    read_results_from(f, path)
}

fn read_results_from(mut f: std::fs::File, path: &Path) -> Result<Results> {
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

/// What a sweep did.
#[derive(Debug, Default)]
pub struct SweepReport {
    pub total: usize,
    pub skipped: usize,
    pub ran: usize,
    /// Runs of other sweeps found in the file (kept).
    pub others: usize,
    pub canonical: bool,
    /// A torn last line that was cut off: its line number and length.
    pub cut: Option<(usize, u64)>,
    /// The line number of a last run that had no final newline (kept; the
    /// newline was added).
    pub terminated: Option<usize>,
}

/// The results file, open for appending and locked against a second
/// sweep on the same file (advisory lock; released when dropped).
fn open_locked(out: &Path) -> Result<std::fs::File> {
    lock(out, true)
}

/// `out` open for appending (created if `create`) under the advisory lock
/// every writer of a results file takes: sweeps, and merges into an
/// existing file. A file locked by another process is refused at once, not
/// waited for. The lock is released when dropped. (Open for writing even
/// to merge: on NFS an exclusive lock needs it.)
fn lock(out: &Path, create: bool) -> Result<std::fs::File> {
    let name = out.display();
    ensure!(!out.is_dir(), "results file {name} is a directory");
    for _ in 0..10 {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create(create)
            .open(out)
            .with_context(|| format!("cannot write results {name}"))?;
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "another granrec sweep or merge is writing {name} (the file is locked); wait for it to finish or use another --out"
            ),
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(e).with_context(|| format!("cannot lock results {name}"));
            }
        }
        // A sweep that finished meanwhile may have renamed its canonical
        // file over the path: the lock is then on the old file. Try again.
        if same_file(&f, out) {
            return Ok(f);
        }
    }
    bail!("results file {name} keeps being replaced by another process")
}

#[cfg(unix)]
fn same_file(f: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::File, _: &Path) -> bool {
    true
}

/// Runs the jobs not yet in `out`, appending each result as it finishes.
/// The file must be empty, absent or a granrec results file (it may hold
/// other sweeps' runs: they are kept); see [`read_results`].
pub fn run_sweep(
    jobs: &[Job],
    out: &Path,
    progress: bool,
    stop_after: Option<usize>,
) -> Result<SweepReport> {
    // Check the file before creating or locking anything.
    read_results(out)?;
    let mut file = open_locked(out)?;
    let found = read_results_from(file.try_clone()?, out)?;
    let done = found.keys();
    // Cut a torn last line before appending; end a last run that has no
    // newline with one.
    if found.torn.is_some() {
        file.set_len(found.complete_len)
            .with_context(|| format!("cutting the incomplete last line of {}", out.display()))?;
    }
    if found.unterminated {
        append(&mut file, b"\n", out)?;
    }
    let mine: std::collections::HashSet<&str> = jobs.iter().map(|j| j.key.as_str()).collect();
    let pending: Vec<&Job> = jobs
        .iter()
        .filter(|j| !done.contains(j.key.as_str()))
        .collect();
    let pending: Vec<&Job> = match stop_after {
        Some(n) => pending.into_iter().take(n).collect(),
        None => pending,
    };
    let mut report = SweepReport {
        total: jobs.len(),
        skipped: jobs.len() - pending.len(),
        ran: 0,
        others: found
            .runs
            .iter()
            .filter(|r| !mine.contains(r.key.as_str()))
            .count(),
        canonical: false,
        cut: found.torn,
        terminated: found
            .unterminated
            .then(|| found.runs.last().map_or(0, |r| r.line)),
    };
    let bar = indicatif::ProgressBar::new(pending.len() as u64);
    if progress {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("a valid template"),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    // The file, and the error of an append that failed: once there is one,
    // no run starts or is written.
    let writer = Mutex::new((file, None::<anyhow::Error>));
    let poisoned = || anyhow!("a results writer failed");
    let results: Vec<Result<bool>> = pending
        .par_iter()
        .map(|job| {
            if writer.lock().map_err(|_| poisoned())?.1.is_some() {
                return Ok(false);
            }
            let run = deposition::run(&job.scene, &mut ())?;
            let line = record_line(job, &run.into())?;
            let mut w = writer.lock().map_err(|_| poisoned())?;
            let (f, failed) = &mut *w;
            if failed.is_some() {
                return Ok(false);
            }
            if let Err(e) = append(f, line.as_bytes(), out) {
                *failed = Some(e);
                return Ok(false);
            }
            bar.inc(1);
            bar.set_message(format!(
                "{} θc={} seed {}",
                job.scene.method.name(),
                job.scene.theta_c_deg,
                job.scene.seed()
            ));
            Ok(true)
        })
        .collect();
    bar.finish_and_clear();
    let (file, failed) = writer.into_inner().map_err(|_| poisoned())?;
    if let Some(e) = failed {
        return Err(e);
    }
    for r in results {
        if r? {
            report.ran += 1;
        }
    }
    let now = read_results_from(file.try_clone()?, out)?;
    // The canonical rewrite replaces the file this sweep holds locked, and
    // only it: should `out` name another file now (moved away and replaced
    // by a process that ignores the lock), renaming over it would drop that
    // file's runs, and not renaming would lose this one's.
    if !same_file(&file, out) {
        let keep = PathBuf::from(format!("{}.sweep-{}", out.display(), std::process::id()));
        write_canonical(&keep, now.runs, true)?;
        bail!(
            "{} was replaced by another process while this sweep wrote it: left as it is; this \
             sweep's file, every run of it, is now {} (merge the two with granrec merge)",
            out.display(),
            keep.display()
        );
    }
    // Every run of the sweep present: rewrite the whole file, every run of
    // every sweep in it, in canonical order (still under the lock).
    let keys = now.keys();
    if jobs.iter().all(|j| keys.contains(j.key.as_str())) {
        write_canonical(out, now.runs, false)?;
        report.canonical = true;
    }
    drop(file);
    Ok(report)
}

/// Appends `bytes` (whole lines) to the results file, or nothing: should the
/// write fail midway (a full disk, a quota), the file is cut back to its
/// length before it, so that no partial line is left for the next one to
/// follow, and the error is returned.
fn append(f: &mut std::fs::File, bytes: &[u8], out: &Path) -> Result<()> {
    let name = out.display();
    let before = f
        .metadata()
        .with_context(|| format!("appending to {name}"))?
        .len();
    let Err(e) = f.write_all(bytes) else {
        return Ok(());
    };
    // Part of the line may be written: cut it, whatever the error.
    Err(match f.set_len(before) {
        Ok(()) => anyhow!(e).context(format!(
            "appending to {name}; the sweep stopped, the partial line was removed and every run \
             before it is kept"
        )),
        Err(c) => anyhow!(e).context(format!(
            "appending to {name}, and cutting the partial line it left failed too ({c}): the \
             last line of {name} is incomplete"
        )),
    })
}

/// The JSON line of a finished run: its record plus the sweep's bookkeeping.
fn record_line(job: &Job, run: &report::Report) -> Result<String> {
    let mut v = serde_json::to_value(report::record(&job.scene, run))?;
    let obj = v.as_object_mut().expect("a record is an object");
    obj.insert("key".into(), Value::from(job.key.clone()));
    obj.insert("index".into(), Value::from(job.index));
    // p(θ) is long and figures need it only at θc = 0: keep it there.
    if job.scene.theta_c_deg != 0.0 {
        obj.remove("p_theta");
    }
    let mut line = serde_json::to_string(&v)?;
    line.push('\n');
    Ok(line)
}

/// The canonical order of the runs of a results file, whatever sweeps they
/// come from: by particle count, box width, substrate, then method name,
/// θc, seed and finally key (so two runs that agree on all of these still
/// have one order). A single sweep listed in ascending order (`--methods
/// ca,cd --theta-c 0:90:10`) comes out in its run order.
fn canonical_order(a: &Value, b: &Value) -> std::cmp::Ordering {
    let num = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NEG_INFINITY);
    let text = |v: &Value, k: &str| v[k].as_str().unwrap_or_default().to_string();
    num(a, "particles")
        .total_cmp(&num(b, "particles"))
        .then(num(a, "width_d").total_cmp(&num(b, "width_d")))
        .then(text(a, "substrate").cmp(&text(b, "substrate")))
        .then(text(a, "method").cmp(&text(b, "method")))
        .then(num(a, "theta_c_deg").total_cmp(&num(b, "theta_c_deg")))
        .then(num(a, "seed").total_cmp(&num(b, "seed")))
        .then(text(a, "key").cmp(&text(b, "key")))
}

/// Writes every run, byte for byte, in canonical order, to a temporary
/// file beside `out`, then renames it over `out`: `out` is never cut. With
/// `new`, `out` does not exist and a file that appears there meanwhile is
/// left alone (an error).
fn write_canonical(out: &Path, mut runs: Vec<Run>, new: bool) -> Result<()> {
    runs.sort_by(|a, b| canonical_order(&a.value, &b.value).then(a.line.cmp(&b.line)));
    let mut text = String::new();
    for r in &runs {
        text += &r.text;
        text.push('\n');
    }
    let sink = if new {
        crate::app::output::Sink::create_new(out)?
    } else {
        crate::app::output::Sink::create(out)?
    };
    sink.commit(text.as_bytes())
}

/// A run without what legitimately differs between two computations of it
/// (the wall time, its index in the sweep that made it, the version).
fn physics(v: &Value) -> Value {
    let mut v = v.clone();
    if let Some(o) = v.as_object_mut() {
        for k in ["wall_s", "index", "granrec_version"] {
            o.remove(k);
        }
    }
    v
}

/// What a merge did.
#[derive(Debug, Default)]
pub struct MergeReport {
    pub runs: usize,
    /// Runs found in more than one input (the same run: kept once).
    pub duplicates: usize,
    /// Inputs whose incomplete last line was left out.
    pub torn: Vec<PathBuf>,
}

/// Combines results files (shards, or several sweeps) into one new results
/// file in canonical order. The same key twice must be the same run (equal
/// but for wall time, index and version): two different runs under one key
/// are an error naming the key and both files. `out` must not exist unless
/// it is one of the inputs (its runs are then part of the merge). An
/// existing `out` is held under the sweeps' lock for the whole merge, and
/// refused if a sweep (or another merge) holds it: the sweep would keep
/// appending to the file the merge replaces, and its runs would be lost.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeReport> {
    ensure!(!inputs.is_empty(), "merge: no input files");
    let out_is_input = inputs
        .iter()
        .any(|p| p == out || (p.exists() && out.exists() && same_path(p, out)));
    ensure!(
        !out.exists() || out_is_input,
        "merge: --out {} exists; choose a new file, or list it among the inputs to merge into it",
        out.display()
    );
    let held = match out.exists() {
        true => Some(lock(out, false)?),
        false => None,
    };
    let mut by_key: BTreeMap<String, (PathBuf, usize)> = BTreeMap::new();
    let mut all: Vec<Run> = Vec::new();
    let mut report = MergeReport::default();
    for p in inputs {
        ensure!(p.exists(), "merge: no such file {}", p.display());
        let found = read_results(p)?;
        if found.torn.is_some() {
            report.torn.push(p.clone());
        }
        for r in found.runs {
            if let Some((q, i)) = by_key.get(&r.key) {
                let first = &all[*i];
                ensure!(
                    physics(&first.value) == physics(&r.value),
                    "merge: two different runs under key {}: {} line {} and {} line {}",
                    r.key,
                    q.display(),
                    first.line,
                    p.display(),
                    r.line
                );
                report.duplicates += 1;
                continue;
            }
            by_key.insert(r.key.clone(), (p.clone(), all.len()));
            all.push(r);
        }
    }
    // Line numbers break ties only within one file; renumber in input order.
    for (i, r) in all.iter_mut().enumerate() {
        r.line = i;
    }
    report.runs = all.len();
    write_canonical(out, all, held.is_none())?;
    drop(held);
    Ok(report)
}

fn same_path(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
