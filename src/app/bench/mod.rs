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

pub mod solvers;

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
    let metrics =
        crate::analysis::metrics::measure(&bed, s.diameter(), deposition::metric_contact_tol(s));
    Ok(CdRun {
        cpu_s,
        worst_overlap_d: w.worst.max(stats.final_max_overlap_d),
        stats,
        metrics,
    })
}

type Tweak = fn(&mut Scene, f64);

/// The accuracy knobs: name, scene field, values (the default among them).
fn knobs() -> Vec<(&'static str, &'static str, Tweak, Vec<f64>)> {
    vec![
        (
            "tolerance",
            "cd.tolerance",
            |s, v| s.cd.tolerance = v,
            vec![1e-2, 1e-3, 1e-4, 1e-5, 1e-6],
        ),
        (
            "sweep cap",
            "cd.max_sweeps",
            |s, v| s.cd.max_sweeps = v as i64,
            vec![30.0, 100.0, 300.0, 1000.0, 3000.0],
        ),
        // At the paper's α = vmax/(g dt) = 1: the barrier scales with the
        // step (g·dt ≤ vmax is required, see Scene::validate).
        (
            "time step (s), α = 1",
            "cd.dt",
            |s, v| {
                s.cd.dt = v;
                s.cd.vmax = s.cd.gravity * v;
            },
            vec![0.006, 0.003, 0.0015],
        ),
        (
            "velocity barrier (m/s)",
            "cd.vmax",
            |s, v| s.cd.vmax = v,
            vec![0.3, 0.45, 0.6],
        ),
        (
            "relaxation",
            "cd.relaxation",
            |s, v| s.cd.relaxation = v,
            vec![0.6, 0.8, 1.0],
        ),
    ]
}

/// The most accurate setting: the tightest tolerance, the largest cap and
/// the smallest time step of the study, at the paper's α = 1.
fn reference(s: &mut Scene) {
    s.cd.tolerance = 1e-6;
    s.cd.max_sweeps = 3000;
    s.cd.dt = 0.0015;
    s.cd.vmax = 0.15;
}

/// One row of the accuracy table.
#[derive(Clone, Debug)]
pub struct AccRow {
    pub knob: String,
    pub value: f64,
    pub is_default: bool,
    pub cpu_s: f64,
    pub steps: f64,
    pub sweeps_per_step: f64,
    pub unconverged: f64,
    pub law_residual: f64,
    pub force_residual: f64,
    pub overlap_d: f64,
    pub rho: f64,
    pub d_rho: f64,
    pub d_z: f64,
    pub d_a: f64,
}

fn acc_row(knob: &str, value: f64, is_default: bool, runs: &[CdRun], refs: &[CdRun]) -> AccRow {
    let f = |g: &dyn Fn(&CdRun) -> f64| mean(&runs.iter().map(g).collect::<Vec<_>>());
    let dev = |g: &dyn Fn(&Metrics) -> f64| {
        mean(
            &runs
                .iter()
                .zip(refs)
                .map(|(a, b)| (g(&a.metrics) - g(&b.metrics)).abs())
                .collect::<Vec<_>>(),
        )
    };
    AccRow {
        knob: knob.to_string(),
        value,
        is_default,
        cpu_s: f(&|r| r.cpu_s),
        steps: f(&|r| r.stats.steps as f64),
        sweeps_per_step: f(&|r| r.stats.mean_sweeps_per_step),
        unconverged: f(&|r| r.stats.unconverged_steps as f64 / r.stats.steps.max(1) as f64),
        law_residual: f(&|r| r.stats.mean_law_residual),
        force_residual: runs
            .iter()
            .map(|r| r.stats.final_force_imbalance)
            .fold(0.0, f64::max),
        overlap_d: runs.iter().map(|r| r.worst_overlap_d).fold(0.0, f64::max),
        rho: f(&|r| r.metrics.rho.unwrap_or(f64::NAN)),
        d_rho: dev(&|m| m.rho.unwrap_or(f64::NAN)),
        d_z: dev(&|m| m.z),
        d_a: dev(&|m| m.anisotropy),
    }
}

/// Everything the suite measured.
pub struct Report {
    pub md: String,
    pub files: Vec<PathBuf>,
}

