//! Contact dynamics (Moreau–Jean): rigid disks, implicit velocity stepping,
//! contact impulses from a nonlinear Gauss–Seidel sweep in which every
//! contact solves its local problem exactly ([`law`]).
//!
//! One time step is a list of stages (after rapier and Box2D v3):
//! 1. `detect`: contacts with a gap below the alert distance (cell grid,
//!    periodic x), sorted by a stable key;
//! 2. `prepare`: the normal target `un* = −g/dt`, and with restitution the
//!    Newton target from the velocity at the start of the step (the impact
//!    velocity);
//! 3. `free_velocities`: gravity, then the velocity barrier `|v| ≤ vmax`;
//! 4. `warm_start`: last step's impulses of the same contacts, applied
//!    (those contacts are *closed*);
//! 5. `frictions`: which contacts carry friction in this step (closed ones,
//!    and closing ones whose moving body has no other contact);
//! 6. `solve`: Gauss–Seidel sweeps until the largest change of a body
//!    velocity over a sweep is below `tolerance · g dt` (or the quadratic
//!    mean, by choice; see [`Norm`]), or the sweep cap, where the step ends
//!    at its best iterate; optionally with conjugate-gradient steps on the
//!    stick set (`krylov`); then the law residual is measured;
//! 7. `integrate`: `x += dt v`, `φ += dt ω` (Moreau–Jean, θ = 1);
//! 8. `store_impulses` for the next warm start.
//!
//! References: J. J. Moreau, Eur. J. Mech. A 13, 93 (1994); M. Jean, Comput.
//! Methods Appl. Mech. Eng. 177, 235 (1999); the rolling law of Bratberg,
//! Radjai & Hansen, PRE 66, 031303 (2002), Eq. (6).

mod krylov;
pub mod law;
mod newton;

pub use newton::{NewtonIteration, NewtonReport};

use crate::bed::{Bed, Other};
use crate::observer::{
    CdContactView, CdStepView, CdSweepView, ContactStatus, Interrupted, Observer,
};
use crate::release::TieBreak;
use crate::scene::{NextRelease, Scene};
use glam::DVec2;
use law::{Delassus, Law, Local};
use serde::{Deserialize, Serialize};

/// Which normalised change between sweeps ends the Gauss–Seidel loop.
///
/// The change measured is that of the body velocities over one sweep
/// (`|Δv| + r|Δω|`, in units of `g dt`), not of the impulses: in a
/// hyperstatic packing without sliding the impulses are not unique, and
/// Gauss–Seidel drifts slowly along the indeterminate (self-stress)
/// directions, which move no body. An impulse criterion then never converges
/// (measured: a 40-disk bed stalling at 1e-3 for 200 sweeps) although the
/// motion, and the static balance, already are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Norm {
    /// Largest change over the bodies.
    Max,
    /// Quadratic mean of the changes over the bodies that have contacts.
    Quad,
}

/// Which algorithm solves the step problem (`cd.solver`). Both solve the same
/// Moreau–Jean step: the same laws, time step, barrier and targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Exact quiescence check, then the active-set Newton method on the
    /// whole step (`newton.rs`), with Gauss–Seidel as its counted fallback.
    Newton,
    /// Nonlinear Gauss–Seidel with its conjugate-gradient steps: the
    /// paper's method, kept to compare against.
    Nlgs,
}

/// Newton: rounds of Gauss–Seidel sweeps that may correct the statuses of a
/// step whose active set did not settle, and sweeps per round, before the
/// fallback to a full Gauss–Seidel solve.
pub const NEWTON_GS_ROUNDS: u32 = 3;
pub const NEWTON_GS_SWEEPS: u32 = 20;

/// Whether the conjugate-gradient steps are on when the scene does not say:
/// from rolling friction `tan 70°` up. Measured (`granrec bench`, "CD
/// solver": 150 disks, 16 d, four paired seeds): against Gauss–Seidel alone
/// they cost 1.8× more at 40°, the same at 60°, half at 70°, a third at 80°,
/// a seventh at 90°, and they bring CD to CA where CA packings are static.
pub fn krylov_by_default(mu_r: f64) -> bool {
    mu_r >= 70f64.to_radians().tan()
}

/// Solver parameters, derived once from the scene.
#[derive(Clone, Copy, Debug)]
pub struct CdParams {
    pub dt: f64,
    pub gravity: f64,
    pub vmax: f64,
    pub tolerance: f64,
    pub norm: Norm,
    pub max_sweeps: u32,
    /// Gauss–Seidel relaxation ω ∈ (0, 1]: each contact moves its impulse
    /// by ω of the way to its local solution.
    pub relaxation: f64,
    pub shuffle: bool,
    /// Alert distance (m): at least two bodies' travel `2·vmax·dt` per step,
    /// so no contact can close unseen.
    pub alert: f64,
    pub law: Law,
    /// Reference impulse `m g dt` of one disk (kg·m/s).
    pub impulse_scale: f64,
    /// Conjugate-gradient steps on the stick set every 50 sweeps of a step
    /// Gauss–Seidel has not solved, until one is mostly blocked by a bound
    /// (see `krylov.rs`).
    pub krylov: bool,
    /// A gap below this (1e-6 d) is a touching contact even if it carried
    /// nothing yet: disks placed in contact (a CA packing, a built column)
    /// have gaps of ±1e-17 m from rounding and must keep their friction.
    pub touching: f64,
    /// The step solver.
    pub solver: SolverKind,
    /// Newton (and the quiescence check): a step is solved when its law
    /// residual is at most this, in g·dt.
    pub law_tolerance: f64,
    /// Newton: regularisation ε of the factorized Delassus matrix, relative
    /// to a disk's own `W_nn / 2`; refinement removes its bias.
    pub regularization: f64,
    /// Newton: status updates per step before the fallback to Gauss–Seidel.
    pub newton_max_iterations: u32,
    /// Newton: rows in which a step's linear system may differ from the one
    /// last factorized (statuses changed, bodies moved, contacts new or
    /// gone) before it is factorized anew; below, the factor is corrected
    /// by a low-rank update (`newton/lowrank.rs`). 0 factorizes on every
    /// change.
    pub newton_dirty_max: u32,
    /// Gap projection (`Solver::project`): a loaded contact's gap that the
    /// step opened, or an overlap, above this (1e-9 d) is corrected, in at
    /// most `projection_sweeps` (1000) sweeps. Positions converge as
    /// slowly along a chain as velocities do: at 50 sweeps, loaded
    /// contacts were left with gaps of up to 1e-3 d, whose closing targets
    /// then over-determined the next step (docs/physics.md).
    pub projection_tolerance: f64,
    pub projection_sweeps: u32,
}

