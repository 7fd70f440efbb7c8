//! What each optional effect costs: the local solve per law, and whole
//! runs with each effect on.

use super::*;

/// Median ns per local solve of each law over a fixed set of problems.
pub(super) fn local_solve_ns(law: &cd::law::Law, repeats: usize) -> f64 {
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

pub(super) fn effects(size: &Size, out: &Path, md: &mut String) -> Result<()> {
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