fn progress(msg: &str) {
    eprintln!("granrec bench: {msg}");
}

/// The CD accuracy-versus-time study. Returns its Markdown and rows.
fn accuracy(size: &Size, out: &Path, md: &mut String) -> Result<Vec<AccRow>> {
    let base = {
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.theta_c_deg = 40.0;
        s.disks.count = size.acc_disks;
        s.box_.width_d = size.acc_width_d;
        s
    };
    let seeds: Vec<i64> = (1..=size.seeds).collect();
    let with_seed = |mut s: Scene, seed: i64| {
        s.release.seed = seed;
        s
    };
    progress("CD accuracy: reference runs");
    let mut refs = Vec::new();
    for &seed in &seeds {
        let mut s = with_seed(base.clone(), seed);
        reference(&mut s);
        refs.push(cd_run(&s)?);
    }
    let ref_rho: Vec<f64> = refs
        .iter()
        .map(|r| r.metrics.rho.unwrap_or(f64::NAN))
        .collect();
    let sigma = std_dev(&ref_rho);
    let mut rows = Vec::new();
    let default = gauss_seidel_scene();
    for (name, field, tweak, values) in knobs() {
        for v in values {
            progress(&format!("CD accuracy: {field} = {v}"));
            let mut probe = default.clone();
            tweak(&mut probe, v);
            let is_default = probe == default;
            let mut runs = Vec::new();
            for &seed in &seeds {
                let mut s = with_seed(base.clone(), seed);
                tweak(&mut s, v);
                runs.push(cd_run(&s)?);
            }
            rows.push(acc_row(name, v, is_default, &runs, &refs));
        }
    }
    let r = acc_row("reference", f64::NAN, false, &refs, &refs);
    let _ = writeln!(
        md,
        "## CD accuracy against time\n\n{} disks, width {} d, θc = 40°, seeds 1–{}; one knob \
         varied at a time around the defaults (**bold**). Reference: tolerance 1e-6, cap 3000, \
         dt 0.0015 s (vmax 0.15 m/s, α = 1): CPU {:.2} s, ρ = {:.4} (seed-to-seed σ = {:.4}: two runs whose \
         trajectories have decorrelated differ by 2σ/√π = {:.4} on average, the floor under \
         every |Δ| below). |Δ| are paired with the reference run of the same seed; law \
         residual is the mean over steps of the largest contact-law violation (g·dt), force \
         residual the largest end-state imbalance of any disk (m g); overlap the largest at \
         any release or at the end.\n",
        size.acc_disks,
        size.acc_width_d,
        size.seeds,
        r.cpu_s,
        r.rho,
        sigma,
        2.0 * sigma / std::f64::consts::PI.sqrt()
    );
    let _ = writeln!(
        md,
        "| knob | value | CPU (s) | steps | sweeps/step | unconverged steps | law residual | force residual | overlap (d) | ρ | \\|Δρ\\| | \\|Δz\\| | \\|Δa\\| |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "knob",
        "value",
        "default",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "unconverged_fraction",
        "law_residual",
        "force_residual",
        "overlap_d",
        "rho",
        "d_rho",
        "d_z",
        "d_a",
    ])?;
    for a in &rows {
        let b = |s: String| if a.is_default { format!("**{s}**") } else { s };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} | {:.0} | {:.1}% | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} | {:.3} | {:.3} |",
            a.knob,
            b(format!("{}", a.value)),
            b(format!("{:.2}", a.cpu_s)),
            a.steps,
            a.sweeps_per_step,
            100.0 * a.unconverged,
            a.law_residual,
            a.force_residual,
            a.overlap_d,
            a.rho,
            a.d_rho,
            a.d_z,
            a.d_a
        );
        csv.row([
            a.knob.to_string(),
            a.value.to_string(),
            a.is_default.to_string(),
            a.cpu_s.to_string(),
            a.steps.to_string(),
            a.sweeps_per_step.to_string(),
            a.unconverged.to_string(),
            a.law_residual.to_string(),
            a.force_residual.to_string(),
            a.overlap_d.to_string(),
            a.rho.to_string(),
            a.d_rho.to_string(),
            a.d_z.to_string(),
            a.d_a.to_string(),
        ])?;
    }
    write_file(&out.join("bench/accuracy.csv"), csv)?;
    pareto(
        &out.join("bench/pareto.png"),
        &rows,
        r.cpu_s,
        2.0 * sigma / std::f64::consts::PI.sqrt(),
    )?;
    let front = pareto_front(&rows);
    let _ = writeln!(
        md,
        "\n![CPU time against |Δρ|](bench/pareto.png)\n\nOn the Pareto front (no other setting \
         both cheaper and closer to the reference in ρ): {}.\n",
        front
            .iter()
            .map(|&i| format!("{} = {}", rows[i].knob, rows[i].value))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(rows)
}

