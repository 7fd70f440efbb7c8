//! `granrec bench --solvers`: the two CD step solvers side by side, run by
//! run, on the same scenes: the default Newton solver (`cd.solver =
//! "newton"`, every setting at its default) and the paper's nonlinear
//! Gauss–Seidel (`"nlgs"`), with the CA packing of the same release
//! sequence for reference.
//!
//! Writes `bench/solvers.csv` (one row per run) and `bench/solvers.md`: the
//! runs' table, the medians and ratios of the groups both solvers ran, and
//! each stage's share of a run's time (`CdStats::stage_cpu_s`: the stage
//! timing is switched on here). Thread CPU time, every run sequential on
//! one thread.
//!
//! The suite: 1000 disks on 32 d at 40°, both solvers, seeds 1–3; 500 disks
//! at 40°, both and Newton without the split at the bed at rest
//! (`newton-whole`, `cd.split = false`), seeds 1–3; at 90° Newton only,
//! seeds 1–4 (Gauss–Seidel's 1000-disk runs there take 6–10 minutes each);
//! 150 disks on 16 d at 10°–90°, seeds 1–4, both. `--scaling` instead grows
//! the bed at θc = 90° (Newton 250 to 4000 disks) and 40° (Newton 250 to
//! 2000), Gauss–Seidel at 250 and 500 at both (seed 1, 32 d), into
//! `bench/solvers-scaling.*`; `--quick` runs one tiny bed into
//! `bench/solvers-quick.*`.
//!
//! The suite takes hours, so it resumes: rows already in the CSV are kept
//! and not run again, and the CSV is rewritten whole (never appended to) as
//! each run ends, so an interrupted suite leaves every finished run and no
//! half-written row. A CSV with another header (another version of this
//! bench, or a file that is not its) is refused before any run. `--render`
//! runs nothing and only writes the page from the CSV's rows.

use super::timed;
use crate::analysis::stats::median;
use crate::app::output::{Csv, Sink};
use crate::cd::SolverKind;
use crate::scene::{Method, Scene};
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Which table the solvers' bench writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Suite {
    /// The paper's size and the small beds over θc (`bench/solvers.*`).
    Main,
    /// The bed grown at 90° and 40° (`bench/solvers-scaling.*`).
    Scaling,
    /// One tiny bed (`bench/solvers-quick.*`), for checking the bench.
    Quick,
}

impl Suite {
    fn stem(self) -> &'static str {
        match self {
            Suite::Main => "solvers",
            Suite::Scaling => "solvers-scaling",
            Suite::Quick => "solvers-quick",
        }
    }

    fn flags(self) -> &'static str {
        match self {
            Suite::Main => "",
            Suite::Scaling => " --scaling",
            Suite::Quick => " --quick",
        }
    }
}

/// A group of runs: one bed, its seeds, both solvers.
struct Group {
    particles: usize,
    width_d: f64,
    theta_c: f64,
    seeds: std::ops::Range<u64>,
    /// Also the Newton solver without the split at the bed at rest.
    whole: bool,
    /// Gauss–Seidel too (its large beds cost minutes to hours each).
    nlgs: bool,
}

const HEADER: [&str; 32] = [
    "particles",
    "width_d",
    "theta_c",
    "seed",
    "solver",
    "cpu_s",
    "steps",
    "quiescent_steps",
    "newton_iterations",
    "factorizations",
    "factor_solves",
    "fallbacks",
    "wait_cap_hits",
    "unconverged_steps",
    "max_law_residual",
    "force_imbalance",
    "max_overlap_d",
    "rho",
    "rho_ca",
    "split_steps",
    "split_failures",
    "bed_factorizations",
    "projection_capped_steps",
    "projection_direct_phases",
    "cpu_setup_s",
    "cpu_gauss_seidel_s",
    "cpu_split_moving_s",
    "cpu_split_bed_s",
    "cpu_split_other_s",
    "cpu_whole_step_s",
    "cpu_projection_s",
    "cpu_other_s",
];

/// The columns that name a run (the rest are its results).
const KEY: usize = 5;

