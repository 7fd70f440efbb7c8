//! The observer seam between the solvers and whoever watches them.
//!
//! The deposition loop, the CA relaxation and the contact-dynamics solver are
//! generic over [`Observer`]; every method does nothing by default and `()`
//! implements the trait, so a headless run monomorphises every call into
//! nothing (the pattern of ripgrep's `Sink` and rapier's `EventHandler`).
//! The Rerun recorder is one implementation; tests use counting ones.

pub mod clock;

use crate::scene::Scene;
use crate::world::bed::{Bed, Other};
use glam::DVec2;
use serde::Serialize;

/// What decided one CA relaxation step (SPEC, critical-angle model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CaRule {
    /// Rule 1: froze, sticking on a contact with `|θ| < θc`.
    Stick { on: Other, theta: f64 },
    /// Rule 2: froze in a local minimum, supported on both sides.
    LocalMinimum { left: Other, right: Other },
    /// Froze on the flat floor (nothing lower to roll to).
    Floor,
    /// Rule 3: rotated downhill around `pivot` from `from` to `to` (contact
    /// angles); `hit` is the first new contact met, `None` at the horizontal.
    Rotate {
        pivot: usize,
        from: f64,
        to: f64,
        hit: Option<Other>,
    },
    /// Rule 4: reached the horizontal, left its pivot and fell vertically.
    FallAgain { from: DVec2, to: DVec2 },
}

impl CaRule {
    pub fn label(&self) -> &'static str {
        match self {
            CaRule::Stick { .. } => "stick",
            CaRule::LocalMinimum { .. } => "local-minimum",
            CaRule::Floor => "floor",
            CaRule::Rotate { .. } => "rotate",
            CaRule::FallAgain { .. } => "falls-again",
        }
    }

    pub fn is_freeze(&self) -> bool {
        matches!(
            self,
            CaRule::Stick { .. } | CaRule::LocalMinimum { .. } | CaRule::Floor
        )
    }
}

/// Status of a contact in the contact-dynamics solution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactStatus {
    Open,
    Stick,
    Rolling,
    Sliding,
}

/// One contact as the CD solver sees it, for observers.
#[derive(Clone, Copy, Debug)]
pub struct CdContactView {
    pub a: usize,
    pub b: Other,
    /// Contact point (x wrapped into the box).
    pub point: DVec2,
    pub normal: DVec2,
    pub gap: f64,
    /// Impulses of the step: normal, tangential, rolling torque.
    pub rn: f64,
    pub rt: f64,
    pub m: f64,
    pub status: ContactStatus,
}

/// The state after one CD time step.
pub struct CdStepView<'a> {
    /// Time step index over the whole run.
    pub step: u64,
    pub sim_time: f64,
    pub sweeps: u32,
    pub residual: f64,
    /// Largest contact-law violation left by the step, in g·dt.
    pub law_residual: f64,
    pub converged: bool,
    pub kinetic_energy: f64,
    pub max_speed: f64,
    /// Potential energy the gap projection added after the positions moved
    /// (Σ m g Δy, J; negative where it closed gaps downwards).
    pub projection_lift: f64,
    pub bed: &'a Bed,
    pub velocities: &'a [DVec2],
    pub omegas: &'a [f64],
    pub contacts: &'a [CdContactView],
}

/// What one Newton iteration of a CD step (one linear solve) did, for
/// observers and statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct NewtonIteration {
    pub iteration: u32,
    /// Rows whose status changed after the solve (blocked or released).
    pub status_changes: u32,
    /// Largest residual of the `Eq` rows' equations after the solve (g·dt).
    pub residual: f64,
    /// Fraction of the solve's step that was taken (the ratio test).
    pub step_length: f64,
    /// Rows at a bound.
    pub bound_rows: u32,
    /// Whether this iteration ended a subproblem and moved the proximal
    /// centre and the bounds (an outer iteration).
    pub outer: bool,
}

/// The state after one Gauss–Seidel sweep (only built when an observer
/// asks for it with [`Observer::wants_cd_sweeps`]).
pub struct CdSweepView<'a> {
    pub step: u64,
    pub sweep: u32,
    pub residual: f64,
    pub contacts: &'a [CdContactView],
}

/// Counts of what a recorded run logged, for checking the file against them
/// (filled in by the recorder, reported by the command line).
#[derive(Clone, Debug, Serialize)]
pub struct RecordingInfo {
    pub level: String,
    pub particles: u64,
    pub steps: u64,
    pub sweeps: u64,
    /// Newton iterations logged (`cd.solver = "newton"`, `iterations` level).
    pub newton_iterations: u64,
    pub bed_frames: u64,
}