/// Indices of the rows no other row dominates in (CPU, |Δρ|).
fn pareto_front(rows: &[AccRow]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| {
            !rows.iter().enumerate().any(|(j, b)| {
                j != i
                    && b.cpu_s <= rows[i].cpu_s
                    && b.d_rho <= rows[i].d_rho
                    && (b.cpu_s < rows[i].cpu_s || b.d_rho < rows[i].d_rho)
            })
        })
        .collect()
}

fn pareto(path: &Path, rows: &[AccRow], ref_cpu: f64, floor: f64) -> Result<()> {
    crate::app::figures::register_font();
    let xs = rows.iter().map(|r| r.cpu_s).chain([ref_cpu]);
    let (x0, x1) = xs.fold((f64::INFINITY, 0.0f64), |a, x| (a.0.min(x), a.1.max(x)));
    let y1 = rows.iter().map(|r| r.d_rho).fold(floor, f64::max) * 1.15 + 1e-6;
    let root = BitMapBackend::new(path, (800, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption("CD accuracy against CPU time", ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(((x0 * 0.7).max(1e-4)..(x1 * 1.4)).log_scale(), 0.0..y1)?;
    c.configure_mesh()
        .x_desc("CPU time of one run (s, log)")
        .y_desc("|Δρ| from the reference")
        .label_style(("sans-serif", 14))
        .draw()?;
    c.draw_series(LineSeries::new(
        [((x0 * 0.7).max(1e-4), floor), (x1 * 1.4, floor)],
        BLACK.mix(0.4),
    ))?
    .label("decorrelated-seed floor 2σ/√π")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.4)));
    let knobs: Vec<String> = {
        let mut k: Vec<String> = rows.iter().map(|r| r.knob.clone()).collect();
        k.dedup();
        k
    };
    for (ki, k) in knobs.iter().enumerate() {
        let col = crate::app::figures::COLORS[ki % crate::app::figures::COLORS.len()];
        let pts: Vec<&AccRow> = rows.iter().filter(|r| &r.knob == k).collect();
        c.draw_series(LineSeries::new(
            pts.iter().map(|r| (r.cpu_s, r.d_rho)),
            col.stroke_width(2),
        ))?
        .label(k.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        for r in pts {
            let size = if r.is_default { 7 } else { 4 };
            c.draw_series([Circle::new((r.cpu_s, r.d_rho), size, col.filled())])?;
            c.draw_series([Text::new(
                format!("{}", r.value),
                (r.cpu_s, r.d_rho),
                ("sans-serif", 12).into_font().color(&col),
            )])?;
        }
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// CA cost per disk against N and θc.
fn ca_scaling(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CA: cost per disk\n\nMedian CPU time of a whole CA deposition over repeats, per \
         disk. Two shapes: a fixed 32 d box (the bed grows tall) and a box widened with N \
         (32 d per 1000 disks, so the bed keeps the height of a 1000-disk bed).\n\n\
         | N | box | θc | CPU (s) | ns / disk | relaxation steps / disk |\n|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "n",
        "width_d",
        "theta_c",
        "cpu_s",
        "ns_per_disk",
        "steps_per_disk",
    ])?;
    let mut cases = Vec::new();
    let mut n = 1000;
    while n <= size.ca_max {
        if n <= 100_000 {
            cases.push((n, 32.0, 40.0));
        }
        cases.push((n, 32.0 * n as f64 / 1000.0, 40.0));
        n *= 10;
    }
    for tc in [0.0, 15.0, 30.0, 60.0, 75.0, 90.0] {
        cases.push((10_000.min(size.ca_max), 32.0 * 10.0, tc));
    }
    cases.dedup();
    for (n, w, tc) in cases {
        progress(&format!("CA: {n} disks, width {w} d, θc = {tc}"));
        let mut s = gauss_seidel_scene();
        s.disks.count = n;
        s.box_.width_d = w;
        s.theta_c_deg = tc;
        s.validate()?;
        let reps = if n >= 1_000_000 {
            1
        } else if n >= 100_000 {
            size.repeats.min(3)
        } else {
            size.repeats.max(3)
        };
        let mut t = Vec::new();
        let mut steps = 0;
        for _ in 0..reps {
            let (res, cpu) = timed(|| deposition::deposit_ca(&s, &mut ()));
            let (bed, st) = res?;
            steps = st.steps;
            std::hint::black_box(bed);
            t.push(cpu);
        }
        let cpu = median(&t);
        let _ = writeln!(
            md,
            "| {n} | {w} d | {tc}° | {cpu:.4} | {:.0} | {:.2} |",
            cpu / n as f64 * 1e9,
            steps as f64 / n as f64
        );
        csv.row([
            n.to_string(),
            w.to_string(),
            tc.to_string(),
            cpu.to_string(),
            (cpu / n as f64 * 1e9).to_string(),
            (steps as f64 / n as f64).to_string(),
        ])?;
    }
    write_file(&out.join("bench/ca_scaling.csv"), csv)?;
    Ok(())
}

/// Per-step cost of CD on a bed of `n` disks: a CA bed relaxed by CD for
/// `steps` steps (whatever it does in them).
fn cd_step_cost(n: i64, steps: u32) -> Result<(f64, CdStats)> {
    let mut s = gauss_seidel_scene();
    s.method = Method::CaRelax;
    s.theta_c_deg = 40.0;
    s.disks.count = n;
    s.validate()?;
    let (mut bed, _) = deposition::deposit_ca(&s, &mut ())?;
    let mut solver = Solver::new(&s, &bed);
    let mut stats = CdStats::default();
    let cap = steps as f64 * s.cd.dt - 0.5 * s.cd.dt;
    let (res, cpu) = timed(|| cd::settle(&mut solver, &mut bed, &mut stats, -1.0, cap, &mut ()));
    res.map_err(anyhow::Error::from)?;
    stats.finish();
    Ok((cpu, stats))
}

fn cd_scaling(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CD: cost against N and box width\n\nFull CD depositions (θc = 40°, width 32 d, \
         defaults):\n\n| N | CPU (s) | steps | steps / disk | sweeps / step | contacts | visits / \
         sweep | ns / visit | CPU / step (ms) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "kind",
        "n",
        "width_d",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "contacts",
        "visits",
    ])?;
    let row =
        |md: &mut String, csv: &mut Csv, kind: &str, n: i64, w: f64, cpu: f64, st: &CdStats| {
            let visits_per_sweep = st.visits as f64 / st.sweeps.max(1) as f64;
            let _ = writeln!(
                md,
                "| {n}{} | {cpu:.2} | {} | {} | {:.0} | {:.0} | {:.0} | {:.1} | {:.3} |",
                if kind == "width" {
                    format!(" (width {w} d)")
                } else {
                    String::new()
                },
                st.steps,
                if kind == "relax-40-steps" {
                    "—".to_string()
                } else {
                    format!("{:.1}", st.steps as f64 / n as f64)
                },
                st.mean_sweeps_per_step,
                st.mean_contacts,
                visits_per_sweep,
                cpu / st.visits.max(1) as f64 * 1e9,
                cpu / st.steps.max(1) as f64 * 1e3
            );
            csv.row([
                kind.to_string(),
                n.to_string(),
                w.to_string(),
                cpu.to_string(),
                st.steps.to_string(),
                st.mean_sweeps_per_step.to_string(),
                st.mean_contacts.to_string(),
                st.visits.to_string(),
            ])
        };
    for &n in size.cd_full {
        progress(&format!("CD deposition: {n} disks"));
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.disks.count = n;
        let r = cd_run(&s)?;
        row(md, &mut csv, "deposition", n, 32.0, r.cpu_s, &r.stats)?;
    }
    let _ = writeln!(
        md,
        "\nPer-step cost on larger beds: a CA bed (θc = 40°, width 32 d) relaxed by CD for 40 \
         steps (it collapses, so most steps run to the sweep cap: this isolates the work of a \
         sweep):\n\n| N | CPU (s) | steps | steps / disk | sweeps / step | contacts | visits / \
         sweep | ns / visit | CPU / step (ms) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &n in size.cd_step_beds {
        progress(&format!("CD steps on a {n}-disk bed"));
        let (cpu, st) = cd_step_cost(n, 40)?;
        row(md, &mut csv, "relax-40-steps", n, 32.0, cpu, &st)?;
    }
    let _ = writeln!(
        md,
        "\nBox width at fixed N (full CD depositions):\n\n| N | CPU (s) | steps | steps / disk | \
         sweeps / step | contacts | visits / sweep | ns / visit | CPU / step (ms) \
         |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &w in size.cd_widths {
        progress(&format!("CD deposition: width {w} d"));
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.disks.count = size.cd_width_disks;
        s.box_.width_d = w;
        let r = cd_run(&s)?;
        row(
            md,
            &mut csv,
            "width",
            size.cd_width_disks,
            w,
            r.cpu_s,
            &r.stats,
        )?;
    }
    write_file(&out.join("bench/cd_scaling.csv"), csv)?;
    Ok(())
}

