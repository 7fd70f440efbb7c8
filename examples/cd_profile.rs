//! Where the work of a CD deposition goes: steps binned by Gauss–Seidel
//! sweeps, moving against resting steps, how long each disk waits, and how
//! far disks buried at a depth move later.
//!   cargo run --release --example cd_profile -- [DISKS] [THETA_C] [WIDTH_D]
//! Environment: SEED, TOL (cd.tolerance).
use glam::DVec2;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::{Method, Scene};
use granrec::world::bed::Bed;

#[derive(Default)]
struct Prof {
    steps: u64,
    sweeps: u64,
    moving_steps: u64,
    moving_sweeps: u64,
    capped: u64,
    hist: [u64; 7],
    /// Positions and depths below the surface (d) every 20 disks.
    snaps: Vec<Vec<(DVec2, f64)>>,
    released_at: u64,
    waits: Vec<u64>,
}

impl Observer for Prof {
    fn disk_released(&mut self, _k: usize, _at: DVec2) {
        self.released_at = self.steps;
    }
    fn disk_deposited(&mut self, k: usize, bed: &Bed) {
        self.waits.push(self.steps - self.released_at);
        if k % 20 == 19 {
            let d = 2.0 * bed.max_radius;
            let snap = (bed.n_fixed..bed.len())
                .map(|i| {
                    (
                        bed.pos[i],
                        (bed.surface_at(bed.pos[i].x) - bed.pos[i].y) / d,
                    )
                })
                .collect();
            self.snaps.push(snap);
        }
    }
    fn cd_step(&mut self, v: &CdStepView) {
        self.steps += 1;
        self.sweeps += v.sweeps as u64;
        if v.max_speed > 0.003 {
            self.moving_steps += 1;
            self.moving_sweeps += v.sweeps as u64;
        }
        if !v.converged {
            self.capped += 1;
        }
        let b = [2, 10, 30, 100, 300, 999]
            .iter()
            .position(|&m| v.sweeps <= m)
            .unwrap_or(6);
        self.hist[b] += 1;
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.disks.count = a.first().copied().unwrap_or(300.0) as i64;
    s.theta_c_deg = a.get(1).copied().unwrap_or(40.0);
    s.box_.width_d = a.get(2).copied().unwrap_or(32.0);
    if let Ok(v) = std::env::var("SEED") {
        s.release.seed = v.parse()?;
    }
    if std::env::var_os("KRYLOV").is_some() {
        s.cd.krylov = Some(true);
    }
    if let Ok(v) = std::env::var("TOL") {
        s.cd.tolerance = v.parse()?;
    }
    let t = std::time::Instant::now();
    let mut p = Prof::default();
    let (bed, st, _) = granrec::deposition::cd::deposit(&s, &mut p)?;
    let m = granrec::analysis::metrics::measure(
        &bed,
        s.diameter(),
        granrec::analysis::metrics::metric_contact_tol(&s),
    );
    println!(
        "wall {:.2} s  rho {:?} z {:.3} a {:.3}",
        t.elapsed().as_secs_f64(),
        m.rho,
        m.z,
        m.anisotropy
    );
    println!(
        "steps {} sweeps {} visits {} mean contacts {:.0}; CG solves {} iterations {}",
        st.steps, st.sweeps, st.visits, st.mean_contacts, st.cg_solves, st.cg_iterations
    );
    println!(
        "moving steps {} ({} sweeps), resting steps {} ({} sweeps); capped {}",
        p.moving_steps,
        p.moving_sweeps,
        p.steps - p.moving_steps,
        p.sweeps - p.moving_sweeps,
        p.capped
    );
    println!(
        "final: settled {}, imbalance f {:.1e} t {:.1e}, overlap {:.1e} d; law residual mean {:.1e} max {:.1e} g dt",
        st.settled,
        st.final_force_imbalance,
        st.final_torque_imbalance,
        st.final_max_overlap_d,
        st.mean_law_residual,
        st.max_law_residual
    );
    let mut w = p.waits.clone();
    w.sort();
    let q = |f: f64| w[((w.len() - 1) as f64 * f) as usize];
    let cap = s.release.max_wait_s / s.cd.dt - 1.0;
    let capped: Vec<u64> = w.iter().copied().filter(|&x| x as f64 >= cap).collect();
    println!(
        "steps per disk: median {} p90 {} max {}; waits at the cap: {} ({} steps)",
        q(0.5),
        q(0.9),
        q(1.0),
        capped.len(),
        capped.iter().sum::<u64>()
    );
    println!(
        "sweeps per step [<=2, <=10, <=30, <=100, <=300, <1000, cap]: {:?}",
        p.hist
    );
    let d = s.diameter();
    for depth in [1.0, 2.0, 4.0, 6.0, 8.0] {
        let mut worst: f64 = 0.0;
        for snap in &p.snaps {
            for (k, (x0, dep)) in snap.iter().enumerate() {
                if *dep > depth {
                    let x1 = bed.pos[bed.n_fixed + k];
                    let mut dx = x1.x - x0.x;
                    dx -= bed.width * (dx / bed.width).round();
                    worst = worst.max(DVec2::new(dx, x1.y - x0.y).length() / d);
                }
            }
        }
        println!("buried deeper than {depth} d: largest later displacement {worst:.2e} d");
    }
    Ok(())
}
