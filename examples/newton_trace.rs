//! Diagnostics: the Newton iterations of a CD deposition with
//! `cd.solver = "newton"` (16 d wide by default), step by step, for the steps that
//! needed Gauss–Seidel sweeps (rounds or the fallback; every step that needed
//! a solve with `TRACE_ALL=1`); then the run's statistics.
//!
//! `cargo run --release --example newton_trace -- [particles] [theta_c] [steps printed] [newton_max_iterations] [seed] [width_d] [newton|nlgs] [direct|sweeps]`
//! (the last: the gap projection with its direct phase, or its sweeps
//! alone; unset, the default for the angle: the phase below 12.5°).
use granrec::cd::SolverKind;
use granrec::observe::NewtonIteration;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::{Method, Scene};

struct Trace {
    lines: Vec<String>,
    max_steps: u64,
    printed: u64,
}

impl Observer for Trace {
    fn cd_newton_iteration(&mut self, step: u64, it: &NewtonIteration) {
        self.lines.push(format!(
            "  step {step} iteration {}: {} status changes, residual {:.3e} g·dt, step {:.3e}, {} rows at a bound{}",
            it.iteration,
            it.status_changes,
            it.residual,
            it.step_length,
            it.bound_rows,
            if it.outer { ", proximal centre moved" } else { "" }
        ));
    }
    fn cd_step(&mut self, v: &CdStepView) {
        if !self.lines.is_empty()
            && self.printed < self.max_steps
            && (v.sweeps > 0 || std::env::var_os("TRACE_ALL").is_some())
        {
            self.printed += 1;
            println!(
                "step {}: law residual {:.3e} g·dt, {} Gauss–Seidel sweeps",
                v.step, v.law_residual, v.sweeps
            );
            for l in &self.lines {
                println!("{l}");
            }
        }
        self.lines.clear();
    }
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.cd.solver = SolverKind::Newton;
    s.disks.count = a.get(1).map_or(Ok(20), |x| x.parse())?;
    s.theta_c_deg = a.get(2).map_or(Ok(40.0), |x| x.parse())?;
    s.box_.width_d = 16.0;
    if let Some(x) = a.get(4) {
        s.cd.newton_max_iterations = x.parse()?;
    }
    if let Some(x) = a.get(5) {
        s.release.seed = x.parse()?;
    }
    if let Some(x) = a.get(6) {
        s.box_.width_d = x.parse()?;
    }
    if a.get(7).is_some_and(|x| x == "nlgs") {
        s.cd.solver = SolverKind::Nlgs;
    }
    match a.get(8).map(String::as_str) {
        Some("sweeps") => s.cd.projection_direct = Some(false),
        Some("direct") => s.cd.projection_direct = Some(true),
        _ => {}
    }
    s.validate()?;
    let mut t = Trace {
        lines: vec![],
        max_steps: a.get(3).map_or(Ok(5), |x| x.parse())?,
        printed: 0,
    };
    let out = granrec::deposition::run(&s, &mut t)?;
    println!("{:#?}", out.cd);
    Ok(())
}
