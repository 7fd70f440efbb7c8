//! `granrec bench`: what accuracy costs in time, how cost grows, what each
//! effect and recording level costs. Every number is measured in this run,
//! one job at a time on one thread (so the runs do not compete for the
//! cores), and written as Markdown tables (`bench.md`), CSV files and a
//! Pareto plot; docs/bench.md is this command's output.
//!
//! Times are the CPU time of the measuring thread
//! (`CLOCK_THREAD_CPUTIME_ID`: what the run computed, not what other jobs on
//! a shared machine took from it), the median over repeats where a case is
//! cheap enough to repeat. Physics deviations are
//! paired: the same seed run at a setting and at the reference setting.

// Scenes are the default with a few fields changed: clearer as assignments.
#![allow(clippy::field_reassign_with_default)]

mod accuracy;
mod effects;
#[cfg(feature = "rerun")]
mod recording;
mod scaling;
mod solver_choice;
pub mod solvers;

pub use accuracy::AccRow;
use accuracy::accuracy;
use effects::effects;
#[cfg(feature = "rerun")]
use recording::recording_levels;
use scaling::{ca_scaling, cd_scaling};
use solver_choice::solver_choice;

use crate::analysis::metrics::Metrics;
use crate::analysis::stats::{mean, median, std_dev};
use crate::app::output::Csv;
use crate::cd::{self, CdStats, Solver};
use crate::deposition;
use crate::observe::Observer;
use crate::scene::{Method, Scene};
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scene every section starts from: the default with the paper's step
/// solver, nonlinear Gauss–Seidel (`cd.solver = "nlgs"`), whose knobs the
/// accuracy section turns and whose cost the other CD sections measure. The
/// default Newton solver is measured against it by the solvers' bench
/// ([`solvers`], `granrec bench --solvers`, docs/bench/solvers.md).
fn gauss_seidel_scene() -> Scene {
    let mut s = Scene::default();
    s.cd.solver = cd::SolverKind::Nlgs;
    s
}

/// How big the suite is.
#[derive(Clone, Copy, Debug)]
pub struct Size {
    /// Disks, box width and seeds of the CD accuracy study.
    pub acc_disks: i64,
    pub acc_width_d: f64,
    pub seeds: i64,
    /// CA scaling: largest N (powers of ten from 10^3).
    pub ca_max: i64,
    /// CD deposition sizes (full runs) and the bed sizes whose per-step cost
    /// is measured by relaxing a CA bed.
    pub cd_full: &'static [i64],
    pub cd_step_beds: &'static [i64],
    pub cd_width_disks: i64,
    pub cd_widths: &'static [f64],
    /// Critical angles of the solver comparison (Gauss–Seidel alone against
    /// Gauss–Seidel with conjugate-gradient steps; acc_disks, acc_width_d,
    /// seeds).
    pub solver_angles: &'static [f64],
    pub solver_disks: i64,
    /// Disks of the effect and recording runs.
    pub effect_disks: i64,
    pub repeats: usize,
}

impl Size {
    pub const FULL: Size = Size {
        acc_disks: 150,
        acc_width_d: 16.0,
        seeds: 4,
        ca_max: 1_000_000,
        cd_full: &[250, 500, 1000],
        cd_step_beds: &[250, 500, 1000, 2000, 4000],
        cd_width_disks: 300,
        cd_widths: &[8.0, 16.0, 32.0, 64.0],
        solver_angles: &[40.0, 60.0, 70.0, 80.0, 85.0, 90.0],
        solver_disks: 150,
        effect_disks: 100,
        repeats: 3,
    };
    /// A minute-scale version for tests: same tables, tiny runs.
    pub const QUICK: Size = Size {
        acc_disks: 20,
        acc_width_d: 8.0,
        seeds: 1,
        ca_max: 10_000,
        cd_full: &[20, 40],
        cd_step_beds: &[50, 100],
        cd_width_disks: 30,
        cd_widths: &[8.0, 16.0],
        solver_angles: &[90.0],
        solver_disks: 60,
        effect_disks: 15,
        repeats: 1,
    };
}

/// Runs `f` and returns its result with the thread CPU time it took.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t0 = crate::observe::clock::thread_seconds();
    let out = f();
    (out, crate::observe::clock::thread_seconds() - t0)
}