impl CdParams {
    pub fn from_scene(scene: &Scene) -> Self {
        let c = &scene.cd;
        let e = &scene.effects;
        let r = scene.radius();
        let mass = scene.disks.density * std::f64::consts::PI * r * r;
        let tc = scene.theta_c_deg;
        let mu_r = if !e.rolling_friction {
            0.0
        } else if tc >= 90.0 {
            f64::INFINITY
        } else {
            tc.to_radians().tan()
        };
        CdParams {
            dt: c.dt,
            gravity: c.gravity,
            vmax: c.vmax,
            tolerance: c.tolerance,
            norm: c.norm,
            max_sweeps: c.max_sweeps as u32,
            relaxation: c.relaxation,
            shuffle: c.shuffle,
            alert: (c.alert_d * scene.diameter()).max(2.2 * c.vmax * c.dt),
            law: Law {
                mu_s: e.sliding_friction.unwrap_or(f64::INFINITY),
                mu_r,
                restitution: e.restitution,
            },
            impulse_scale: mass * c.gravity * c.dt,
            touching: 1e-6 * scene.diameter(),
            krylov: c.krylov.unwrap_or(krylov_by_default(mu_r)),
            solver: c.solver,
            law_tolerance: c.law_tolerance,
            regularization: c.regularization,
            newton_max_iterations: c.newton_max_iterations as u32,
            newton_dirty_max: 24,
            projection_tolerance: 1e-9 * scene.diameter(),
            projection_sweeps: 1000,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Contact {
    key: u64,
    a: u32,
    b: Other,
    n: DVec2,
    t: DVec2,
    gap: f64,
    ra: f64,
    rb: f64,
    r_roll: f64,
    w: Delassus,
    /// Normal target `un*` of the step (`Solver::targets`).
    un_min: f64,
    /// Restitution target from the impact velocity, −∞ without one.
    bounce: f64,
    /// Whether the contact is closed: it carried a normal impulse in the
    /// last step, or touches (`CdParams::touching`).
    closed: bool,
    /// Whether its friction acts in this step: closed, or closing onto a
    /// body while the other is not yet supported (see `Solver::frictions`).
    frictional: bool,
    r: [f64; 3],
    status: ContactStatus,
}

impl Contact {
    fn view(&self, point: DVec2) -> CdContactView {
        CdContactView {
            a: self.a as usize,
            b: self.b,
            point,
            normal: self.n,
            gap: self.gap,
            rn: self.r[0],
            rt: self.r[1],
            m: self.r[2],
            status: self.status,
        }
    }
}

/// Adds to the body velocities `v`, `omega` the change an impulse change
/// `d = (Rn, Rt, M)` at contact `c` makes: `Rn n + Rt t` and torque
/// `ra Rt + M` on a, the opposite force and torque `rb Rt − M` on b.
#[inline]
fn push_impulse(
    v: &mut [DVec2],
    omega: &mut [f64],
    inv_m: &[f64],
    inv_i: &[f64],
    c: &Contact,
    d: [f64; 3],
) {
    let a = c.a as usize;
    let p = c.n * d[0] + c.t * d[1];
    v[a] += p * inv_m[a];
    omega[a] += (c.ra * d[1] + d[2]) * inv_i[a];
    if let Other::Body(j) = c.b {
        v[j] -= p * inv_m[j];
        omega[j] += (c.rb * d[1] - d[2]) * inv_i[j];
    }
}

/// A copy of the solver's iterate: velocities and contact impulses.
#[derive(Default)]
struct Snapshot {
    residual: f64,
    v: Vec<DVec2>,
    omega: Vec<f64>,
    r: Vec<([f64; 3], ContactStatus)>,
}

impl Snapshot {
    fn take(&mut self, residual: f64, v: &[DVec2], omega: &[f64], contacts: &[Contact]) {
        self.residual = residual;
        self.v.clear();
        self.v.extend_from_slice(v);
        self.omega.clear();
        self.omega.extend_from_slice(omega);
        self.r.clear();
        self.r.extend(contacts.iter().map(|c| (c.r, c.status)));
    }

    fn restore(&self, v: &mut [DVec2], omega: &mut [f64], contacts: &mut [Contact]) {
        v.copy_from_slice(&self.v);
        omega.copy_from_slice(&self.omega);
        for (c, &(r, s)) in contacts.iter_mut().zip(&self.r) {
            c.r = r;
            c.status = s;
        }
    }
}

/// Per-step solver report.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepStats {
    pub sweeps: u32,
    /// Local problems solved in the step (contacts visited over all sweeps).
    pub visits: u64,
    /// Conjugate-gradient solves and their iterations in the step.
    pub cg_solves: u32,
    pub cg_iterations: u64,
    pub residual: f64,
    /// Largest violation of a contact law left by the step, in g·dt (see
    /// [`Solver::law_residual`]): what the stopping rule does not see.
    pub law_residual: f64,
    pub converged: bool,
    pub contacts: usize,
    pub kinetic_energy: f64,
    pub max_speed: f64,
    /// The warm start already satisfied every law: nothing was solved.
    pub quiescent: bool,
    /// Newton: iterations, numeric factorizations, whether the symbolic
    /// analysis was redone, and whether the step fell back to Gauss–Seidel.
    pub newton_iterations: u32,
    pub factorizations: u32,
    /// Newton: solves with a factor made for another system (`lowrank.rs`).
    pub factor_solves: u32,
    pub symbolic: bool,
    pub fallback: bool,
    /// Largest position correction of the gap projection, in d.
    pub projection: f64,
}

/// Run-level statistics of contact dynamics.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CdStats {
    pub steps: u64,
    pub sweeps: u64,
    /// Local problems solved over the run (the active set skips the rest).
    pub visits: u64,
    /// Conjugate-gradient solves and iterations over the run (`krylov`).
    #[serde(default)]
    pub cg_solves: u64,
    #[serde(default)]
    pub cg_iterations: u64,
    pub mean_sweeps_per_step: f64,
    pub max_sweeps_in_a_step: u32,
    pub unconverged_steps: u64,
    /// Largest and mean law residual of the steps, in g·dt.
    #[serde(default)]
    pub max_law_residual: f64,
    #[serde(default)]
    pub mean_law_residual: f64,
    pub sim_time_s: f64,
    pub final_kinetic_energy: f64,
    pub final_max_speed: f64,
    pub mean_contacts: f64,
    /// Whether the final settle reached rest before its time cap.
    pub settled: bool,
    /// End state: largest net force on a disk (last step's impulses plus
    /// gravity) in units of m g, largest net torque in m g r, largest
    /// overlap in diameters.
    pub final_force_imbalance: f64,
    pub final_torque_imbalance: f64,
    pub final_max_overlap_d: f64,
    /// Steps accepted by the exact quiescence check (no solve).
    #[serde(default)]
    pub quiescent_steps: u64,
    /// Newton iterations, numeric factorizations and symbolic analyses over
    /// the run, and steps that fell back to Gauss–Seidel.
    #[serde(default)]
    pub newton_iterations: u64,
    #[serde(default)]
    pub factorizations: u64,
    /// Solves with a factor made for another system, corrected.
    #[serde(default)]
    pub factor_solves: u64,
    #[serde(default)]
    pub symbolic_analyses: u64,
    #[serde(default)]
    pub fallbacks: u64,
    /// Largest position correction of the gap projection in any step, in d.
    #[serde(default)]
    pub max_projection_d: f64,
    /// Releases made because the bed was not at rest after `max_wait_s`.
    #[serde(default)]
    pub wait_cap_hits: u64,
}

impl CdStats {
    fn add(&mut self, s: &StepStats, dt: f64) {
        self.steps += 1;
        self.sweeps += s.sweeps as u64;
        self.visits += s.visits;
        self.cg_solves += s.cg_solves as u64;
        self.cg_iterations += s.cg_iterations;
        self.max_sweeps_in_a_step = self.max_sweeps_in_a_step.max(s.sweeps);
        if !s.converged {
            self.unconverged_steps += 1;
        }
        self.max_law_residual = self.max_law_residual.max(s.law_residual);
        self.mean_law_residual += s.law_residual;
        self.sim_time_s += dt;
        self.final_kinetic_energy = s.kinetic_energy;
        self.final_max_speed = s.max_speed;
        self.mean_contacts += s.contacts as f64;
        self.quiescent_steps += s.quiescent as u64;
        self.newton_iterations += s.newton_iterations as u64;
        self.factorizations += s.factorizations as u64;
        self.factor_solves += s.factor_solves as u64;
        self.symbolic_analyses += s.symbolic as u64;
        self.fallbacks += s.fallback as u64;
        self.max_projection_d = self.max_projection_d.max(s.projection);
    }

