//! Which CA packings are statically admissible under the CD contact laws
//! (`granrec::analysis::statics`): over critical angles and seeds, decided
//! by each method on its own (the simplex, whose numerical failures are
//! counted, and the interior-point method) and by `check`, which uses the
//! second where the first fails. The simplex can take minutes on one
//! 1000-disk packing at small θc; `SIMPLEX=0` leaves it out.
//!   [SIMPLEX=0] cargo run --release --example statics -- DISKS WIDTH_D SEEDS THETA_C...
use granrec::analysis::statics::{Solver, Statics, check_with};
use granrec::cd::CdParams;
use granrec::deposition::deposit_ca;
use granrec::scene::Scene;

fn main() -> anyhow::Result<()> {
    let a = std::env::args()
        .skip(1)
        .map(|s| s.parse::<f64>())
        .collect::<Result<Vec<f64>, _>>()?;
    anyhow::ensure!(
        a.len() >= 4,
        "usage: [SIMPLEX=0] statics DISKS WIDTH_D SEEDS THETA_C..."
    );
    let with_simplex = std::env::var("SIMPLEX").map_or(true, |v| v != "0");
    println!(
        "| θc | interior point: admissible | simplex: admissible, failed | interior point s | simplex s |"
    );
    println!("|---|---|---|---|---|");
    for &tc in &a[3..] {
        let (mut ip, mut simplex, mut failed) = (0, 0, 0);
        let (mut t_ip, mut t_simplex) = (0.0, 0.0);
        for seed in 0..a[2] as i64 {
            let mut s = Scene::default();
            s.disks.count = a[0] as i64;
            s.box_.width_d = a[1];
            s.theta_c_deg = tc;
            s.release.seed = seed;
            let (bed, _) = deposit_ca(&s, &mut ())?;
            let law = CdParams::from_scene(&s).law;
            let tol = 1e-9 * s.diameter();
            let t = std::time::Instant::now();
            let by_ip = check_with(&bed, &law, tol, Solver::InteriorPoint)?;
            t_ip += t.elapsed().as_secs_f64();
            ip += (by_ip == Statics::Admissible) as usize;
            if !with_simplex {
                continue;
            }
            let t = std::time::Instant::now();
            let by_simplex = check_with(&bed, &law, tol, Solver::Simplex);
            t_simplex += t.elapsed().as_secs_f64();
            match by_simplex {
                Ok(v) => {
                    anyhow::ensure!(
                        v == by_ip,
                        "θc {tc}, seed {seed}: the simplex says {v:?}, the interior-point method {by_ip:?}"
                    );
                    simplex += (v == Statics::Admissible) as usize;
                }
                Err(_) => failed += 1,
            }
        }
        let n = a[2];
        if with_simplex {
            println!("| {tc}° | {ip} of {n} | {simplex}, {failed} | {t_ip:.2} | {t_simplex:.2} |");
        } else {
            println!("| {tc}° | {ip} of {n} | – | {t_ip:.2} | – |");
        }
    }
    Ok(())
}
