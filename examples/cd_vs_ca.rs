//! ρ of CA, CA relaxed by CD, and CD deposition of the same release
//! sequences, over seeds (paper Figs. 5 and 6).
//!   cargo run --release --example cd_vs_ca -- [DISKS] [WIDTH_D] [SEEDS] [ANGLES...]
use granrec::deposition::run;
use granrec::scene::{Method, Scene};

fn main() -> anyhow::Result<()> {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let n = a.first().copied().unwrap_or(150.0) as i64;
    let w = a.get(1).copied().unwrap_or(16.0);
    let seeds = a.get(2).copied().unwrap_or(3.0) as i64;
    let angles: Vec<f64> = if a.len() > 3 {
        a[3..].to_vec()
    } else {
        vec![10.0, 30.0, 50.0, 70.0, 85.0]
    };
    println!("| θc | ρ CA | ρ CA-relax | ρ CD | CD steps/disk | CD wall (s) |");
    println!("|---|---|---|---|---|---|");
    for tc in angles {
        let (mut ca, mut rx, mut cd, mut steps, mut wall) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for seed in 0..seeds {
            let mut s = Scene::default();
            s.disks.count = n;
            s.box_.width_d = w;
            s.theta_c_deg = tc;
            s.release.seed = seed;
            for m in [Method::Ca, Method::CaRelax, Method::Cd] {
                s.method = m;
                let out = run(&s, &mut ())?;
                let rho = out.metrics.rho.unwrap_or(f64::NAN);
                match m {
                    Method::Ca => ca += rho,
                    Method::CaRelax => rx += rho,
                    Method::Cd => {
                        cd += rho;
                        steps += out.cd.as_ref().unwrap().steps as f64 / n as f64;
                        wall += out.wall_s;
                    }
                }
            }
        }
        let k = seeds as f64;
        println!(
            "| {tc} | {:.3} | {:.3} | {:.3} | {:.1} | {:.1} |",
            ca / k,
            rx / k,
            cd / k,
            steps / k,
            wall / k
        );
    }
    Ok(())
}
