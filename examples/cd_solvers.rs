//! The two CD step solvers side by side, run by run, on the same scenes:
//! nonlinear Gauss–Seidel (`cd.solver = "nlgs"`, the default) and the
//! experimental Newton solver (`"newton"`). Writes a Markdown table and a
//! CSV (thread CPU time of each run; every run sequential on one thread).
//!
//! `cargo run --release --example cd_solvers -- docs/bench/solvers`
//! (about 25 CPU-minutes: the 1000-disk Gauss–Seidel runs dominate).
//! `--scaling` instead grows the bed at θc = 90° (Newton 250…4000 disks,
//! Gauss–Seidel 250 and 500; seed 1, 32 d) into `OUT-scaling.md/.csv`.
//! `--quick` runs tiny beds only.
use anyhow::Result;
use granrec::bench::timed;
use granrec::cd::SolverKind;
use granrec::scene::{Method, Scene};
use std::fmt::Write as _;

struct Group {
    particles: usize,
    width_d: f64,
    theta_c: f64,
    seeds: std::ops::Range<u64>,
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "solvers".into());
    let scaling = args.iter().any(|a| a == "--scaling");
    let out = if scaling {
        format!("{out}-scaling")
    } else {
        out
    };
    let groups: Vec<Group> = if scaling {
        [250, 500, 1000, 2000, 4000]
            .into_iter()
            .map(|particles| Group {
                particles,
                width_d: 32.0,
                theta_c: 90.0,
                seeds: 1..2,
            })
            .collect()
    } else if quick {
        vec![Group {
            particles: 20,
            width_d: 8.0,
            theta_c: 90.0,
            seeds: 1..2,
        }]
    } else {
        let mut g = vec![Group {
            particles: 1000,
            width_d: 32.0,
            theta_c: 90.0,
            seeds: 1..4,
        }];
        for theta_c in [10.0, 40.0, 70.0, 90.0] {
            g.push(Group {
                particles: 150,
                width_d: 16.0,
                theta_c,
                seeds: 1..5,
            });
        }
        g
    };
    let mut md = String::from(
        "| disks | width (d) | θc | seed | solver | CPU (s) | steps | quiescent | Newton it./step | factorizations/step | GS fallbacks | wait-cap hits | unconverged | max law residual (g·dt) | force imbalance (m g) | overlap (d) | ρ | ρ CA |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut csv = csv::Writer::from_path(format!("{out}.csv"))?;
    csv.write_record([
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
        "fallbacks",
        "wait_cap_hits",
        "unconverged_steps",
        "max_law_residual",
        "force_imbalance",
        "max_overlap_d",
        "rho",
        "rho_ca",
    ])?;
    let mut per_step = Vec::new();
    for g in &groups {
        for seed in g.seeds.clone() {
            let mut s = Scene::default();
            s.disks.count = g.particles as i64;
            s.box_.width_d = g.width_d;
            s.theta_c_deg = g.theta_c;
            s.release.seed = seed as i64;
            s.method = Method::Ca;
            let ca = granrec::deposition::run(&s, &mut ())?;
            s.method = Method::Cd;
            for solver in [SolverKind::Nlgs, SolverKind::Newton] {
                // Gauss–Seidel's growing beds cost minutes each: its 1000-disk
                // runs are in the main table.
                if scaling && solver == SolverKind::Nlgs && g.particles > 500 {
                    continue;
                }
                s.cd.solver = solver;
                let (out, cpu) = timed(|| granrec::deposition::run(&s, &mut ()));
                let out = out?;
                let c = out.cd.as_ref().expect("a CD run has CD statistics");
                let name = match solver {
                    SolverKind::Nlgs => "nlgs",
                    SolverKind::Newton => "newton",
                };
                // Per step that needed a solve (not quiescent).
                let per = |x: u64| x as f64 / (c.steps - c.quiescent_steps).max(1) as f64;
                per_step.push((g.particles, name, 1e3 * cpu / c.steps.max(1) as f64));
                writeln!(
                    md,
                    "| {} | {} | {} | {seed} | {name} | {cpu:.2} | {} | {:.0} % | {:.2} | {:.2} | {} | {} | {} | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} |",
                    g.particles,
                    g.width_d,
                    g.theta_c,
                    c.steps,
                    100.0 * c.quiescent_steps as f64 / c.steps.max(1) as f64,
                    per(c.newton_iterations),
                    per(c.factorizations),
                    c.fallbacks,
                    c.wait_cap_hits,
                    c.unconverged_steps,
                    c.max_law_residual,
                    c.final_force_imbalance,
                    c.final_max_overlap_d,
                    out.metrics.rho.unwrap_or(f64::NAN),
                    ca.metrics.rho.unwrap_or(f64::NAN),
                )?;
                csv.write_record([
                    g.particles.to_string(),
                    g.width_d.to_string(),
                    g.theta_c.to_string(),
                    seed.to_string(),
                    name.to_string(),
                    format!("{cpu:.3}"),
                    c.steps.to_string(),
                    c.quiescent_steps.to_string(),
                    c.newton_iterations.to_string(),
                    c.factorizations.to_string(),
                    c.fallbacks.to_string(),
                    c.wait_cap_hits.to_string(),
                    c.unconverged_steps.to_string(),
                    format!("{:e}", c.max_law_residual),
                    format!("{:e}", c.final_force_imbalance),
                    format!("{:e}", c.final_max_overlap_d),
                    format!("{:.6}", out.metrics.rho.unwrap_or(f64::NAN)),
                    format!("{:.6}", ca.metrics.rho.unwrap_or(f64::NAN)),
                ])?;
                csv.flush()?;
                eprintln!(
                    "{} disks θc {} seed {seed} {name}: {cpu:.1} s",
                    g.particles, g.theta_c
                );
            }
        }
    }
    if scaling {
        md.push_str("\nCPU per time step (ms), all steps counted:\n\n| disks | solver | CPU per step (ms) |\n|---|---|---|\n");
        for (n, name, ms) in &per_step {
            writeln!(md, "| {n} | {name} | {ms:.3} |")?;
        }
    }
    std::fs::write(format!("{out}.md"), md)?;
    Ok(())
}