fn groups(suite: Suite) -> Vec<Group> {
    let one = |particles, width_d, theta_c, seeds, nlgs| Group {
        particles,
        width_d,
        theta_c,
        seeds,
        whole: false,
        nlgs,
    };
    match suite {
        Suite::Quick => vec![one(20, 8.0, 90.0, 1..2, true)],
        Suite::Scaling => {
            // The 90° limit (every contact stuck) to 4000 disks, and the
            // paper's main angle to 2000: there the Newton solver took
            // 1601 s of CPU (its hard steps multiply, docs/choices.md,
            // "The Newton step solver and its split"), so 4000 disks would take hours.
            // Gauss–Seidel up to 500 disks.
            let at = |theta_c: f64, sizes: &'static [usize]| {
                sizes
                    .iter()
                    .map(move |&n| one(n, 32.0, theta_c, 1..2, n <= 500))
            };
            at(90.0, &[250, 500, 1000, 2000, 4000])
                .chain(at(40.0, &[250, 500, 1000, 2000]))
                .collect()
        }
        Suite::Main => {
            let mut g = vec![
                one(1000, 32.0, 40.0, 1..4, true),
                Group {
                    whole: true,
                    ..one(500, 32.0, 40.0, 1..4, true)
                },
                one(1000, 32.0, 90.0, 1..5, false),
            ];
            for theta_c in [10.0, 30.0, 50.0, 70.0, 90.0] {
                g.push(one(150, 16.0, theta_c, 1..5, true));
            }
            g
        }
    }
}

/// The rows of an existing CSV of this bench (none if there is no file).
fn read_rows(path: &Path) -> Result<Vec<Vec<String>>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut r = csv::ReaderBuilder::new()
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let header = r
        .headers()
        .with_context(|| format!("{}: not a CSV file", path.display()))?;
    if header.iter().ne(HEADER.iter().copied()) {
        bail!(
            "{}: not a results file of this version of `granrec bench --solvers` (its header \
             differs); move it away and run again",
            path.display()
        );
    }
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.with_context(|| format!("{}: a malformed row", path.display()))?;
        rows.push(rec.iter().map(str::to_string).collect::<Vec<_>>());
    }
    Ok(rows)
}

fn write_rows(path: &Path, rows: &[Vec<String>]) -> Result<()> {
    let mut csv = Csv::new(&HEADER)?;
    for r in rows {
        csv.row(r)?;
    }
    Sink::create(path)?.commit(&csv.into_bytes()?)
}

/// One run of the bench: a group's bed, a seed, a solver.
struct Run {
    particles: usize,
    width_d: f64,
    theta_c: f64,
    seed: u64,
    solver: SolverKind,
    split: bool,
    /// Its first CSV columns.
    key: Vec<String>,
}

/// Runs `run` (and the CA packing of its release sequence): its CSV row.
fn run_one(run: Run) -> Result<Vec<String>> {
    let mut s = Scene::default();
    s.disks.count = run.particles as i64;
    s.box_.width_d = run.width_d;
    s.theta_c_deg = run.theta_c;
    s.release.seed = run.seed as i64;
    s.method = Method::Ca;
    s.validate()?;
    let ca = crate::deposition::run(&s, &mut ())?;
    s.method = Method::Cd;
    s.cd.solver = run.solver;
    s.cd.split = run.split;
    let (cd, cpu) = timed(|| crate::deposition::run(&s, &mut ()));
    let cd = cd?;
    let c = cd.cd.as_ref().context("a CD run without CD statistics")?;
    let mut row = run.key;
    row.extend([
        format!("{cpu:.3}"),
        c.steps.to_string(),
        c.quiescent_steps.to_string(),
        c.newton_iterations.to_string(),
        c.factorizations.to_string(),
        c.factor_solves.to_string(),
        c.fallbacks.to_string(),
        c.wait_cap_hits.to_string(),
        c.unconverged_steps.to_string(),
        format!("{:e}", c.max_law_residual),
        format!("{:e}", c.final_force_imbalance),
        format!("{:e}", c.final_max_overlap_d),
        format!("{:.6}", cd.metrics.rho.unwrap_or(f64::NAN)),
        format!("{:.6}", ca.metrics.rho.unwrap_or(f64::NAN)),
        c.split_steps.to_string(),
        c.split_failures.to_string(),
        c.bed_factorizations.to_string(),
        c.projection_capped_steps.to_string(),
        c.projection_direct_phases.to_string(),
    ]);
    row.extend(c.stage_cpu_s.named().iter().map(|(_, t)| format!("{t:.6}")));
    Ok(row)
}

