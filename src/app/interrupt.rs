//! Interruption: Ctrl-C, and the termination signals a job runner or a
//! closed terminal sends (SIGTERM, SIGHUP), go to one handler for the whole
//! process, installed by `main` ([`install`]).
//!
//! - A run that records asks to be stopped cleanly ([`graceful`]): the first
//!   signal sets its flag, and it ends at the next disk or step with its
//!   recording closed (a whole `.rrd` file) and exit status 130.
//! - Otherwise, and at a second signal, the temporary files of outputs not
//!   yet in place (`track`: the output sink's file, a staged directory) are removed
//!   and the process exits at once with 130. A destination is only ever
//!   replaced by a rename, so it stays as it was, and nothing is left beside
//!   it. (A sweep's results file is appended to run by run: the runs it
//!   holds are whole, and a line cut by the exit is cut by the next sweep.)

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

static TEMPORARY: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
static GRACEFUL: Mutex<Option<Arc<AtomicBool>>> = Mutex::new(None);

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Installs the handler (once per process).
pub fn install() -> Result<()> {
    ctrlc::set_handler(on_signal).context("installing the interrupt handler")
}

fn on_signal() {
    if let Some(flag) = lock(&GRACEFUL).as_ref()
        && !flag.swap(true, Ordering::Relaxed)
    {
        return;
    }
    for p in std::mem::take(&mut *lock(&TEMPORARY)) {
        let _ = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
    }
    // (Not the output module's `note_text`, which imports this module: the
    // same write, whose failure on a closed standard error is ignored.)
    use std::io::Write;
    let _ = std::io::stderr()
        .write_all(b"granrec: interrupted; outputs not yet complete were not written\n");
    std::process::exit(130);
}

/// The flag a recorded run polls: set by the first signal.
pub fn graceful() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    *lock(&GRACEFUL) = Some(flag.clone());
    flag
}

/// A temporary file or directory to remove if the process is interrupted.
pub(crate) fn track(p: &Path) {
    lock(&TEMPORARY).push(p.to_path_buf());
}

/// It is in place, or gone: no longer to remove.
pub(crate) fn untrack(p: &Path) {
    lock(&TEMPORARY).retain(|q| q != p);
}