    /// Records the end state of `bed` as left by `solver`.
    pub fn end_state(&mut self, solver: &Solver, bed: &Bed) {
        let (f, t) = solver.imbalance(bed);
        self.final_force_imbalance = f;
        self.final_torque_imbalance = t;
        let d = 2.0 * bed.max_radius;
        self.final_max_overlap_d = bed
            .contacts(0.0)
            .iter()
            .map(|c| -c.gap / d)
            .fold(0.0, f64::max);
    }

    pub fn finish(&mut self) {
        let n = self.steps.max(1) as f64;
        self.mean_sweeps_per_step = self.sweeps as f64 / n;
        self.mean_contacts /= n;
        self.mean_law_residual /= n;
    }
}

/// The contact-dynamics state of a bed: velocities and contact impulses.
pub struct Solver {
    pub params: CdParams,
    pub v: Vec<DVec2>,
    pub omega: Vec<f64>,
    pub phi: Vec<f64>,
    inv_m: Vec<f64>,
    inv_i: Vec<f64>,
    contacts: Vec<Contact>,
    /// Last step's impulses and statuses by contact key (the warm start).
    warm: Vec<(u64, [f64; 3], ContactStatus)>,
    /// Free velocities of the current step (gravity and barrier applied).
    vf: Vec<DVec2>,
    wf: Vec<f64>,
    newton: newton::Newton,
    order: Vec<u32>,
    /// Bodies changed in the last sweep (their contacts are visited) and in
    /// the current one.
    hot: Vec<bool>,
    hot_next: Vec<bool>,
    visits: u64,
    cg: (u32, u64),
    v_prev: Vec<DVec2>,
    /// Per contact, how far `project` may pull it closed (m).
    pull: Vec<f64>,
    /// Per body, how far `project` has moved it (m); per contact, how far
    /// its own corrections moved each of its two bodies.
    moved: Vec<f64>,
    own: Vec<[f64; 2]>,
    omega_prev: Vec<f64>,
    /// The best iterate of the current step (smallest residual so far).
    best: Snapshot,
    /// Closed or closing contacts of each body in the current step.
    held: Vec<u32>,
    /// Per contact: whether it is closed or closing in this step (`frictions`).
    contact_held: Vec<bool>,
    /// Scratch body velocity changes of the CG step.
    dv: Vec<DVec2>,
    dw: Vec<f64>,
    rng: TieBreak,
    views: Vec<CdContactView>,
    pub step_index: u64,
    pub time: f64,
    density: f64,
}

impl Solver {
    pub fn new(scene: &Scene, bed: &Bed) -> Self {
        let mut s = Solver {
            params: CdParams::from_scene(scene),
            v: Vec::new(),
            omega: Vec::new(),
            phi: Vec::new(),
            inv_m: Vec::new(),
            inv_i: Vec::new(),
            contacts: Vec::new(),
            warm: Vec::new(),
            vf: Vec::new(),
            wf: Vec::new(),
            newton: Default::default(),
            order: Vec::new(),
            hot: Vec::new(),
            hot_next: Vec::new(),
            visits: 0,
            cg: (0, 0),
            v_prev: Vec::new(),
            pull: Vec::new(),
            moved: Vec::new(),
            own: Vec::new(),
            omega_prev: Vec::new(),
            best: Snapshot::default(),
            held: Vec::new(),
            contact_held: Vec::new(),
            dv: Vec::new(),
            dw: Vec::new(),
            rng: TieBreak::new(scene.seed() ^ 0x005e_ed0f_c0de),
            views: Vec::new(),
            step_index: 0,
            time: 0.0,
            density: scene.disks.density,
        };
        s.sync_bodies(bed);
        s
    }

