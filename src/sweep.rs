//! Sweeps: methods × critical angles × seeds, run in parallel, each finished
//! run appended at once to a JSON-lines results file.
//!
//! - Resuming: a sweep started again on the same file skips every run whose
//!   key (a SHA-256 of its full scene) is already there; a half-written last
//!   line (a sweep killed while writing) is detected and cut off first.
//! - Canonical order: lines are appended in completion order while the sweep
//!   runs; once every run of the sweep is present the file is rewritten in
//!   run order (atomically), so an interrupted-and-resumed sweep ends with the
//!   same lines as an uninterrupted one (up to each run's `wall_s`).
//! - Sharding: `--shard i/n` keeps runs whose index ≡ i (mod n), so shards run
//!   as a Slurm job array or under GNU parallel; `granrec merge` combines the
//!   shard files into the canonical file of the whole sweep.

use crate::deposition;
use crate::report;
use crate::scene::{Method, Scene};
use anyhow::{Context, Result, bail, ensure};
use rayon::prelude::*;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{BufRead, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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
        let n = ((b - a) / step + 1e-9).floor() as usize;
        (0..=n).map(|k| a + k as f64 * step).collect()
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
            .with_context(|| format!("--seeds: `{s}` is not an integer"))?;
        ensure!(v >= 0, "--seeds: {v} is negative");
        Ok(v)
    };
    let out: Vec<i64> = if let Some((a, b)) = spec.split_once("..") {
        (num(a)?..num(b)?).collect()
    } else {
        (0..num(spec)?).collect()
    };
    ensure!(!out.is_empty(), "--seeds: no seed in `{spec}`");
    Ok(out)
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

/// Every run of the sweep, in canonical order (method, angle, seed).
pub fn jobs(base: &Scene, methods: &[Method], angles: &[f64], seeds: &[i64]) -> Result<Vec<Job>> {
    let mut out = Vec::new();
    for &m in methods {
        for &t in angles {
            for &seed in seeds {
                let mut s = base.clone();
                s.method = m;
                s.theta_c_deg = t;
                s.release.seed = seed;
                s.validate()?;
                let key = scene_key(&s);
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

/// Reads a results file: the complete records by key, and the byte length
/// of its valid prefix (a torn last line is not part of it).
pub fn read_results(path: &Path) -> Result<(BTreeMap<String, Value>, u64)> {
    let mut done = BTreeMap::new();
    let f = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((done, 0)),
        Err(e) => return Err(e).with_context(|| format!("cannot read results {}", path.display())),
    };
    let mut reader = std::io::BufReader::new(f);
    let mut good = 0u64;
    let mut line = String::new();
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        // A line counts only when complete (newline-terminated) and valid.
        let Some(text) = line.strip_suffix('\n') else {
            break;
        };
        let Ok(v) = serde_json::from_str::<Value>(text) else {
            break;
        };
        let Some(key) = v.get("key").and_then(Value::as_str) else {
            break;
        };
        done.insert(key.to_string(), v);
        good += n as u64;
    }
    Ok((done, good))
}

/// What a sweep did.
#[derive(Debug, Default)]
pub struct SweepReport {
    pub total: usize,
    pub skipped: usize,
    pub ran: usize,
    pub canonical: bool,
}

/// Runs the jobs not yet in `out`, appending each result as it finishes.
pub fn run_sweep(
    jobs: &[Job],
    out: &Path,
    progress: bool,
    stop_after: Option<usize>,
) -> Result<SweepReport> {
    let (done, good) = read_results(out)?;
    // Cut a torn last line before appending.
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .read(true)
        .write(true)
        .truncate(false)
        .open(out)
        .with_context(|| format!("cannot write results {}", out.display()))?;
    file.set_len(good)?;
    file.seek(std::io::SeekFrom::End(0))?;
    let pending: Vec<&Job> = jobs.iter().filter(|j| !done.contains_key(&j.key)).collect();
    let pending: Vec<&Job> = match stop_after {
        Some(n) => pending.into_iter().take(n).collect(),
        None => pending,
    };
    let mut report = SweepReport {
        total: jobs.len(),
        skipped: jobs.len() - pending.len(),
        ran: 0,
        canonical: false,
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
    let writer = Mutex::new(file);
    let results: Vec<Result<()>> = pending
        .par_iter()
        .map(|job| {
            let run = deposition::run(&job.scene, &mut ())?;
            let line = record_line(job, &run)?;
            let mut w = writer
                .lock()
                .expect("the writer lock is never poisoned by a panic-free write");
            w.write_all(line.as_bytes())?;
            w.flush()?;
            bar.inc(1);
            bar.set_message(format!(
                "{} θc={} seed {}",
                job.scene.method.name(),
                job.scene.theta_c_deg,
                job.scene.seed()
            ));
            Ok(())
        })
        .collect();
    bar.finish_and_clear();
    for r in results {
        r?;
        report.ran += 1;
    }
    // Every run of the sweep present: rewrite in canonical order.
    let (done, _) = read_results(out)?;
    if jobs.iter().all(|j| done.contains_key(&j.key)) {
        write_canonical(out, jobs.iter().map(|j| &done[&j.key]))?;
        report.canonical = true;
    }
    Ok(report)
}

/// The JSON line of a finished run: its record plus the sweep's bookkeeping.
fn record_line(job: &Job, run: &deposition::RunOutput) -> Result<String> {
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

fn write_canonical<'a>(out: &Path, records: impl Iterator<Item = &'a Value>) -> Result<()> {
    let mut text = String::new();
    for v in records {
        text += &serde_json::to_string(v)?;
        text.push('\n');
    }
    crate::output::Sink::create(out)?.commit(text.as_bytes())
}

/// Combines shard files into one canonical results file (sorted by index;
/// the same key twice must be the same run).
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<usize> {
    ensure!(!inputs.is_empty(), "merge: no input files");
    let mut all: BTreeMap<String, Value> = BTreeMap::new();
    for p in inputs {
        ensure!(p.exists(), "merge: no such file {}", p.display());
        let (done, _) = read_results(p)?;
        for (k, v) in done {
            all.insert(k, v);
        }
    }
    let mut rows: Vec<&Value> = all.values().collect();
    rows.sort_by_key(|v| v.get("index").and_then(Value::as_u64).unwrap_or(u64::MAX));
    for w in rows.windows(2) {
        if w[0].get("index") == w[1].get("index") {
            bail!(
                "merge: two different runs share index {} (shards of different sweeps?)",
                w[0]["index"]
            );
        }
    }
    let n = rows.len();
    write_canonical(out, rows.into_iter())?;
    Ok(n)
}