/// Gauss–Seidel alone against Gauss–Seidel with conjugate-gradient steps,
/// over θc: cost, and ρ of CD against CA for the same release sequences.
fn solver_choice(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CD solver: Gauss–Seidel alone or with conjugate-gradient steps\n\n{} disks, width \
         {} d, seeds 1–{}, paired: the CA packing and the CD deposition of the same release \
         sequence. Gap = ρ CD − ρ CA (mean ± seed-to-seed σ). Where CA packings are statically \
         admissible (θc ≥ 89°, `granrec::analysis::statics`) an exact solver gives a gap near zero; \
         **bold**: the default for that θc (CG steps from θc = 70°).\n\n| θc | solver | CPU \
         per run (s) | steps | sweeps / step | unconverged steps | ρ CA | ρ CD | gap \
         |\n|---|---|---|---|---|---|---|---|---|",
        size.solver_disks, size.acc_width_d, size.seeds
    );
    let mut csv = Csv::new(&[
        "theta_c",
        "krylov",
        "default",
        "seed",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "unconverged_steps",
        "rho_ca",
        "rho_cd",
    ])?;
    for &tc in size.solver_angles {
        for krylov in [false, true] {
            progress(&format!("CD solver: θc = {tc}°, CG steps {krylov}"));
            let (mut cpu, mut steps, mut sweeps, mut capped) = (0.0, 0.0, 0.0, 0.0);
            let (mut ca, mut cdr, mut gaps) = (Vec::new(), Vec::new(), Vec::new());
            let mut is_default = false;
            for seed in 1..=size.seeds {
                let mut s = gauss_seidel_scene();
                s.disks.count = size.solver_disks;
                s.box_.width_d = size.acc_width_d;
                s.theta_c_deg = tc;
                s.release.seed = seed;
                s.method = Method::Ca;
                let rho_ca = deposition::run(&s, &mut ())?
                    .metrics
                    .rho
                    .unwrap_or(f64::NAN);
                s.method = Method::Cd;
                is_default = cd::CdParams::from_scene(&s).krylov == krylov;
                s.cd.krylov = Some(krylov);
                let r = cd_run(&s)?;
                let rho_cd = r.metrics.rho.unwrap_or(f64::NAN);
                let st = &r.stats;
                csv.row([
                    tc.to_string(),
                    krylov.to_string(),
                    is_default.to_string(),
                    seed.to_string(),
                    r.cpu_s.to_string(),
                    st.steps.to_string(),
                    st.mean_sweeps_per_step.to_string(),
                    st.unconverged_steps.to_string(),
                    rho_ca.to_string(),
                    rho_cd.to_string(),
                ])?;
                let n = size.seeds as f64;
                cpu += r.cpu_s / n;
                steps += st.steps as f64 / n;
                sweeps += st.mean_sweeps_per_step / n;
                capped += st.unconverged_steps as f64 / st.steps.max(1) as f64 / n;
                ca.push(rho_ca);
                cdr.push(rho_cd);
                gaps.push(rho_cd - rho_ca);
            }
            let b = |t: String| if is_default { format!("**{t}**") } else { t };
            let _ = writeln!(
                md,
                "| {tc}° | {} | {} | {steps:.0} | {sweeps:.0} | {:.1}% | {:.4} | {:.4} | {} |",
                b(if krylov {
                    "GS + CG".into()
                } else {
                    "GS".into()
                }),
                b(format!("{cpu:.2}")),
                100.0 * capped,
                mean(&ca),
                mean(&cdr),
                b(format!(
                    "{:+.4} ± {:.4}",
                    mean(&gaps),
                    if gaps.len() > 1 { std_dev(&gaps) } else { 0.0 }
                )),
            );
        }
    }
    write_file(&out.join("bench/solver.csv"), csv)?;
    Ok(())
}

