//! ρ of CA and CD for paired seeds (diagnostic for the high-angle gap), and
//! the gap ρ CD − ρ CA over the seeds: mean ± standard error.
//!   cargo run --release --example gap_probe -- DISKS WIDTH_D THETA_C SEED0 SEEDS
//! Environment: SOLVER (newton | nlgs; default: the scene's), KRYLOV, TOL, CAP.
use granrec::deposition::run;
use granrec::scene::{Method, Scene};

fn main() -> anyhow::Result<()> {
    let a = std::env::args()
        .skip(1)
        .map(|s| s.parse::<f64>())
        .collect::<Result<Vec<f64>, _>>()?;
    anyhow::ensure!(
        a.len() == 5,
        "usage: gap_probe DISKS WIDTH_D THETA_C SEED0 SEEDS"
    );
    let mut gaps = Vec::new();
    for seed in a[3] as i64..(a[3] + a[4]) as i64 {
        let mut s = Scene::default();
        s.disks.count = a[0] as i64;
        s.box_.width_d = a[1];
        s.theta_c_deg = a[2];
        s.release.seed = seed;
        if let Ok(v) = std::env::var("SOLVER") {
            s.cd.solver = match v.as_str() {
                "nlgs" => granrec::cd::SolverKind::Nlgs,
                "newton" => granrec::cd::SolverKind::Newton,
                _ => anyhow::bail!("SOLVER: newton or nlgs, not `{v}`"),
            };
        }
        if let Ok(v) = std::env::var("KRYLOV") {
            s.cd.krylov = Some(v == "1");
        }
        if let Ok(v) = std::env::var("TOL") {
            s.cd.tolerance = v.parse()?;
        }
        if let Ok(v) = std::env::var("CAP") {
            s.cd.max_sweeps = v.parse()?;
        }
        let mut out = String::new();
        let mut rho = [0.0; 2];
        for (k, m) in [Method::Ca, Method::Cd].into_iter().enumerate() {
            s.method = m;
            let t = std::time::Instant::now();
            let r = run(&s, &mut ())?;
            rho[k] = r.metrics.rho.unwrap_or(f64::NAN);
            out += &format!(
                " {:?} rho {:.4} ({:.1} s)",
                m,
                r.metrics.rho.unwrap_or(f64::NAN),
                t.elapsed().as_secs_f64()
            );
        }
        println!("seed {seed}:{out}");
        gaps.push(rho[1] - rho[0]);
    }
    let gap = granrec::analysis::stats::Stat::of(&gaps);
    println!(
        "gap ρ CD − ρ CA at {}°: {:.3} ± {:.3} (mean ± standard error, {} seeds)",
        a[2], gap.mean, gap.sem, gap.n
    );
    Ok(())
}