/// Receives the events of a run. Every method defaults to doing nothing.
#[allow(unused_variables)]
pub trait Observer {
    /// The bed with its substrate, before the first release.
    fn run_started(&mut self, scene: &Scene, bed: &Bed) {}
    /// Disk `particle` (0-based deposition index) is released at `at`.
    fn disk_released(&mut self, particle: usize, at: DVec2) {}
    /// CA: the falling disk made its first contact at `at`.
    fn disk_landed(&mut self, particle: usize, at: DVec2) {}
    /// CA: one relaxation step of disk `particle`, ending at `at`.
    fn ca_step(&mut self, particle: usize, rule: &CaRule, at: DVec2) {}
    /// A deposited disk has come to rest and the next one may be released
    /// (CA: it froze; CD: the release rule fired). `bed` includes it.
    fn disk_deposited(&mut self, particle: usize, bed: &Bed) {}
    /// CD: one time step has been solved and integrated.
    fn cd_step(&mut self, view: &CdStepView) {}
    /// Whether CD step views should carry the contact list (it costs a copy).
    fn wants_cd_contacts(&self) -> bool {
        false
    }
    /// Whether [`Observer::cd_sweep`] should be called (it costs a copy).
    fn wants_cd_sweeps(&self) -> bool {
        false
    }
    /// CD: one Gauss–Seidel sweep.
    fn cd_sweep(&mut self, view: &CdSweepView) {}
    /// CD: one iteration of the Newton step solver in time step `step`.
    fn cd_newton_iteration(&mut self, step: u64, it: &NewtonIteration) {}
    /// A free-form phase marker (e.g. "relaxation started").
    fn phase(&mut self, name: &str, bed: &Bed) {}
    /// The run is over; `bed` is final.
    fn run_finished(&mut self, bed: &Bed) {}
    /// Polled after every disk and every CD step: `true` ends the run early
    /// with [`Interrupted`] (a recorder sets it on Ctrl-C).
    fn should_stop(&self) -> bool {
        false
    }
}

/// The error a run ends with when its observer asked it to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}

/// Headless: nothing is observed and nothing is paid (the command line's
/// headless runs add only `progress::RunProgress`: a branch per disk and
/// per step while its bar is hidden).
impl Observer for () {}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn run_started(&mut self, scene: &Scene, bed: &Bed) {
        (**self).run_started(scene, bed)
    }
    fn disk_released(&mut self, particle: usize, at: DVec2) {
        (**self).disk_released(particle, at)
    }
    fn disk_landed(&mut self, particle: usize, at: DVec2) {
        (**self).disk_landed(particle, at)
    }
    fn ca_step(&mut self, particle: usize, rule: &CaRule, at: DVec2) {
        (**self).ca_step(particle, rule, at)
    }
    fn disk_deposited(&mut self, particle: usize, bed: &Bed) {
        (**self).disk_deposited(particle, bed)
    }
    fn cd_step(&mut self, view: &CdStepView) {
        (**self).cd_step(view)
    }
    fn wants_cd_contacts(&self) -> bool {
        (**self).wants_cd_contacts()
    }
    fn wants_cd_sweeps(&self) -> bool {
        (**self).wants_cd_sweeps()
    }
    fn cd_sweep(&mut self, view: &CdSweepView) {
        (**self).cd_sweep(view)
    }
    fn cd_newton_iteration(&mut self, step: u64, it: &NewtonIteration) {
        (**self).cd_newton_iteration(step, it)
    }
    fn phase(&mut self, name: &str, bed: &Bed) {
        (**self).phase(name, bed)
    }
    fn run_finished(&mut self, bed: &Bed) {
        (**self).run_finished(bed)
    }
    fn should_stop(&self) -> bool {
        (**self).should_stop()
    }
}

/// Two observers of one run: every event goes to both, in order; either may
/// ask for contacts or sweeps, or to stop.
pub struct Tee<A, B>(pub A, pub B);

impl<A: Observer, B: Observer> Observer for Tee<A, B> {
    fn run_started(&mut self, scene: &Scene, bed: &Bed) {
        self.0.run_started(scene, bed);
        self.1.run_started(scene, bed);
    }
    fn disk_released(&mut self, particle: usize, at: DVec2) {
        self.0.disk_released(particle, at);
        self.1.disk_released(particle, at);
    }
    fn disk_landed(&mut self, particle: usize, at: DVec2) {
        self.0.disk_landed(particle, at);
        self.1.disk_landed(particle, at);
    }
    fn ca_step(&mut self, particle: usize, rule: &CaRule, at: DVec2) {
        self.0.ca_step(particle, rule, at);
        self.1.ca_step(particle, rule, at);
    }
    fn disk_deposited(&mut self, particle: usize, bed: &Bed) {
        self.0.disk_deposited(particle, bed);
        self.1.disk_deposited(particle, bed);
    }
    fn cd_step(&mut self, view: &CdStepView) {
        self.0.cd_step(view);
        self.1.cd_step(view);
    }
    fn wants_cd_contacts(&self) -> bool {
        self.0.wants_cd_contacts() || self.1.wants_cd_contacts()
    }
    fn wants_cd_sweeps(&self) -> bool {
        self.0.wants_cd_sweeps() || self.1.wants_cd_sweeps()
    }
    fn cd_sweep(&mut self, view: &CdSweepView) {
        self.0.cd_sweep(view);
        self.1.cd_sweep(view);
    }
    fn cd_newton_iteration(&mut self, step: u64, it: &NewtonIteration) {
        self.0.cd_newton_iteration(step, it);
        self.1.cd_newton_iteration(step, it);
    }
    fn phase(&mut self, name: &str, bed: &Bed) {
        self.0.phase(name, bed);
        self.1.phase(name, bed);
    }
    fn run_finished(&mut self, bed: &Bed) {
        self.0.run_finished(bed);
        self.1.run_finished(bed);
    }
    fn should_stop(&self) -> bool {
        self.0.should_stop() || self.1.should_stop()
    }
}