    /// Extends the body arrays to the bed's bodies (new disks start at rest).
    pub fn sync_bodies(&mut self, bed: &Bed) {
        for i in self.v.len()..bed.len() {
            let r = bed.radius[i];
            let m = self.density * std::f64::consts::PI * r * r;
            let fixed = bed.is_fixed(i);
            self.v.push(DVec2::ZERO);
            self.omega.push(0.0);
            self.phi.push(0.0);
            self.inv_m.push(if fixed { 0.0 } else { 1.0 / m });
            self.inv_i.push(if fixed { 0.0 } else { 2.0 / (m * r * r) });
        }
    }

    pub fn mass(&self, i: usize) -> f64 {
        if self.inv_m[i] > 0.0 {
            1.0 / self.inv_m[i]
        } else {
            f64::INFINITY
        }
    }

    /// Kinetic energy and largest speed (|v| + r|ω|, the fastest material point).
    pub fn kinetic(&self, bed: &Bed) -> (f64, f64) {
        let mut ke = 0.0;
        let mut vmax: f64 = 0.0;
        for i in bed.n_fixed..bed.len() {
            let m = 1.0 / self.inv_m[i];
            let inertia = 1.0 / self.inv_i[i];
            ke += 0.5 * m * self.v[i].length_squared()
                + 0.5 * inertia * self.omega[i] * self.omega[i];
            vmax = vmax.max(self.v[i].length() + bed.radius[i] * self.omega[i].abs());
        }
        (ke, vmax)
    }

    /// Advances the bed by one time step.
    pub fn step<O: Observer>(&mut self, bed: &mut Bed, obs: &mut O) -> StepStats {
        self.sync_bodies(bed);
        self.detect(bed);
        // The restitution target needs the impact velocity: the velocity at
        // the start of the step, before gravity's increment (with the free
        // velocity a disk resting on the floor "impacts" at g·dt every step
        // and, with e > 0, jitters at e·g·dt for ever; granrec bench found it).
        self.prepare();
        self.free_velocities(bed);
        self.vf.clone_from(&self.v);
        self.wf.clone_from(&self.omega);
        self.warm_start();
        self.targets();
        self.frictions();
        let mut out = StepStats::default();
        let (sweeps, residual, converged) = match self.params.solver {
            SolverKind::Nlgs => self.solve(&bed.radius, obs),
            SolverKind::Newton if self.quiescent() => {
                out.quiescent = true;
                (0, 0.0, true)
            }
            SolverKind::Newton => self.newton_step(&bed.radius, obs, &mut out),
        };
        let law_residual = self.law_residual() / (self.params.gravity * self.params.dt);
        let (projection, lift) = self.integrate(bed);
        self.store_impulses();
        self.step_index += 1;
        self.time += self.params.dt;
        let (ke, vmax) = self.kinetic(bed);
        // Gauss–Seidel work of the step: the solve's, plus Newton's rounds.
        let gs = sweeps > 0;
        let stats = StepStats {
            sweeps: sweeps + out.sweeps,
            visits: out.visits + if gs { self.visits } else { 0 },
            cg_solves: out.cg_solves + if gs { self.cg.0 } else { 0 },
            cg_iterations: out.cg_iterations + if gs { self.cg.1 } else { 0 },
            residual,
            law_residual,
            converged,
            contacts: self.contacts.len(),
            kinetic_energy: ke,
            max_speed: vmax,
            projection: projection / (2.0 * bed.max_radius),
            ..out
        };
        self.build_views(bed, obs.wants_cd_contacts());
        obs.cd_step(&CdStepView {
            step: self.step_index,
            sim_time: self.time,
            sweeps: stats.sweeps,
            residual,
            law_residual,
            converged,
            kinetic_energy: ke,
            max_speed: vmax,
            projection_lift: lift,
            bed,
            velocities: &self.v,
            omegas: &self.omega,
            contacts: &self.views,
        });
        stats
    }

    fn detect(&mut self, bed: &Bed) {
        self.contacts.clear();
        let alert = self.params.alert;
        let width = bed.width;
        for a in bed.n_fixed..bed.len() {
            let ra = bed.radius[a];
            bed.touching(bed.pos[a], ra, alert, Some(a), |b, n, gap, shift| {
                let (bcode, rb, imb, iib) = match b {
                    Other::Body(j) if j >= a => return, // each pair once, from its higher index
                    Other::Body(j) => (j as u64, bed.radius[j], self.inv_m[j], self.inv_i[j]),
                    Other::Floor => (0x3FFF_FFFF, 0.0, 0.0, 0.0),
                };
                let image = ((shift / width).round() as i64 + 1) as u64;
                let r_roll = if rb > 0.0 {
                    2.0 * ra * rb / (ra + rb)
                } else {
                    ra
                };
                self.contacts.push(Contact {
                    key: (a as u64) << 34 | bcode << 2 | image,
                    a: a as u32,
                    b,
                    n,
                    t: DVec2::new(n.y, -n.x),
                    gap,
                    ra,
                    rb,
                    r_roll,
                    w: Delassus::new(self.inv_m[a], self.inv_i[a], ra, imb, iib, rb),
                    un_min: 0.0,
                    bounce: f64::NEG_INFINITY,
                    closed: true,
                    frictional: true,
                    r: [0.0; 3],
                    status: ContactStatus::Open,
                });
            });
        }
        self.contacts.sort_unstable_by_key(|c| c.key);
    }

    fn free_velocities(&mut self, bed: &Bed) {
        let dv = self.params.gravity * self.params.dt;
        let vmax = self.params.vmax;
        for i in bed.n_fixed..bed.len() {
            let mut v = self.v[i] - DVec2::new(0.0, dv);
            let s = v.length();
            if s > vmax {
                v *= vmax / s;
            }
            self.v[i] = v;
        }
    }

    #[inline]
    fn local_velocity(&self, c: &Contact) -> [f64; 3] {
        let a = c.a as usize;
        let (vb, wb) = match c.b {
            Other::Body(j) => (self.v[j], self.omega[j]),
            Other::Floor => (DVec2::ZERO, 0.0),
        };
        let dv = self.v[a] - vb;
        [
            dv.dot(c.n),
            dv.dot(c.t) + c.ra * self.omega[a] + c.rb * wb,
            self.omega[a] - wb,
        ]
    }

    #[inline]
    fn apply(&mut self, c: &Contact, d: [f64; 3]) {
        push_impulse(&mut self.v, &mut self.omega, &self.inv_m, &self.inv_i, c, d);
    }