/// Runs the suite's missing rows (none with `render`) and writes its CSV
/// and page into `out/bench/`; returns the two paths.
pub fn run(suite: Suite, render: bool, out: &Path, progress: bool) -> Result<[PathBuf; 2]> {
    let dir = out.join("bench");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let csv_path = dir.join(format!("{}.csv", suite.stem()));
    let md_path = dir.join(format!("{}.md", suite.stem()));
    let mut rows = read_rows(&csv_path)?;
    // Fail now, not after hours of runs, if the page cannot be written.
    let page = Sink::create(&md_path)?;
    if render && rows.is_empty() {
        bail!("{}: no runs to render", csv_path.display());
    }
    crate::observe::clock::time_stages(true);
    let mut todo = Vec::new();
    for g in groups(suite) {
        for seed in g.seeds.clone() {
            let mut variants = Vec::new();
            if g.nlgs {
                variants.push((SolverKind::Nlgs, true, "nlgs"));
            }
            variants.push((SolverKind::Newton, true, "newton"));
            if g.whole {
                variants.push((SolverKind::Newton, false, "newton-whole"));
            }
            for (solver, split, name) in variants {
                let key = vec![
                    g.particles.to_string(),
                    g.width_d.to_string(),
                    g.theta_c.to_string(),
                    seed.to_string(),
                    name.to_string(),
                ];
                if !render && !rows.iter().any(|r| r[..KEY] == key[..]) {
                    todo.push(Run {
                        particles: g.particles,
                        width_d: g.width_d,
                        theta_c: g.theta_c,
                        seed,
                        solver,
                        split,
                        key,
                    });
                }
            }
        }
    }
    let bar = crate::app::progress::bar(todo.len() as u64, "runs", progress);
    for run in todo {
        bar.set_message(format!(
            "{} disks, θc {}°, seed {}, {}",
            run.particles, run.theta_c, run.seed, run.key[4]
        ));
        rows.push(run_one(run)?);
        write_rows(&csv_path, &rows)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    page.commit(markdown(&rows, suite)?.as_bytes())?;
    Ok([csv_path, md_path])
}

/// The page: the runs' table with the per-step columns derived, the
/// medians and ratios of each bed both solvers ran, each stage's share of
/// a run, and (scaling) the CPU per step.
fn markdown(rows: &[Vec<String>], suite: Suite) -> Result<String> {
    let num = |r: &[String], i: usize| -> Result<f64> {
        r[i].parse::<f64>()
            .with_context(|| format!("column {} of {r:?}", HEADER[i]))
    };
    let mut md = format!(
        "# The CD step solvers side by side\n\n<!-- generated by `granrec bench --solvers{flags}`; \
         do not edit by hand -->\n\nProduced by `cargo run --release -- bench --solvers{flags} \
         --out docs` (`--render` rewrites this page from `{stem}.csv` without running). One row \
         per run, every run sequential on one thread, thread CPU time; `newton` is the default \
         solver at its defaults, `nlgs` the paper's Gauss–Seidel, `newton-whole` the Newton \
         solver without the split (`cd.split = false`). Per-step columns count the steps that \
         needed a solve (not quiescent). ρ CA is the CA packing of the same release \
         sequence.\n\n",
        flags = suite.flags(),
        stem = suite.stem()
    );
    md.push_str(
        "| disks | width (d) | θc | seed | solver | CPU (s) | steps | quiescent | split | split failed | Newton it./step | factorizations/step | bed factorizations/step | corrected solves/step | GS fallbacks | wait-cap hits | unconverged | projection at its cap | projection direct phases | max law residual (g·dt) | force imbalance (m g) | overlap (d) | ρ | ρ CA |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut per_step = String::new();
    let mut stages = String::from(
        "\nWhere the CPU time goes: each stage's share of the run's thread CPU time (`CdStats::stage_cpu_s`; the split's columns include its attempts that failed, \"whole step\" is the whole-step Newton solve of the steps the split handed back, or of every solved step without the split, and its Gauss–Seidel fallback).\n\n| disks | width (d) | θc | seed | solver | CPU (s) | setup and quiescence | Gauss–Seidel | split: moving part | split: bed | split: other | whole step | projection | other | outside the steps |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let (steps, quiet) = (num(r, 6)?, num(r, 7)?);
        let solved = (steps - quiet).max(1.0);
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {} | {:.0} % | {:.0} % | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {} | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} |",
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            num(r, 5)?,
            r[6],
            100.0 * quiet / steps.max(1.0),
            100.0 * num(r, 19)? / solved,
            r[20],
            num(r, 8)? / solved,
            num(r, 9)? / solved,
            num(r, 21)? / solved,
            num(r, 10)? / solved,
            r[11],
            r[12],
            r[13],
            r[22],
            r[23],
            num(r, 14)?,
            num(r, 15)?,
            num(r, 16)?,
            num(r, 17)?,
            num(r, 18)?,
        )?;
        let cpu = num(r, 5)?.max(1e-12);
        let mut line = format!(
            "| {} | {} | {} | {} | {} | {:.2} |",
            r[0], r[1], r[2], r[3], r[4], cpu
        );
        let mut inside = 0.0;
        for i in 24..HEADER.len() {
            inside += num(r, i)?;
            write!(line, " {:.0} % |", 100.0 * num(r, i)? / cpu)?;
        }
        write!(line, " {:.0} % |", 100.0 * (cpu - inside) / cpu)?;
        writeln!(stages, "{line}")?;
        writeln!(
            per_step,
            "| {} | {} | {} | {:.3} |",
            r[0],
            r[2],
            r[4],
            1e3 * num(r, 5)? / steps.max(1.0)
        )?;
    }
    md.push_str(&side_by_side(rows)?);
    md.push_str(&stages);
    if suite == Suite::Scaling {
        md.push_str(
            "\nCPU per time step (ms), all steps counted:\n\n| disks | θc | solver | CPU per step \
             (ms) |\n|---|---|---|---|\n",
        );
        md.push_str(&per_step);
    }
    let total: f64 = rows.iter().map(|r| num(r, 5)).sum::<Result<f64>>()?;
    writeln!(
        md,
        "\nCPU time of all {} runs (the sum of the CSV's `cpu_s`): {:.0} s.",
        rows.len(),
        total
    )?;
    Ok(md)
}

