//! Convergence history of Gauss–Seidel in the slowest steps of a CD
//! deposition: the residual after 1, 2, 4, … 500 forward–backward pairs of
//! the first few steps that reach the sweep cap.
//!   cargo run --release --example cd_conv -- [DISKS] [THETA_C] [WIDTH_D]
//! Environment: RELAX (cd.relaxation).
use granrec::observe::{CdStepView, CdSweepView, Observer};
use granrec::scene::{Method, Scene};

#[derive(Default)]
struct History {
    current: Vec<f64>,
    capped: Vec<(u64, Vec<f64>)>,
}

impl Observer for History {
    fn wants_cd_sweeps(&self) -> bool {
        true
    }
    fn cd_sweep(&mut self, v: &CdSweepView) {
        if v.sweep.is_multiple_of(2) {
            self.current.push(v.residual);
        }
    }
    fn cd_step(&mut self, v: &CdStepView) {
        let h = std::mem::take(&mut self.current);
        if !v.converged && self.capped.len() < 6 {
            self.capped.push((v.step, h));
        }
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.disks.count = a.first().copied().unwrap_or(100.0) as i64;
    s.theta_c_deg = a.get(1).copied().unwrap_or(40.0);
    s.box_.width_d = a.get(2).copied().unwrap_or(16.0);
    if let Ok(f) = std::env::var("RELAX") {
        s.cd.relaxation = f.parse()?;
    }
    let mut h = History::default();
    granrec::deposition::cd::deposit(&s, &mut h)?;
    println!("pairs: 1 2 4 8 16 32 64 128 256 500");
    for (step, r) in &h.capped {
        let pick: Vec<String> = [0usize, 1, 3, 7, 15, 31, 63, 127, 255, 499]
            .iter()
            .filter_map(|&i| r.get(i).map(|x| format!("{x:.1e}")))
            .collect();
        println!("step {step}: {}", pick.join(" "));
    }
    Ok(())
}
