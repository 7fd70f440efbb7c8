//! Running a sweep into its results file: locked, resumable, each run
//! appended whole, and the file put in canonical order once complete.

use super::*;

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
pub(super) fn open_locked(out: &Path) -> Result<std::fs::File> {
    lock(out, true)
}

/// `out` open for appending (created if `create`) under the advisory lock
/// every writer of a results file takes: sweeps, and merges into an
/// existing file. A file locked by another process is refused at once, not
/// waited for. The lock is released when dropped. (Open for writing even
/// to merge: on NFS an exclusive lock needs it.)
pub(super) fn lock(out: &Path, create: bool) -> Result<std::fs::File> {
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
pub(super) fn same_file(f: &std::fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
pub(super) fn same_file(_: &std::fs::File, _: &Path) -> bool {
    true
}

/// `f` on every item, on the current rayon pool's threads, each thread
/// taking the next item not yet started: items start in the list's order,
/// so a sweep interrupted early holds the first angles of its list whole.
/// (A parallel iterator splits the list between the threads instead, and
/// the second half's first item starts at once.) Results in list order.
pub(super) fn in_list_order<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let out: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let workers = rayon::current_num_threads().clamp(1, items.len().max(1));
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let r = f(item);
                    *out[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    out.into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("the scope ends when every item has run")
        })
        .collect()
}

/// Runs the jobs not yet in `out`, appending each result as it finishes.
/// The file must be empty, absent or a granrec results file (it may hold
/// other sweeps' runs: they are kept); see [`read_results`].
pub fn run_sweep(
    jobs: &[Job],
    out: &Path,
    progress: bool,
    stop_after: Option<usize>,
    statics: bool,
) -> Result<SweepReport> {
    // Check the file before creating or locking anything.
    read_results(out)?;
    let mut file = open_locked(out)?;
    let found = read_results_from(file.try_clone()?, out)?;
    let done = found.keys();
    // CD runs of another minor version are not mixed with this one's (nor
    // taken for done); CA runs are.
    let runs_cd = jobs.iter().any(|j| j.scene.method != Method::Ca);
    if runs_cd
        && let Some((r, why)) = found
            .runs
            .iter()
            .find_map(|r| other_cd_version(&r.value).map(|why| (r, why)))
    {
        bail!(
            "{} line {}: {why}; the file is left as it is",
            out.display(),
            r.line
        );
    }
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
    let results: Vec<Result<bool>> = in_list_order(&pending, |job| {
        if writer.lock().map_err(|_| poisoned())?.1.is_some() {
            return Ok(false);
        }
        let run =
            deposition::run(&job.scene, &mut ()).with_context(|| format!("run {}", job.key))?;
        let mut report: report::Report = run.into();
        if statics {
            let law = crate::cd::CdParams::from_scene(&job.scene).law;
            let tol = crate::analysis::metrics::metric_contact_tol(&job.scene);
            let verdict = crate::analysis::statics::check(&report.run.bed, &law, tol)
                .with_context(|| format!("run {}", job.key))?;
            report.statics = Some(verdict);
        }
        let line = record_line(job, &report)?;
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
    });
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
pub(super) fn append(f: &mut std::fs::File, bytes: &[u8], out: &Path) -> Result<()> {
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
pub(super) fn record_line(job: &Job, run: &report::Report) -> Result<String> {
    let mut v = serde_json::to_value(report::record(&job.scene, run))?;
    let obj = v.as_object_mut().expect("a record is an object");
    obj.insert("key".into(), Value::from(job.key.clone()));
    obj.insert("index".into(), Value::from(job.index));
    let mut line = serde_json::to_string(&v)?;
    line.push('\n');
    Ok(line)
}

/// The canonical order of the runs of a results file, whatever sweeps they
/// come from: by particle count, box width, substrate, then method name,
/// θc, seed and finally key (so two runs that agree on all of these still
/// have one order). A single sweep listed in ascending order (`--methods
/// ca,cd --theta-c 0:90:10`) comes out in its run order.
pub(super) fn canonical_order(a: &Value, b: &Value) -> std::cmp::Ordering {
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
pub(super) fn write_canonical(out: &Path, mut runs: Vec<Run>, new: bool) -> Result<()> {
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

#[cfg(test)]
mod tests {
    use super::in_list_order;
    use std::sync::{Condvar, Mutex};
    use std::time::Duration;

    #[test]
    fn items_start_in_the_lists_order_on_every_thread() {
        // Two threads. Item 0 waits until another item has started: the
        // other thread's first item. Taking the next item not yet started,
        // that is item 1; a split of the list between the threads (what a
        // parallel iterator does) starts the second half's first instead.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let items: Vec<usize> = (0..40).collect();
        let first_other = (Mutex::new(None::<usize>), Condvar::new());
        let out = pool.install(|| {
            in_list_order(&items, |&i| {
                let (lock, cv) = &first_other;
                let mut first = lock.lock().unwrap();
                if i == 0 {
                    first = cv
                        .wait_timeout_while(first, Duration::from_secs(10), |f| f.is_none())
                        .unwrap()
                        .0;
                } else if first.is_none() {
                    *first = Some(i);
                    cv.notify_all();
                }
                drop(first);
                2 * i
            })
        });
        assert_eq!(*first_other.0.lock().unwrap(), Some(1));
        assert_eq!(out, items.iter().map(|i| 2 * i).collect::<Vec<_>>());
    }
}