    /// The normal targets `un*` of the step. Predictive Signorini for a
    /// contact with a gap: the gap at the end of the step, `g + dt·un`, must
    /// not be negative, so the gap closes exactly when the contact is loaded
    /// (`un* = −g/dt`). A touching or overlapping contact (`g ≤
    /// CdParams::touching`) has the velocity form `un ≥ 0` (`un* = 0`): the
    /// targets of a resting network are then homogeneous, so resting is
    /// always kinematically admissible and the step problem is never
    /// over-determined by targets. Overlaps (an inexact step) and the gaps
    /// that the tangent step opens under a rolling disk are removed after
    /// the step by `project`, so loaded contacts start the next step
    /// touching. (Not "closed contacts get `un* = 0`": a contact closed by
    /// its last impulse but left with a gap would keep that gap for ever,
    /// and a disk would rest on contacts it does not touch.) With
    /// restitution, an approaching contact must separate at `−e·un` of its
    /// impact velocity.
    fn targets(&mut self) {
        let dt = self.params.dt;
        let touching = self.params.touching;
        for c in &mut self.contacts {
            let gap_target = if c.gap <= touching { 0.0 } else { -c.gap / dt };
            c.un_min = gap_target.max(c.bounce);
        }
    }

    /// Records, before the free velocities replace them, what needs the
    /// velocity at the start of the step: touching contacts are closed, and
    /// with restitution an approaching contact gets its bounce target from
    /// the impact velocity (with the free velocity a disk resting on the
    /// floor "impacts" at g·dt every step and, with e > 0, jitters at e·g·dt
    /// for ever; granrec bench found it).
    fn prepare(&mut self) {
        let dt = self.params.dt;
        let e = self.params.law.restitution;
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            let mut bounce = f64::NEG_INFINITY;
            if e > 0.0 {
                let un = self.local_velocity(&c)[0];
                if un < 0.0 && c.gap + dt * un <= 0.0 {
                    bounce = -e * un;
                }
            }
            self.contacts[k].bounce = bounce;
            self.contacts[k].closed = c.gap <= self.params.touching;
        }
    }

