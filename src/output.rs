//! Output files that are never half-written: each is written to a temporary
//! file beside its destination, created up front (so an unwritable path fails
//! before any work is done), and renamed into place only when complete.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Where an output goes: a file, or standard output for `-`.
pub enum Sink {
    Stdout,
    File {
        dest: PathBuf,
        tmp: tempfile::NamedTempFile,
    },
}

impl Sink {
    /// Prepares `path` for writing, failing now if it cannot be written.
    pub fn create(path: &Path) -> Result<Sink> {
        if path.as_os_str() == "-" {
            return Ok(Sink::Stdout);
        }
        if path.is_dir() {
            anyhow::bail!("output path {} is a directory", path.display());
        }
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".granrec-")
            .tempfile_in(&dir)
            .with_context(|| format!("cannot write output file {}", path.display()))?;
        Ok(Sink::File {
            dest: path.to_path_buf(),
            tmp,
        })
    }

    /// Writes the whole content and moves it into place.
    pub fn commit(self, bytes: &[u8]) -> Result<()> {
        match self {
            Sink::Stdout => {
                let mut out = std::io::stdout().lock();
                out.write_all(bytes)?;
                out.flush()?;
                Ok(())
            }
            Sink::File { dest, mut tmp } => {
                tmp.write_all(bytes)
                    .with_context(|| format!("writing {}", dest.display()))?;
                // Temporary files are private (0600); an output is an
                // ordinary file.
                #[cfg(unix)]
                {
                    use std::os::unix::fs::PermissionsExt;
                    tmp.as_file()
                        .set_permissions(std::fs::Permissions::from_mode(0o644))
                        .ok();
                }
                tmp.as_file().sync_all().ok();
                tmp.persist(&dest)
                    .with_context(|| format!("cannot write output file {}", dest.display()))?;
                Ok(())
            }
        }
    }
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
