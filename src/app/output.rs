//! Output files that are never half-written: each is written to a temporary
//! file beside its destination, created up front (so an unwritable path fails
//! before any work is done), and renamed into place only when complete and
//! on disk: an error while writing or syncing it leaves the destination as
//! it was. A destination that exists keeps its permissions, and one that is
//! a symbolic link stays one: the file it points to is replaced.

use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Prints text meant for a reader (a metrics table, a profile) on standard
/// output. A reader that stopped reading (`granrec … | head`, a closed
/// pipe) is not an error: the rest of the text is dropped and the command
/// goes on, so the files it still has to write are written. Any other
/// failure to write is an error.
pub fn print_text(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(e).context("writing to standard output")
        }
        _ => Ok(()),
    }
}

/// Writes a note for the user (a warning, a progress line, the table when
/// standard output carries data, an error message) on standard error.
/// A standard error that cannot be written (a closed pipe: `granrec … 2>&1
/// | head`) loses the note, never the command: unlike `eprintln!`, which
/// panics there before the command's files are written.
pub fn note_text(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// `eprintln!` through [`note_text`]: a line on standard error that cannot
/// panic.
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::app::output::note_text(&format!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use note;

/// A set of files made whole before any of them reaches the directory
/// `out`: they are written into a temporary directory beside it (created
/// up front, so an unwritable place fails before any work), and moved in
/// by [`Staged::commit`] once every one is written. A failure before that
/// leaves `out` as it was, not even created.
pub struct Staged {
    dir: tempfile::TempDir,
}

impl Staged {
    pub fn beside(out: &Path, what: &str) -> Result<Staged> {
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let dir = tempfile::Builder::new()
            .prefix(&format!(".granrec-{what}-"))
            .tempdir_in(&parent)
            .with_context(|| format!("cannot write into {}", parent.display()))?;
        crate::app::interrupt::track(dir.path());
        Ok(Staged { dir })
    }

    /// Where the files are written meanwhile.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Moves the files `names` into `out` (created if need be).
    pub fn commit(self, out: &Path, names: &[String]) -> Result<()> {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        for name in names {
            std::fs::rename(self.path().join(name), out.join(name))
                .with_context(|| format!("cannot write {}", out.join(name).display()))?;
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        crate::app::interrupt::untrack(self.dir.path());
    }
}

/// Where an output goes: a file, or standard output for `-`.
pub enum Sink {
    Stdout,
    File {
        /// The path as given (for messages).
        name: PathBuf,
        /// Where the file is renamed to: `name`, or the file it links to.
        dest: PathBuf,
        tmp: tempfile::NamedTempFile,
        /// The permissions of the file replaced, if there is one.
        perms: Option<std::fs::Permissions>,
        /// Refuse to replace a file that appears at `dest` meanwhile.
        new: bool,
    },
}

/// The file `path` names: itself, or if it is a symbolic link, the file the
/// link resolves to (which need not exist yet).
fn resolve(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                if let Ok(c) = std::fs::canonicalize(&p) {
                    return Ok(c);
                }
                // A dangling link: write the file it points to.
                let target = std::fs::read_link(&p)
                    .with_context(|| format!("cannot read the link {}", p.display()))?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    bail!(
        "output path {}: too many levels of symbolic links",
        path.display()
    )
}

impl Sink {
    /// Prepares `path` for writing, failing now if it cannot be written.
    pub fn create(path: &Path) -> Result<Sink> {
        Self::open(path, false)
    }

    /// As [`Sink::create`], for a file that does not exist: should one
    /// appear at `path` before the commit, the commit fails and leaves it.
    pub fn create_new(path: &Path) -> Result<Sink> {
        Self::open(path, true)
    }

    fn open(path: &Path, new: bool) -> Result<Sink> {
        if path.as_os_str() == "-" {
            return Ok(Sink::Stdout);
        }
        if path.is_dir() {
            bail!("output path {} is a directory", path.display());
        }
        let dest = resolve(path)?;
        let perms = std::fs::metadata(&dest).ok().map(|m| m.permissions());
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".granrec-")
            .tempfile_in(&dir)
            .with_context(|| format!("cannot write output file {}", path.display()))?;
        crate::app::interrupt::track(tmp.path());
        Ok(Sink::File {
            name: path.to_path_buf(),
            dest,
            tmp,
            perms,
            new,
        })
    }

    /// Writes the whole content, syncs it to disk and moves it into place.
    /// Any error before the rename leaves the destination untouched (and
    /// removes the temporary file).
    pub fn commit(self, bytes: &[u8]) -> Result<()> {
        match self {
            Sink::Stdout => {
                let mut out = std::io::stdout().lock();
                out.write_all(bytes)?;
                out.flush()?;
                Ok(())
            }
            Sink::File {
                name,
                dest,
                mut tmp,
                perms,
                new,
            } => {
                let shown = name.display();
                let tmp_path = tmp.path().to_path_buf();
                let _untrack = Untrack(&tmp_path);
                tmp.write_all(bytes)
                    .and_then(|()| tmp.flush())
                    .with_context(|| format!("writing {shown} (left as it was)"))?;
                // Temporary files are private (0600): a replaced file keeps
                // its permissions, a new one is an ordinary file.
                #[cfg(unix)]
                let perms = perms.or_else(|| {
                    use std::os::unix::fs::PermissionsExt;
                    Some(std::fs::Permissions::from_mode(0o644))
                });
                if let Some(p) = perms {
                    tmp.as_file()
                        .set_permissions(p)
                        .with_context(|| format!("writing {shown} (left as it was)"))?;
                }
                tmp.as_file()
                    .sync_all()
                    .with_context(|| format!("syncing {shown} to disk (left as it was)"))?;
                let persisted = if new {
                    tmp.persist_noclobber(&dest)
                } else {
                    tmp.persist(&dest)
                };
                persisted.map_err(|e| e.error).with_context(|| {
                    if new && dest.exists() {
                        format!("{shown} appeared while it was being written; it was left as it is")
                    } else {
                        format!("cannot write output file {shown}")
                    }
                })?;
                Ok(())
            }
        }
    }
}

/// Takes a temporary path off the interrupt handler's list when dropped:
/// once committed or failed, it is in place or removed.
struct Untrack<'a>(&'a Path);

impl Drop for Untrack<'_> {
    fn drop(&mut self) {
        crate::app::interrupt::untrack(self.0);
    }
}