    /// Which contacts carry friction in this step. A closed contact does. A
    /// contact that closes during the step (predicted from the velocities
    /// before the solve) does when one of its moving bodies has no other
    /// closed or closing contact: a falling disk meeting the bed at one
    /// point sticks at once, as in the CA model. It is frictionless for that
    /// one step when each body is fixed or has another such contact: a disk
    /// rolling on one support into a second, or landing in a pocket. With
    /// friction there, stick at both supports and exact closure of the new
    /// gap are four conditions on three velocities, with no solution:
    /// measured, Gauss–Seidel ran 1000 sweeps to a residual of 0.34 g·dt and
    /// overlapped the supports by 3e-3 d (θc = 0, a disk rolling into a
    /// pocket), and a disk dropped exactly into a pocket rested 1.3e-3 d off
    /// centre. Making every closing contact frictionless instead raised ρ at
    /// θc = 40° by 0.034 (four seeds, 300 disks): each landing slid a step.
    /// Not "a gap below a threshold" either: a disk rolling over another at
    /// v opens its contact by (v dt)²/2d a step (4e-3 d at the barrier) and
    /// must keep its friction.
    fn frictions(&mut self) {
        let dt = self.params.dt;
        self.held.clear();
        self.held.resize(self.v.len(), 0);
        self.contact_held.clear();
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            let closing = c.gap + dt * self.local_velocity(&c)[0] < 0.0;
            let held = c.closed || closing;
            self.contact_held.push(held);
            if held {
                self.held[c.a as usize] += 1;
                if let Other::Body(j) = c.b {
                    self.held[j] += 1;
                }
            }
        }
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            // The contact's own count, if it is held itself: "alone" is "no
            // other closed or closing contact". (Counting it whether held or
            // not gave friction to a contact closing unpredicted on a disk
            // that already sat on another: stick at both is over-determined.)
            let own = u32::from(self.contact_held[k]);
            let alone_a = self.held[c.a as usize] <= own;
            let alone_b = match c.b {
                Other::Body(j) => self.inv_m[j] > 0.0 && self.held[j] <= own,
                Other::Floor => false,
            };
            self.contacts[k].frictional = c.closed || alone_a || alone_b;
        }
    }

    fn warm_start(&mut self) {
        // Merge-join of two lists sorted by key.
        let mut j = 0;
        for k in 0..self.contacts.len() {
            let key = self.contacts[k].key;
            while j < self.warm.len() && self.warm[j].0 < key {
                j += 1;
            }
            if j < self.warm.len() && self.warm[j].0 == key {
                let (_, r, status) = self.warm[j];
                self.contacts[k].r = r;
                self.contacts[k].status = status;
                self.contacts[k].closed = true;
                let c = self.contacts[k];
                self.apply(&c, r);
            }
        }
    }

    fn solve<O: Observer>(&mut self, bed_radius: &[f64], obs: &mut O) -> (u32, f64, bool) {
        self.solve_capped(bed_radius, self.params.max_sweeps, obs)
    }

    /// Gauss–Seidel from the current impulses, at most `cap` sweeps.
    fn solve_capped<O: Observer>(
        &mut self,
        bed_radius: &[f64],
        cap: u32,
        obs: &mut O,
    ) -> (u32, f64, bool) {
        let nc = self.contacts.len();
        if nc == 0 {
            return (0, 0.0, true);
        }
        self.order.clear();
        self.order.extend(0..nc as u32);
        let law = self.params.law;
        // Contacts without friction in this step: see `frictions`.
        let closing = law.frictionless();
        let scale = self.params.impulse_scale;
        let vscale = self.params.gravity * self.params.dt;
        let mut residual = f64::INFINITY;
        let mut sweeps = 0;
        let want_sweeps = obs.wants_cd_sweeps();
        self.best.residual = f64::INFINITY;
        // Active-set Gauss–Seidel: the first sweep visits every contact; a
        // later sweep visits only contacts with a body that some contact
        // changed by more than a tenth of the tolerance in the sweep before.
        // A skipped contact sees bodies that moved by less than that, so the
        // converged solution is the same to the tolerance, and the work of a
        // sweep goes where the bed is changing.
        let wake2 = (0.1 * self.params.tolerance * scale).powi(2);
        let relax = self.params.relaxation;
        self.visits = 0;
        self.cg = (0, 0);
        let nb = self.v.len();
        self.hot.clear();
        self.hot.resize(nb, true);
        self.hot_next.clear();
        self.hot_next.resize(nb, false);
        let mut krylov_on = self.params.krylov;
        while sweeps < cap {
            sweeps += 1;
            if krylov_on && sweeps % 50 == 1 && sweeps > 1 {
                // Gauss–Seidel is slow here: solve the equality rows of its
                // current statuses together (see `krylov`), then go on; after
                // a solve of which less than a tenth could be applied (a
                // bound blocked it: the statuses must change first), not
                // again in this step.
                let n = self.contacts.len();
                let alpha = self.stick_solve(3 * n + 10, 0.1 * self.params.tolerance * vscale);
                if alpha > 0.0 {
                    self.hot.fill(true);
                }
                if alpha < 0.1 {
                    krylov_on = false;
                }
            }
            if self.params.shuffle {
                for i in (1..nc).rev() {
                    let j = self.rng.index(i + 1);
                    self.order.swap(i, j);
                }
            }
            // Convergence compares the velocities with those two sweeps ago,
            // after the last sweep of the same direction: where the law's
            // solution is not unique (non-associated rolling bound, tiny open
            // gaps) forward and backward sweeps may settle on two neighbouring
            // solutions and alternate between them for ever.
            if sweeps % 2 == 1 {
                self.v_prev.clear();
                self.v_prev.extend_from_slice(&self.v);
                self.omega_prev.clear();
                self.omega_prev.extend_from_slice(&self.omega);
            }
            // Symmetric Gauss–Seidel: odd sweeps go forward (contacts sorted
            // bottom-up by the upper disk's index), even sweeps backward, so a
            // load on top reaches the bottom of a chain in one sweep instead of
            // one contact per sweep.
            let backward = sweeps % 2 == 0;
            let mut any = false;
            // Split borrows: the loop reads and writes contacts and body
            // velocities in place, without copying a contact.
            let Solver {
                contacts,
                v,
                omega,
                inv_m,
                inv_i,
                order,
                hot,
                hot_next,
                visits,
                ..
            } = &mut *self;
            for idx in 0..nc {
                let k = order[if backward { nc - 1 - idx } else { idx }] as usize;
                let c = &mut contacts[k];
                let a = c.a as usize;
                let j = match c.b {
                    Other::Body(j) => j,
                    Other::Floor => usize::MAX,
                };
                // Active set: skip a contact whose bodies did not change.
                if !hot[a] && (j == usize::MAX || !hot[j]) {
                    continue;
                }
                *visits += 1;
                let (vb, wb) = if j == usize::MAX {
                    (DVec2::ZERO, 0.0)
                } else {
                    (v[j], omega[j])
                };
                let dv = v[a] - vb;
                let w = c.w;
                let uf = [
                    dv.dot(c.n) - w.nn * c.r[0],
                    dv.dot(c.t) + c.ra * omega[a] + c.rb * wb - w.tt * c.r[1] - w.tr * c.r[2],
                    omega[a] - wb - w.tr * c.r[1] - w.rr * c.r[2],
                ];
                let Local { rn, rt, m, status } = law::solve(
                    if c.frictional { &law } else { &closing },
                    &w,
                    uf,
                    c.un_min,
                    c.r_roll,
                );
                // Under-relaxation: a convex combination of two admissible
                // impulses (the admissible set is a convex cone) is admissible.
                let d = [
                    relax * (rn - c.r[0]),
                    relax * (rt - c.r[1]),
                    relax * (m - c.r[2]),
                ];
                let (rn, rt, m) = (c.r[0] + d[0], c.r[1] + d[1], c.r[2] + d[2]);
                c.r = [rn, rt, m];
                c.status = status;
                if d == [0.0; 3] {
                    continue;
                }
                push_impulse(v, omega, inv_m, inv_i, c, d);
                let dm = d[2] / c.r_roll;
                if d[0] * d[0] + d[1] * d[1] + dm * dm > wake2 {
                    any = true;
                    hot_next[a] = true;
                    // A fixed body never changes: it wakes nothing.
                    if j != usize::MAX && inv_m[j] > 0.0 {
                        hot_next[j] = true;
                    }
                }
            }
            std::mem::swap(&mut self.hot, &mut self.hot_next);
            self.hot_next.fill(false);
            // A forward–backward pair is the unit of convergence.
            let pair_done = sweeps % 2 == 0 || !any;
            if pair_done {
                residual = if any {
                    self.velocity_change(bed_radius) / vscale
                } else {
                    0.0
                };
            }
            if want_sweeps {
                self.build_views_from_contacts();
                obs.cd_sweep(&CdSweepView {
                    step: self.step_index + 1,
                    sweep: sweeps,
                    residual,
                    contacts: &self.views,
                });
            }
            if pair_done && residual <= self.params.tolerance {
                return (sweeps, residual, true);
            }
            // Keep the best iterate (on every halving of the residual, so at
            // most a few dozen copies a step).
            if pair_done && residual < 0.5 * self.best.residual {
                self.best
                    .take(residual, &self.v, &self.omega, &self.contacts);
            }
        }
        // Capped. Gauss–Seidel without sliding is not monotone: a contact
        // whose normal impulse vanishes drops a tangential impulse that no
        // bound limited, and the residual can climb back from 1e-4 to 0.4
        // (measured on the θc = 0 lattice). Leave the step at its best
        // iterate, not its last.
        if residual > self.best.residual {
            residual = self.best.residual;
            self.best
                .restore(&mut self.v, &mut self.omega, &mut self.contacts);
        }
        (sweeps, residual, false)
    }

    /// Largest violation of the contact laws by the current velocities and
    /// impulses (m/s): for each contact, the change of its relative velocity
    /// (normal, tangential, and rolling times the rolling radius) that its
    /// exact local solve would make now. Not the stopping rule, a report:
    /// Gauss–Seidel on a stiff chain changes the body velocities little over
    /// a sweep while each contact undoes its neighbour's correction, so the
    /// velocity-change rule stops where the laws are still violated
    /// (measured: a 30-disk leaning chain at θc = 90° toppled with every
    /// step "converged" and stick violated by 4e-3 g·dt). As the stopping
    /// rule at 1e-5, 78% of the steps of a 300-disk deposition ran to the cap
    /// (4× the time), so it is measured and reported instead.
    pub(crate) fn law_residual(&self) -> f64 {
        let law = &self.params.law;
        let closing = &law.frictionless();
        let mut worst: f64 = 0.0;
        for c in &self.contacts {
            let [un, ut, wr] = self.local_velocity(c);
            let w = c.w;
            let uf = [
                un - w.nn * c.r[0],
                ut - w.tt * c.r[1] - w.tr * c.r[2],
                wr - w.tr * c.r[1] - w.rr * c.r[2],
            ];
            let l = law::solve(
                if c.frictional { law } else { closing },
                &w,
                uf,
                c.un_min,
                c.r_roll,
            );
            let d = [l.rn - c.r[0], l.rt - c.r[1], l.m - c.r[2]];
            let du = [
                w.nn * d[0],
                w.tt * d[1] + w.tr * d[2],
                (w.tr * d[1] + w.rr * d[2]) * c.r_roll,
            ];
            worst = worst.max(du[0].abs() + du[1].abs() + du[2].abs());
        }
        worst
    }

    /// Norm of the body-velocity change over the last sweep (m/s).
    fn velocity_change(&self, radius: &[f64]) -> f64 {
        let (mut max, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
        for i in 0..self.v.len() {
            if self.inv_m[i] == 0.0 {
                continue;
            }
            let dv = (self.v[i] - self.v_prev[i]).length()
                + radius[i] * (self.omega[i] - self.omega_prev[i]).abs();
            if dv > 0.0 {
                max = max.max(dv);
                sum2 += dv * dv;
                n += 1;
            }
        }
        match self.params.norm {
            Norm::Max => max,
            Norm::Quad => (sum2 / n.max(1) as f64).sqrt(),
        }
    }

    fn integrate(&mut self, bed: &mut Bed) -> (f64, f64) {
        let dt = self.params.dt;
        for i in bed.n_fixed..bed.len() {
            bed.pos[i] += self.v[i] * dt;
            self.phi[i] += self.omega[i] * dt;
        }
        let projected = self.project(bed);
        bed.reindex();
        projected
    }

    /// Gap projection, after the positions have moved: no contact ends
    /// overlapped, and a loaded contact (`Rn > 0`, not open) ends touching
    /// again if this step opened it. `x += dt·v` moves a disk along the
    /// tangent of its path: one rolling over a support at speed v leaves a
    /// gap of `(v dt)²/2d` however exact the step (4e-3 d at the barrier),
    /// whose closing target would over-determine the next step (`targets`).
    /// Each contact moves its two bodies along its current normal, in
    /// proportion to their inverse masses, to the exact gap zero (a
    /// nonlinear Gauss–Seidel on positions, `CdParams::projection_sweeps`
    /// sweeps at most, until every gap is within `projection_tolerance`).
    /// Only positions move, along normals: no velocity, impulse or rotation
    /// changes, and a disk at rest on touching contacts is not touched.
    /// Returns the largest correction, in m, and the potential energy it
    /// added (J).
    fn project(&mut self, bed: &mut Bed) -> (f64, f64) {
        let tol = self.params.projection_tolerance;
        let width = bed.width;
        let mut largest = 0.0f64;
        let mut lift = 0.0;
        let g = self.params.gravity;
        let dt = self.params.dt;
        // How far each loaded contact may be pulled closed: the gap this
        // step opened. That is the gap of the tangent step of its relative
        // motion, `(vt dt)²/2L` about a disk of centre distance L (taken
        // twice), the normal velocity an inexact solve left it (`un dt`,
        // zero when the step is exact), and how far the projection's other
        // corrections have moved its two bodies (`moved` less its own). A
        // gap that was there before the step is left to the next step's
        // target, and a disk locked in place is not pulled: the projection
        // cannot let it creep.
        self.moved.clear();
        self.moved.resize(bed.len(), 0.0);
        self.own.clear();
        self.own.resize(self.contacts.len(), [0.0; 2]);
        self.pull.clear();
        for c in &self.contacts {
            let curvature = match c.b {
                Other::Body(j) => {
                    let vt = (self.v[c.a as usize] - self.v[j]).dot(c.t) * dt;
                    vt * vt / (c.ra + c.rb)
                }
                Other::Floor => 0.0,
            };
            let opened = self.local_velocity(c)[0].max(0.0) * dt;
            self.pull.push(curvature + opened);
        }
        for _ in 0..self.params.projection_sweeps {
            let mut worst = 0.0f64;
            for (k, c) in self.contacts.iter().enumerate() {
                let a = c.a as usize;
                // The other body (`a` itself for the floor), its position
                // in the image the contact was detected in, its inverse mass.
                let (jb, pb, imb) = match c.b {
                    Other::Body(j) => {
                        let shift = ((c.key & 3) as f64 - 1.0) * width;
                        (j, bed.pos[j] + DVec2::new(shift, 0.0), self.inv_m[j])
                    }
                    Other::Floor => (a, DVec2::new(bed.pos[a].x, 0.0), 0.0),
                };
                let d = bed.pos[a] - pb;
                let dist = d.length();
                let gap = dist - c.ra - c.rb;
                // Loaded: its last local solve (or Newton row) kept it
                // closed. Not `Rn > 0` alone: under-relaxed Gauss–Seidel
                // leaves a separating contact a decaying Rn (0.2× a sweep)
                // that would glue a falling disk to its support.
                let loaded = c.r[0] > 0.0 && c.status != ContactStatus::Open;
                // What others moved its bodies by.
                let mut by_others = self.moved[a] - self.own[k][0];
                if jb != a {
                    by_others += self.moved[jb] - self.own[k][1];
                }
                let allowed = self.pull[k] + by_others;
                if gap.abs() <= tol || (gap > 0.0 && !(loaded && gap <= allowed + tol)) {
                    continue;
                }
                let ima = self.inv_m[a];
                let n = d / dist;
                let share = gap / (ima + imb);
                // m·Δy = −n_y·share on a, +n_y·share on b: equal and opposite.
                bed.pos[a] -= n * (share * ima);
                let step_a = (share * ima).abs();
                self.moved[a] += step_a;
                self.own[k][0] += step_a;
                if jb != a {
                    bed.pos[jb] += n * (share * imb);
                    let step_b = (share * imb).abs();
                    self.moved[jb] += step_b;
                    self.own[k][1] += step_b;
                }
                if imb == 0.0 {
                    lift -= g * n.y * share;
                }
                worst = worst.max(gap.abs());
            }
            largest = largest.max(worst);
            if worst <= tol {
                break;
            }
        }
        (largest, lift)
    }

    fn store_impulses(&mut self) {
        self.warm.clear();
        self.warm.extend(
            self.contacts
                .iter()
                .filter(|c| c.r[0] > 0.0)
                .map(|c| (c.key, c.r, c.status)),
        );
    }

    /// Sweep views carry impulses and statuses only (positions are those of
    /// the step's start, so no contact point).
    fn build_views_from_contacts(&mut self) {
        self.views.clear();
        self.views
            .extend(self.contacts.iter().map(|c| c.view(DVec2::ZERO)));
    }

    fn build_views(&mut self, bed: &Bed, wanted: bool) {
        self.views.clear();
        if !wanted {
            return;
        }
        self.views.extend(self.contacts.iter().map(|c| {
            let p = bed.pos[c.a as usize] - c.n * (c.ra + 0.5 * c.gap);
            c.view(DVec2::new(crate::geometry::wrap_x(p.x, bed.width), p.y))
        }));
    }

    /// The contacts of the last step as views (built when `wants_cd_contacts`).
    pub fn contact_views(&mut self, bed: &Bed) -> &[CdContactView] {
        self.build_views(bed, true);
        &self.views
    }

    /// Per-disk net force and torque of the last step's impulses plus gravity,
    /// in units of m g and m g r: the static balance residual of each disk.
    pub fn imbalance(&self, bed: &Bed) -> (f64, f64) {
        let mut f = vec![DVec2::ZERO; bed.len()];
        let mut tq = vec![0.0; bed.len()];
        for c in &self.contacts {
            let a = c.a as usize;
            let p = c.n * c.r[0] + c.t * c.r[1];
            f[a] += p;
            tq[a] += c.ra * c.r[1] + c.r[2];
            if let Other::Body(j) = c.b {
                f[j] -= p;
                tq[j] += c.rb * c.r[1] - c.r[2];
            }
        }
        let (mut fmax, mut tmax) = (0.0f64, 0.0f64);
        for i in bed.n_fixed..bed.len() {
            let w = 1.0 / self.inv_m[i] * self.params.gravity * self.params.dt;
            let net = f[i] - DVec2::new(0.0, w);
            fmax = fmax.max(net.length() / w);
            tmax = tmax.max(tq[i].abs() / (w * bed.radius[i]));
        }
        (fmax, tmax)
    }
}

