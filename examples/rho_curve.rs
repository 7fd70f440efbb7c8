//! Mean CA solid fraction, coordination, anisotropy and θ1 over seeds for
//! θc = 0°, 10°, …, 90° (a quick look at the paper's Figs. 2, 7, 8, 10).
//! `cargo run --release --example rho_curve -- [SEEDS]`
use granrec::{deposition, scene::Scene};
fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    println!("theta_c  rho_mean  rho_sem   z      a      theta1");
    for k in 0..=9 {
        let mut rho = Vec::new();
        let (mut z, mut a, mut t1) = (0.0, 0.0, 0.0);
        for seed in 0..seeds {
            let mut s = Scene::default();
            s.theta_c_deg = 10.0 * k as f64;
            s.release.seed = seed as i64;
            let out = deposition::run(&s, &mut ()).unwrap();
            rho.push(out.metrics.rho.unwrap());
            z += out.metrics.z;
            a += out.metrics.anisotropy;
            t1 += out.metrics.theta1_deg;
        }
        let n = rho.len() as f64;
        let st = granrec::analysis::stats::Stat::of(&rho);
        println!(
            "{:7.0}  {:.4}    {:.4}   {:.3}  {:.3}  {:.2}",
            10.0 * k as f64,
            st.mean,
            st.sem,
            z / n,
            a / n,
            t1 / n
        );
    }
}