/// Per bed (disks, width, θc) run by more than one solver: each solver's
/// median CPU time and unconverged steps over the seeds, and the ratio of
/// Gauss–Seidel's CPU time to each, as medians and as the range of the
/// paired (same seed) ratios.
fn side_by_side(rows: &[Vec<String>]) -> Result<String> {
    let mut beds: Vec<&[String]> = Vec::new();
    for r in rows {
        if !beds.iter().any(|b| b[..] == r[..3]) {
            beds.push(&r[..3]);
        }
    }
    let mut out = String::from(
        "\nSide by side, per bed (medians over its seeds; \"× less than nlgs\": the ratio of \
         the medians, then the range of the ratios seed by seed):\n\n| disks | width (d) | θc | \
         solver | seeds | median CPU (s) | × less than nlgs | median unconverged steps \
         |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut any = false;
    for b in beds {
        let of = |solver: &str| -> Vec<&Vec<String>> {
            rows.iter()
                .filter(|r| r[..3] == b[..] && r[4] == solver)
                .collect()
        };
        let cpu = |r: &Vec<String>| r[5].parse::<f64>().unwrap_or(f64::NAN);
        let nlgs = of("nlgs");
        if nlgs.is_empty() {
            continue;
        }
        let nlgs_median = median(&nlgs.iter().map(|r| cpu(r)).collect::<Vec<_>>());
        for solver in ["nlgs", "newton", "newton-whole"] {
            let runs = of(solver);
            if runs.is_empty() {
                continue;
            }
            any |= solver != "nlgs";
            let m = median(&runs.iter().map(|r| cpu(r)).collect::<Vec<_>>());
            let unconverged = median(
                &runs
                    .iter()
                    .map(|r| r[13].parse::<f64>().unwrap_or(f64::NAN))
                    .collect::<Vec<_>>(),
            );
            let ratio = if solver == "nlgs" {
                "—".to_string()
            } else {
                let paired: Vec<f64> = runs
                    .iter()
                    .filter_map(|r| nlgs.iter().find(|g| g[3] == r[3]).map(|g| cpu(g) / cpu(r)))
                    .collect();
                let lo = paired.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = paired.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if paired.len() < 2 {
                    format!("{:.1}×", nlgs_median / m)
                } else {
                    format!("{:.1}× ({lo:.1}–{hi:.1}×)", nlgs_median / m)
                }
            };
            writeln!(
                out,
                "| {} | {} | {} | {solver} | {} | {m:.2} | {ratio} | {unconverged:.0} |",
                b[0],
                b[1],
                b[2],
                runs.len()
            )?;
        }
    }
    Ok(if any { out } else { String::new() })
}
