//! Where a CD deposition's time goes, step by step: the steps binned by
//! their Newton iterations (every solve of the step: the split's moving
//! part, the whole step, their Gauss–Seidel rounds and the fallback's), each
//! bin's share of the run's wall time, and the share of the steps the
//! solver did not solve (the counted fallbacks). Markdown on stdout;
//! `docs/bench/step-cost.sh` runs it over angles into docs/bench/step-cost.md.
//!   cargo run --release --example step_cost -- [DISKS] [THETA_C] [WIDTH_D] [SEED]
use granrec::observe::NewtonIteration;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::{Method, Scene};
use std::time::Instant;

/// Steps, seconds and Newton iterations of one bin.
#[derive(Clone, Copy, Default)]
struct Bin {
    steps: u64,
    seconds: f64,
    iterations: u64,
}

impl Bin {
    fn add(&mut self, seconds: f64, iterations: u32) {
        self.steps += 1;
        self.seconds += seconds;
        self.iterations += iterations as u64;
    }
}

struct Cost {
    last: Instant,
    iterations: u32,
    /// Bins of iterations: 0, 1, 2–3, 4–7, …, 512 and more.
    bins: [Bin; 11],
    unsolved: Bin,
    seconds: Vec<f64>,
}

impl Observer for Cost {
    fn cd_newton_iteration(&mut self, _step: u64, _it: &NewtonIteration) {
        self.iterations += 1;
    }
    fn cd_step(&mut self, v: &CdStepView) {
        let now = Instant::now();
        let dt = (now - self.last).as_secs_f64();
        self.last = now;
        let bin = (32 - self.iterations.leading_zeros()) as usize;
        self.bins[bin.min(10)].add(dt, self.iterations);
        if !v.converged {
            self.unsolved.add(dt, self.iterations);
        }
        self.seconds.push(dt);
        self.iterations = 0;
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.disks.count = a.get(1).map_or(Ok(300), |x| x.parse())?;
    s.theta_c_deg = a.get(2).map_or(Ok(1.0), |x| x.parse())?;
    s.box_.width_d = a.get(3).map_or(Ok(32.0), |x| x.parse())?;
    s.release.seed = a.get(4).map_or(Ok(1), |x| x.parse())?;
    s.validate()?;
    let mut c = Cost {
        last: Instant::now(),
        iterations: 0,
        bins: Default::default(),
        unsolved: Bin::default(),
        seconds: vec![],
    };
    let t0 = Instant::now();
    let out = granrec::deposition::run(&s, &mut c)?;
    let total = t0.elapsed().as_secs_f64();
    let n = c.seconds.len() as f64;
    let share = |b: &Bin| 100.0 * b.seconds / total;
    println!(
        "### θc = {}°, {} disks, {} d wide, seed {}\n",
        s.theta_c_deg, s.disks.count, s.box_.width_d, s.release.seed
    );
    let rho = out.metrics.rho.unwrap_or(f64::NAN);
    println!("{total:.1} s of wall time, {n} steps, ρ = {rho:.4}.");
    println!(
        "Steps the solver did not solve: {} ({:.2} % of the steps), {:.1} % of the time, {:.0} Newton iterations each.\n",
        c.unsolved.steps,
        100.0 * c.unsolved.steps as f64 / n,
        share(&c.unsolved),
        c.unsolved.iterations as f64 / c.unsolved.steps.max(1) as f64
    );
    c.seconds.sort_by(|x, y| y.total_cmp(x));
    let top = (n / 100.0).ceil() as usize;
    let slowest: f64 = c.seconds.iter().take(top).sum();
    println!(
        "The slowest 1 % of the steps ({top}): {:.1} % of the time.\n",
        100.0 * slowest / total
    );
    println!(
        "| Newton iterations in the step | steps | share of the time | mean time of a step (s) |"
    );
    println!("|---|---|---|---|");
    for (k, b) in c.bins.iter().enumerate() {
        if b.steps == 0 {
            continue;
        }
        let range = match k {
            0 => "0".to_string(),
            1 => "1".to_string(),
            10 => "512 or more".to_string(),
            _ => format!("{}–{}", 1u32 << (k - 1), (1u32 << k) - 1),
        };
        println!(
            "| {range} | {} | {:.1} % | {:.2e} |",
            b.steps,
            share(b),
            b.seconds / b.steps as f64
        );
    }
    println!();
    Ok(())
}