/// Fails if two of the output paths name the same file (or both are `-`).
pub fn distinct(paths: &[&Path]) -> Result<()> {
    let mut seen = std::collections::HashSet::new();
    for p in paths {
        // A link and the file it names are one output.
        let file = resolve(p).unwrap_or_else(|_| p.to_path_buf());
        let key = std::path::absolute(&file).unwrap_or(file);
        anyhow::ensure!(
            seen.insert(key),
            "{} is given as two outputs: name each output file once",
            p.display()
        );
    }
    Ok(())
}

/// A CSV table built in memory through a real CSV writer: a field holding a
/// comma, a quote or a newline is quoted, and every row must have the
/// header's number of fields (an error otherwise).
pub struct Csv {
    w: csv::Writer<Vec<u8>>,
}

impl Csv {
    pub fn new(header: &[&str]) -> Result<Csv> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(header)?;
        Ok(Csv { w })
    }

    /// Appends one row.
    pub fn row<I, T>(&mut self, fields: I) -> Result<()>
    where
        I: IntoIterator<Item = T>,
        T: std::fmt::Display,
    {
        let fields: Vec<String> = fields.into_iter().map(|f| f.to_string()).collect();
        self.w
            .write_record(&fields)
            .context("a CSV row with the wrong number of fields")
    }

    pub fn into_bytes(self) -> Result<Vec<u8>> {
        self.w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("writing CSV: {}", e.error()))
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::Sink;
    use std::os::unix::fs::PermissionsExt;

    fn mode(p: &std::path::Path) -> u32 {
        std::fs::metadata(p).unwrap().permissions().mode() & 0o7777
    }

    #[test]
    fn a_replaced_file_keeps_its_permissions_and_a_new_one_is_0644() {
        let d = tempfile::tempdir().unwrap();
        for m in [0o600, 0o640, 0o664] {
            let p = d.path().join(format!("out{m:o}.csv"));
            std::fs::write(&p, "old\n").unwrap();
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(m)).unwrap();
            Sink::create(&p).unwrap().commit(b"new\n").unwrap();
            assert_eq!(std::fs::read(&p).unwrap(), b"new\n");
            assert_eq!(mode(&p), m, "the mode of {} changed", p.display());
        }
        let p = d.path().join("fresh.csv");
        Sink::create(&p).unwrap().commit(b"x\n").unwrap();
        assert_eq!(mode(&p), 0o644);
    }

    #[test]
    fn a_symbolic_link_stays_a_link_and_its_target_is_replaced() {
        let d = tempfile::tempdir().unwrap();
        let sub = d.path().join("data");
        std::fs::create_dir(&sub).unwrap();
        let target = sub.join("results.jsonl");
        std::fs::write(&target, "old\n").unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o600)).unwrap();
        // A relative link, in another directory than its target.
        let link = d.path().join("link.jsonl");
        std::os::unix::fs::symlink("data/results.jsonl", &link).unwrap();
        Sink::create(&link).unwrap().commit(b"new\n").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink(),
            "the link was replaced by a regular file"
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"new\n");
        assert_eq!(mode(&target), 0o600);
        // A dangling link: the file it names is created.
        let gone = sub.join("later.jsonl");
        let dangling = d.path().join("dangling.jsonl");
        std::os::unix::fs::symlink(&gone, &dangling).unwrap();
        Sink::create(&dangling).unwrap().commit(b"first\n").unwrap();
        assert!(
            std::fs::symlink_metadata(&dangling)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&gone).unwrap(), b"first\n");
        // No temporary file left in either directory.
        let count = |p: &std::path::Path| std::fs::read_dir(p).unwrap().count();
        assert_eq!(count(d.path()), 3, "data/, link.jsonl, dangling.jsonl");
        assert_eq!(count(&sub), 2, "results.jsonl, later.jsonl");
    }

    #[test]
    fn a_new_sink_does_not_replace_a_file_that_appeared_meanwhile() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("m.jsonl");
        let sink = Sink::create_new(&p).unwrap();
        std::fs::write(&p, "someone else's\n").unwrap();
        let err = format!("{:#}", sink.commit(b"mine\n").unwrap_err());
        assert!(err.contains("appeared while it was being written"), "{err}");
        assert_eq!(std::fs::read(&p).unwrap(), b"someone else's\n");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }
}