/// Largest overlap seen at any release and at the end (in diameters).
#[derive(Default)]
struct OverlapWatch {
    worst: f64,
    d: f64,
}

impl Observer for OverlapWatch {
    fn disk_deposited(&mut self, _k: usize, bed: &crate::world::bed::Bed) {
        let w = bed
            .contacts(0.0)
            .iter()
            .map(|c| -c.gap / self.d)
            .fold(0.0, f64::max);
        self.worst = self.worst.max(w);
    }
}

/// One CD run's outcome in the accuracy study.
#[derive(Clone, Debug)]
struct CdRun {
    cpu_s: f64,
    stats: CdStats,
    metrics: Metrics,
    worst_overlap_d: f64,
}

fn cd_run(s: &Scene) -> Result<CdRun> {
    s.validate()?;
    let mut w = OverlapWatch {
        d: s.diameter(),
        ..Default::default()
    };
    let (res, cpu_s) = timed(|| crate::deposition::cd::deposit(s, &mut w));
    let (bed, stats, _) = res?;
    let metrics = crate::analysis::metrics::measure(
        &bed,
        s.diameter(),
        crate::analysis::metrics::metric_contact_tol(s),
    );
    Ok(CdRun {
        cpu_s,
        worst_overlap_d: w.worst.max(stats.final_max_overlap_d),
        stats,
        metrics,
    })
}

/// Everything the suite measured.
pub struct Report {
    pub md: String,
    pub files: Vec<PathBuf>,
}

fn progress(msg: &str) {
    crate::app::output::note!("granrec bench: {msg}");
}

fn write_file(path: &Path, csv: Csv) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    crate::app::output::Sink::create(path)?.commit(&csv.into_bytes()?)
}

/// Runs the suite and writes `out/bench.md`, `out/bench/*.csv` and
/// `out/bench/pareto.png`. The Markdown is written last, so an interrupted
/// run never leaves a page that mixes two runs. `progress` draws a bar of
/// the tables done.
pub fn run(size: &Size, quick: bool, out: &Path, progress: bool) -> Result<Report> {
    std::fs::create_dir_all(out.join("bench"))
        .with_context(|| format!("cannot create {}", out.join("bench").display()))?;
    // Fail now, not after minutes of work, if the page cannot be written.
    let page = crate::app::output::Sink::create(&out.join("bench.md"))?;
    let t0 = Instant::now();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Benchmarks: what accuracy costs, how cost grows\n\n<!-- generated by `granrec bench{}` \
         ({}); do not edit by hand -->\n\nProduced by `cargo run --release -- bench{} --out docs` \
         on a {}-core machine. Every run is sequential on one thread; times are that thread's \
         CPU time. Every CD run here uses the paper's step solver, nonlinear Gauss–Seidel \
         (`cd.solver = \"nlgs\"`), and \"defaults\" are its defaults; the default Newton \
         solver is measured against it in [bench/solvers.md](bench/solvers.md). Commentary and \
         the choices made from these tables are in \
         [choices.md](choices.md#accuracy-and-cost).\n",
        if quick { " --quick" } else { "" },
        env!("CARGO_PKG_VERSION"),
        if quick { " --quick" } else { "" },
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    let mut body = String::new();
    type Table = fn(&Size, &Path, &mut String) -> Result<()>;
    let tables: [(&str, Table); 5] = [
        ("accuracy against time", |s, o, m| {
            accuracy(s, o, m).map(|_| ())
        }),
        ("CA: cost against N", ca_scaling),
        ("CD: cost against N and box width", cd_scaling),
        ("CD solver", solver_choice),
        ("effects", effects),
    ];
    let bar = crate::app::progress::bar(tables.len() as u64, "tables", progress);
    for (name, table) in tables {
        bar.set_message(name);
        table(size, out, &mut body)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    md.push_str(&body);
    let _ = writeln!(
        md,
        "\nSuite wall time: {:.0} s.",
        t0.elapsed().as_secs_f64()
    );
    page.commit(md.as_bytes())?;
    Ok(Report {
        md,
        files: [
            "bench.md",
            "bench/accuracy.csv",
            "bench/pareto.png",
            "bench/ca_scaling.csv",
            "bench/cd_scaling.csv",
            "bench/solver.csv",
            "bench/effects.csv",
        ]
        .iter()
        .map(|f| out.join(f))
        .collect(),
    })
}
