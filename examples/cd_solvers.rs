//! The two CD step solvers side by side, run by run, on the same scenes:
//! the default Newton solver (`cd.solver = "newton"`, the projection's
//! direct phase at its default: on below θc = 12.5°) and the paper's
//! nonlinear Gauss–Seidel (`"nlgs"`). Writes `OUT.csv` (one row per run,
//! appended as each run ends) and `OUT.md` (the table, rendered from
//! the CSV, and a second table of each stage's share of a run's time,
//! from `CdStats::stage_cpu_s`: the stage timing is switched on here).
//! Thread CPU time; every run sequential on one thread. A CSV written by
//! another version of the bench (other columns) is refused.
//!
//! `cargo run --release --example cd_solvers -- docs/bench/solvers`
//! (1000 disks at 40°, both solvers, seeds 1–3; 500 disks at 40°, both
//! and Newton without the split at the bed at rest (`newton-whole`,
//! `cd.split = false`), seeds 1–3; at 90° Newton only, seeds 1–4; 150
//! disks on 16 d at 10°–90°, seeds 1–4, both). Rows already in
//! `OUT.csv` are kept and not run again, so an interrupted run resumes.
//! `--scaling` instead grows the bed at θc = 90° (Newton 250 to 4000
//! disks) and 40° (Newton 250 to 2000), Gauss–Seidel 250 and 500 at both
//! (seed 1, 32 d), into
//! `OUT-scaling.*`. `--quick` runs one tiny bed. `--render` runs nothing and
//! only writes `OUT.md` from the rows in `OUT.csv`.
use anyhow::{Context, Result};
use granrec::bench::timed;
use granrec::cd::SolverKind;
use granrec::scene::{Method, Scene};
use std::fmt::Write as _;

struct Group {
    particles: usize,
    width_d: f64,
    theta_c: f64,
    seeds: std::ops::Range<u64>,
    /// Also the Newton solver without the split at the bed at rest.
    whole: bool,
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

fn main() -> Result<()> {
    granrec::clock::time_stages(true);
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let scaling = args.iter().any(|a| a == "--scaling");
    let render = args.iter().any(|a| a == "--render");
    let out = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "solvers".into());
    let out = if scaling {
        format!("{out}-scaling")
    } else {
        out
    };
    let one = |particles, width_d, theta_c, seeds| Group {
        particles,
        width_d,
        theta_c,
        seeds,
        whole: false,
    };
    let groups: Vec<Group> = if scaling {
        // The 90° limit (every contact stuck) to 4000 disks, and the
        // paper's main angle to 2000: there the Newton solver took 1601 s
        // of CPU (its hard steps multiply, docs/physics.md, "Where it
        // stands"), so 4000 disks would take hours.
        let at = |theta_c: f64, sizes: &'static [usize]| {
            sizes.iter().map(move |&n| one(n, 32.0, theta_c, 1..2))
        };
        at(90.0, &[250, 500, 1000, 2000, 4000])
            .chain(at(40.0, &[250, 500, 1000, 2000]))
            .collect()
    } else if quick {
        vec![one(20, 8.0, 90.0, 1..2)]
    } else {
        // The paper's size at 40° (both solvers) and at the 90° limit
        // (Newton only: Gauss–Seidel's 1000-disk runs at 90° take 6–10
        // minutes each), then the small beds over θc, four paired seeds.
        // At 500 disks also the Newton solver without the split, to show
        // what the split buys.
        let mut g = vec![
            one(1000, 32.0, 40.0, 1..4),
            Group {
                whole: true,
                ..one(500, 32.0, 40.0, 1..4)
            },
            one(1000, 32.0, 90.0, 1..5),
        ];
        for theta_c in [10.0, 30.0, 50.0, 70.0, 90.0] {
            g.push(one(150, 16.0, theta_c, 1..5));
        }
        g
    };
    let csv_path = format!("{out}.csv");
    let mut rows: Vec<Vec<String>> = Vec::new();
    if std::path::Path::new(&csv_path).exists() {
        let mut r = csv::Reader::from_path(&csv_path).with_context(|| csv_path.clone())?;
        for rec in r.records() {
            let rec = rec.with_context(|| csv_path.clone())?;
            anyhow::ensure!(
                rec.len() == HEADER.len(),
                "{csv_path}: a row of {} columns, not {}: written by another version of this benchmark; move it away and run again",
                rec.len(),
                HEADER.len()
            );
            rows.push(rec.iter().map(str::to_string).collect());
        }
    }
    let done = |rows: &[Vec<String>], key: &[String]| rows.iter().any(|r| r[..5] == key[..5]);
    let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&csv_path)?,
    );
    if rows.is_empty() {
        csv.write_record(HEADER)?;
    }
    for g in &groups {
        for seed in g.seeds.clone() {
            let variants: &[(SolverKind, bool, &str)] = if g.whole {
                &[
                    (SolverKind::Nlgs, true, "nlgs"),
                    (SolverKind::Newton, true, "newton"),
                    (SolverKind::Newton, false, "newton-whole"),
                ]
            } else {
                &[
                    (SolverKind::Nlgs, true, "nlgs"),
                    (SolverKind::Newton, true, "newton"),
                ]
            };
            for &(solver, split, name) in variants {
                let key = vec![
                    g.particles.to_string(),
                    g.width_d.to_string(),
                    g.theta_c.to_string(),
                    seed.to_string(),
                    name.to_string(),
                ];
                // Gauss–Seidel's large beds cost minutes each: its 1000-disk
                // runs are in the main table.
                if render
                    || done(&rows, &key)
                    || (solver == SolverKind::Nlgs
                        && g.particles > 500
                        && (scaling || g.theta_c == 90.0))
                {
                    continue;
                }
                let mut s = Scene::default();
                s.disks.count = g.particles as i64;
                s.box_.width_d = g.width_d;
                s.theta_c_deg = g.theta_c;
                s.release.seed = seed as i64;
                s.method = Method::Ca;
                let ca = granrec::deposition::run(&s, &mut ())?;
                s.method = Method::Cd;
                s.cd.solver = solver;
                s.cd.split = split;
                let (run, cpu) = timed(|| granrec::deposition::run(&s, &mut ()));
                let run = run?;
                let c = run.cd.as_ref().expect("a CD run has CD statistics");
                let mut row = key;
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
                    format!("{:.6}", run.metrics.rho.unwrap_or(f64::NAN)),
                    format!("{:.6}", ca.metrics.rho.unwrap_or(f64::NAN)),
                    c.split_steps.to_string(),
                    c.split_failures.to_string(),
                    c.bed_factorizations.to_string(),
                    c.projection_capped_steps.to_string(),
                    c.projection_direct_phases.to_string(),
                ]);
                row.extend(c.stage_cpu_s.named().iter().map(|(_, t)| format!("{t:.6}")));
                csv.write_record(&row)?;
                csv.flush()?;
                eprintln!(
                    "{} disks θc {} seed {seed} {name}: {cpu:.1} s",
                    g.particles, g.theta_c
                );
                rows.push(row);
            }
        }
    }
    std::fs::write(format!("{out}.md"), markdown(&rows, scaling)?)?;
    Ok(())
}