/// Median ns per local solve of each law over a fixed set of problems.
fn local_solve_ns(law: &cd::law::Law, repeats: usize) -> f64 {
    let w = cd::law::Delassus::new(1.0, 2.0, 1.0, 1.0, 2.0, 1.0);
    let mut x = 0.123_f64;
    let mut next = || {
        x = (x * 9301.0 + 49297.0) % 233280.0;
        x / 233280.0 * 2.0 - 1.0
    };
    let ps: Vec<[f64; 3]> = (0..1024).map(|_| [next() - 0.5, next(), next()]).collect();
    let mut t = Vec::new();
    for _ in 0..repeats.max(5) {
        let (acc, cpu) = timed(|| {
            let mut acc = 0.0;
            for _ in 0..200 {
                for uf in &ps {
                    let s = cd::law::solve(std::hint::black_box(law), &w, *uf, 0.0, 1.0);
                    acc += s.rn + s.rt + s.m;
                }
            }
            acc
        });
        std::hint::black_box(acc);
        t.push(cpu / (200.0 * 1024.0) * 1e9);
    }
    median(&t)
}

fn effects(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    use cd::law::Law;
    let _ = writeln!(
        md,
        "\n## Effects: what each costs\n\nThe local problem of one contact, by the law a scene's \
         `[effects]` compose (median over batches of 204 800 solves; restitution is not in the \
         local solve but in the normal target, one relative velocity per contact per step):\n\n| law | rows solved | ns / \
         solve |\n|---|---|---|"
    );
    let mut csv = Csv::new(&["what", "case", "ns_or_cpu_s", "steps", "sweeps_per_step"])?;
    let laws = [
        (
            "no rolling, no sliding (θc = 0)",
            "normal + tangential",
            Law {
                mu_s: f64::INFINITY,
                mu_r: 0.0,
                restitution: 0.0,
            },
        ),
        (
            "rolling friction, no sliding (paper)",
            "normal + tangential + rolling",
            Law {
                mu_s: f64::INFINITY,
                mu_r: 0.84,
                restitution: 0.0,
            },
        ),
        (
            "rolling + Coulomb sliding μs = 0.5",
            "+ cone projection",
            Law {
                mu_s: 0.5,
                mu_r: 0.84,
                restitution: 0.0,
            },
        ),
        (
            "rigid rolling (θc = 90°)",
            "stick only",
            Law {
                mu_s: f64::INFINITY,
                mu_r: f64::INFINITY,
                restitution: 0.0,
            },
        ),
    ];
    for (name, rows, law) in laws {
        let ns = local_solve_ns(&law, size.repeats);
        let _ = writeln!(md, "| {name} | {rows} | {ns:.1} |");
        csv.row(["local", name, ns.to_string().as_str(), "", ""])?;
    }
    let _ = writeln!(
        md,
        "\nWhole runs of the same release sequence ({} disks, width 16 d, seed 1; each effect \
         changes the trajectory, so steps and sweeps differ too; median CPU of {} repeats):\n\n\
         | run | CPU (s) | steps | sweeps / step | ρ |\n|---|---|---|---|---|",
        size.effect_disks, size.repeats
    );
    let base = {
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.disks.count = size.effect_disks;
        s.box_.width_d = 16.0;
        s
    };
    type Variant = (&'static str, Box<dyn Fn(&mut Scene)>);
    let variants: Vec<Variant> = vec![
        ("CD, paper law (θc = 40°)", Box::new(|_| {})),
        (
            "CD, rolling friction off",
            Box::new(|s| s.effects.rolling_friction = false),
        ),
        (
            "CD, + Coulomb μs = 0.5",
            Box::new(|s| s.effects.sliding_friction = Some(0.5)),
        ),
        (
            "CD, + restitution 0.5",
            Box::new(|s| s.effects.restitution = 0.5),
        ),
        ("CA (no CD code runs)", Box::new(|s| s.method = Method::Ca)),
    ];
    for (name, f) in variants {
        progress(&format!("effects: {name}"));
        let mut s = base.clone();
        f(&mut s);
        let mut t = Vec::new();
        let mut last = None;
        for _ in 0..size.repeats {
            let (out, cpu) = timed(|| deposition::run(&s, &mut ()));
            t.push(cpu);
            last = Some(out?);
        }
        let o = last.expect("at least one repeat");
        let cpu = median(&t);
        let (steps, sps) =
            o.cd.as_ref()
                .map(|c| {
                    (
                        c.steps.to_string(),
                        format!("{:.0}", c.mean_sweeps_per_step),
                    )
                })
                .unwrap_or(("—".into(), "—".into()));
        let _ = writeln!(
            md,
            "| {name} | {cpu:.3} | {steps} | {sps} | {:.4} |",
            o.metrics.rho.unwrap_or(f64::NAN)
        );
        csv.row([
            "run",
            name,
            cpu.to_string().as_str(),
            steps.as_str(),
            sps.as_str(),
        ])?;
    }
    #[cfg(feature = "rerun")]
    recording_levels(size, &base, md, &mut csv)?;
    write_file(&out.join("bench/effects.csv"), csv)?;
    Ok(())
}

#[cfg(feature = "rerun")]
fn recording_levels(size: &Size, base: &Scene, md: &mut String, csv: &mut Csv) -> Result<()> {
    use crate::record::{Level, Recorder};
    let _ = writeln!(
        md,
        "\nRecording levels: the same CD run headless and recorded to an .rrd file, alternating, \
         median CPU of {} repeats each (the recorder's encoder threads are not in the CPU \
         time; the wall ratio is given too):\n\n| level | headless CPU (s) | recorded CPU (s) | CPU \
         ratio | wall ratio | file (MB) |\n|---|---|---|---|---|---|",
        size.repeats
    );
    let dir = tempfile::tempdir()?;
    for level in [Level::Particles, Level::Steps, Level::Iterations] {
        progress(&format!("recording level {level:?}"));
        let path = dir.path().join(format!("{level:?}.rrd"));
        let (mut th, mut tr, mut wh, mut wr) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..size.repeats {
            let w = Instant::now();
            let (r, cpu) = timed(|| deposition::run(base, &mut ()));
            r?;
            th.push(cpu);
            wh.push(w.elapsed().as_secs_f64());
            let w = Instant::now();
            let (r, cpu) = timed(|| -> Result<()> {
                let stream = rerun::RecordingStreamBuilder::new("granrec").save(&path)?;
                stream.set_log_time_enabled(false);
                let mut rec = Recorder::new(stream, level, base);
                deposition::run(base, &mut rec)?;
                rec.finish()?;
                Ok(())
            });
            r?;
            tr.push(cpu);
            wr.push(w.elapsed().as_secs_f64());
        }
        let (h, r) = (median(&th), median(&tr));
        let wratio = median(&wr) / median(&wh);
        let mb = std::fs::metadata(&path)?.len() as f64 / 1e6;
        let _ = writeln!(
            md,
            "| {level:?} | {h:.3} | {r:.3} | {:.2} | {wratio:.2} | {mb:.2} |",
            r / h
        );
        csv.row([
            "recording".to_string(),
            format!("{level:?}"),
            r.to_string(),
            String::new(),
            String::new(),
        ])?;
    }
    Ok(())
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
         [physics.md](physics.md#accuracy-and-cost).\n",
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
