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

mod merge;
mod results;
mod run;

pub use merge::*;
pub use results::*;
pub use run::*;

use crate::app::report;
use crate::deposition;
use crate::scene::{Method, Scene};
use anyhow::{Context, Result, anyhow, bail, ensure};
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