/// The table of the CSV's rows, with the per-step columns derived.
fn markdown(rows: &[Vec<String>], scaling: bool) -> Result<String> {
    let mut md = String::from(
        "| disks | width (d) | θc | seed | solver | CPU (s) | steps | quiescent | split | split failed | Newton it./step | factorizations/step | bed factorizations/step | corrected solves/step | GS fallbacks | wait-cap hits | unconverged | projection at its cap | projection direct phases | max law residual (g·dt) | force imbalance (m g) | overlap (d) | ρ | ρ CA |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut per_step = String::new();
    let mut stages = String::from(
        "\nWhere the CPU time goes: each stage's share of the run's thread CPU time (`CdStats::stage_cpu_s`; the split's columns include its attempts that failed, \"whole step\" is the whole-step Newton solve of the steps the split handed back, or of every solved step without the split, and its Gauss–Seidel fallback).\n\n| disks | width (d) | θc | seed | solver | CPU (s) | setup and quiescence | Gauss–Seidel | split: moving part | split: bed | split: other | whole step | projection | other | outside the steps |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let num = |i: usize| -> Result<f64> {
            r[i].parse::<f64>()
                .with_context(|| format!("column {} of {r:?}", HEADER[i]))
        };
        let (steps, quiet) = (num(6)?, num(7)?);
        // Per step that needed a solve (not quiescent).
        let solved = (steps - quiet).max(1.0);
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {:.2} | {} | {:.0} % | {:.0} % | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {} | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} |",
            r[0],
            r[1],
            r[2],
            r[3],
            r[4],
            num(5)?,
            r[6],
            100.0 * quiet / steps.max(1.0),
            100.0 * num(19)? / solved,
            r[20],
            num(8)? / solved,
            num(9)? / solved,
            num(21)? / solved,
            num(10)? / solved,
            r[11],
            r[12],
            r[13],
            r[22],
            r[23],
            num(14)?,
            num(15)?,
            num(16)?,
            num(17)?,
            num(18)?,
        )?;
        let cpu = num(5)?.max(1e-12);
        let mut line = format!(
            "| {} | {} | {} | {} | {} | {:.2} |",
            r[0], r[1], r[2], r[3], r[4], cpu
        );
        let mut inside = 0.0;
        for i in 24..HEADER.len() {
            inside += num(i)?;
            write!(line, " {:.0} % |", 100.0 * num(i)? / cpu)?;
        }
        write!(line, " {:.0} % |", 100.0 * (cpu - inside) / cpu)?;
        writeln!(stages, "{line}")?;
        writeln!(
            per_step,
            "| {} | {} | {} | {:.3} |",
            r[0],
            r[2],
            r[4],
            1e3 * num(5)? / steps.max(1.0)
        )?;
    }
    md.push_str(&stages);
    if scaling {
        md.push_str("\nCPU per time step (ms), all steps counted:\n\n| disks | θc | solver | CPU per step (ms) |\n|---|---|---|---|\n");
        md.push_str(&per_step);
    }
    Ok(md)
}