/// Whether every deposited disk is slower than `rest_speed`.
pub fn at_rest(max_speed: f64, rest_speed: f64) -> bool {
    max_speed < rest_speed
}

/// Consecutive steps below the rest speed that make a bed static: a disk
/// just starting to roll from a marginal balance accelerates slowly.
pub const REST_STEPS: u32 = 10;

/// Steps until the bed is at rest (every disk slower than `rest_speed` for
/// [`REST_STEPS`] steps) or `cap_s` of simulated time has passed. Returns
/// whether it came to rest.
pub fn settle<O: Observer>(
    solver: &mut Solver,
    bed: &mut Bed,
    stats: &mut CdStats,
    rest_speed: f64,
    cap_s: f64,
    obs: &mut O,
) -> Result<bool, Interrupted> {
    settle_until(solver, bed, stats, None, rest_speed, cap_s, obs)
}

/// Like [`settle`], but with `watch = Some(i)` only body `i` must be at rest.
pub fn settle_until<O: Observer>(
    solver: &mut Solver,
    bed: &mut Bed,
    stats: &mut CdStats,
    watch: Option<usize>,
    rest_speed: f64,
    cap_s: f64,
    obs: &mut O,
) -> Result<bool, Interrupted> {
    let t0 = solver.time;
    let mut quiet = 0;
    loop {
        let s = solver.step(bed, obs);
        stats.add(&s, solver.params.dt);
        let speed = match watch {
            None => s.max_speed,
            Some(i) => solver.v[i].length() + bed.radius[i] * solver.omega[i].abs(),
        };
        quiet = if at_rest(speed, rest_speed) {
            quiet + 1
        } else {
            0
        };
        if obs.should_stop() {
            return Err(Interrupted);
        }
        if quiet >= REST_STEPS {
            return Ok(true);
        }
        if solver.time - t0 >= cap_s {
            return Ok(false);
        }
    }
}

