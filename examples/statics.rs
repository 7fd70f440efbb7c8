//! Which CA packings are statically admissible under the CD contact laws
//! (`granrec::analysis::statics`): over critical angles and seeds.
//!   cargo run --release --example statics -- DISKS WIDTH_D SEEDS THETA_C...
use granrec::analysis::statics::{Statics, check};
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
        "usage: statics DISKS WIDTH_D SEEDS THETA_C..."
    );
    println!("| θc | admissible CA packings |");
    println!("|---|---|");
    for &tc in &a[3..] {
        let mut ok = 0;
        for seed in 0..a[2] as i64 {
            let mut s = Scene::default();
            s.disks.count = a[0] as i64;
            s.box_.width_d = a[1];
            s.theta_c_deg = tc;
            s.release.seed = seed;
            let (bed, _) = deposit_ca(&s, &mut ())?;
            let law = CdParams::from_scene(&s).law;
            if check(&bed, &law, 1e-9 * s.diameter())? == Statics::Admissible {
                ok += 1;
            }
        }
        println!("| {tc}° | {ok} of {} |", a[2]);
    }
    Ok(())
}