/// CD deposition of the scene's release sequence (paper Fig. 5c).
pub fn deposit<O: Observer>(scene: &Scene, obs: &mut O) -> anyhow::Result<(Bed, CdStats)> {
    let mut bed = Bed::new(scene);
    obs.run_started(scene, &bed);
    let mut solver = Solver::new(scene, &bed);
    let mut release = crate::release::ReleaseSequence::new(scene.seed(), bed.width);
    let mut stats = CdStats::default();
    let r = scene.radius();
    let gap = scene.release.height_d * scene.diameter();
    for k in 0..scene.count() {
        let x = release.next_x();
        let y = crate::ca::landing_height(&bed, x, r)? + gap;
        let at = DVec2::new(x, y);
        obs.disk_released(k, at);
        bed.push(at, r);
        solver.sync_bodies(&bed);
        let watch = match scene.release.next_when {
            NextRelease::BedAtRest => None,
            NextRelease::DiskAtRest => Some(bed.len() - 1),
        };
        let rested = settle_until(
            &mut solver,
            &mut bed,
            &mut stats,
            watch,
            scene.release.rest_speed,
            scene.release.max_wait_s,
            obs,
        )?;
        stats.wait_cap_hits += u64::from(!rested);
        obs.disk_deposited(k, &bed);
    }
    stats.settled = settle(
        &mut solver,
        &mut bed,
        &mut stats,
        scene.release.rest_speed,
        scene.release.settle_cap_s,
        obs,
    )?;
    stats.end_state(&solver, &bed);
    stats.finish();
    Ok((bed, stats))
}

/// Relaxes a finished bed by CD until static (paper Fig. 5b).
pub fn relax<O: Observer>(
    scene: &Scene,
    bed: &mut Bed,
    obs: &mut O,
) -> Result<CdStats, Interrupted> {
    let mut solver = Solver::new(scene, bed);
    let mut stats = CdStats::default();
    obs.phase("cd relaxation", bed);
    stats.settled = settle(
        &mut solver,
        bed,
        &mut stats,
        scene.release.rest_speed,
        scene.release.settle_cap_s,
        obs,
    )?;
    stats.end_state(&solver, bed);
    stats.finish();
    Ok(stats)
}
