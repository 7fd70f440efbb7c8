//! Contact dynamics (Moreau–Jean): rigid disks, implicit velocity stepping,
//! the impulses of a step from nonlinear Gauss–Seidel (the paper's method)
//! or the Newton step solver, both on the exact local laws ([`law`]).
//!
//! One time step (`step.rs`) is a list of stages (after rapier and Box2D v3):
//! 1. `detect` (`detect.rs`): contacts with a gap below the alert distance
//!    (periodic x), from a neighbour list that queries the cell grid again
//!    only for disks that moved (`neighbours.rs`), sorted by a stable key;
//! 2. `prepare` (`detect.rs`): what needs the velocity at the start of the
//!    step (touching contacts are closed; the restitution target);
//! 3. `free_velocities` (`step.rs`): gravity, then the velocity barrier
//!    `|v| ≤ vmax`;
//! 4. `warm_start` (`detect.rs`): last step's impulses of the same contacts,
//!    applied (those contacts are *closed*);
//! 5. `targets`, `frictions` (`detect.rs`): the normal targets `un*`, and
//!    which contacts carry friction in this step;
//! 6. the solve: Gauss–Seidel sweeps (`gauss_seidel.rs`, with optional
//!    conjugate-gradient steps on the stick set, `krylov.rs`), or the exact
//!    quiescence check and the Newton solver (`newton.rs`, its factor
//!    reuse in `newton/lowrank.rs`); then the law residual is measured
//!    (`diagnostics.rs`);
//! 7. `integrate` (`step.rs`): `x += dt v`, `φ += dt ω` (Moreau–Jean,
//!    θ = 1), then the gap projection (`projection.rs`: position
//!    Gauss–Seidel, and with the Newton solver a direct phase where it
//!    stalls);
//! 8. `store_impulses` (`detect.rs`) for the next warm start.
//!
//! `contact.rs` holds the contact and the maps between body and contact
//! velocities and impulses; `diagnostics.rs` what a step and a run report;
//! `deposit.rs` the deposition loop and the relaxation of a given bed.
//!
//! References: J. J. Moreau, Eur. J. Mech. A 13, 93 (1994); M. Jean, Comput.
//! Methods Appl. Mech. Eng. 177, 235 (1999); the rolling law of Bratberg,
//! Radjai & Hansen, PRE 66, 031303 (2002), Eq. (6).

mod block_llt;
mod contact;
mod detect;
mod diagnostics;
mod gauss_seidel;
mod krylov;
pub mod law;
mod neighbours;
mod newton;
mod projection;
mod settle;
mod split;
mod step;

pub use crate::scene::{Norm, SolverKind};
pub use diagnostics::{CdStats, StageTimes, StepStats};
pub use newton::NewtonReport;
pub use settle::{REST_STEPS, at_rest, settle, settle_until};

use contact::{Interaction, local_velocity, push_impulse};
use gauss_seidel::Snapshot;

use crate::observe::{CdContactView, ContactStatus};
use crate::scene::Scene;
use crate::world::bed::Bed;
use crate::world::release::TieBreak;
use glam::DVec2;
use law::Law;

/// Whether the conjugate-gradient steps are on when the scene does not say:
/// from rolling friction `tan 70°` up. Measured (`granrec bench`, "CD
/// solver": 150 disks, 16 d, four paired seeds): against Gauss–Seidel alone
/// they cost 1.8× more at 40°, the same at 60°, half at 70°, a third at 80°,
/// a seventh at 90°, and they bring CD to CA where CA packings are static.
pub fn krylov_by_default(mu_r: f64) -> bool {
    mu_r >= 70f64.to_radians().tan()
}

/// Whether the Newton solver's gap projection takes its direct phase when
/// the scene does not say: where the rolling law is weak, `μr < tan 12.5°`
/// (free rolling included). Measured (`docs/bench/projection/run.sh BIN
/// summary` tabulates the committed runs: 150 disks, 16 d, eight paired
/// seeds; unconverged steps with the phase against the sweeps alone): 39
/// against 1160 at 10°, where the sweeps jam two seeds of eight (335 and
/// 816), and 19 against 2008 on seed 0 at θc = 0 (12–84 on four more
/// seeds with the phase); from 15° up no better (15°: 17 against 3, 25°: 7
/// against 32, 50°: 2 against 0, 70°: 34 against 30; 1000 disks at 40°,
/// seeds 4–11: 427 against 233). 12.5° is the midpoint of the last angle
/// where it wins and the first where it does not.
pub fn projection_direct_by_default(mu_r: f64) -> bool {
    mu_r < 12.5f64.to_radians().tan()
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
    /// Detection's neighbour list (`neighbours.rs`) holds the pairs within
    /// `alert + neighbour_skin` (the skin: one alert distance) and queries
    /// the grid again for a disk that moved a third of the skin.
    pub neighbour_skin: f64,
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
    /// Newton: linear solves in each round after the first (40), and in
    /// the first (`newton_first_round`, 40 too by default; a tall bed's
    /// step whose statuses change one at a time needs more, and 240 solves
    /// most of them: docs/physics.md, "What limits it now", *A longer
    /// first round*, which says why it is not the default yet).
    pub newton_max_iterations: u32,
    pub newton_first_round: u32,
    /// Newton: rows in which a step's linear system may differ from the one
    /// last factorized (statuses changed, bodies moved, contacts new or
    /// gone) before it is factorized anew; below, the factor is corrected
    /// by a low-rank update (`newton/lowrank.rs`). 0 factorizes on every
    /// change.
    pub newton_dirty_max: u32,
    /// Newton: rounds of Gauss–Seidel sweeps (3) that may correct the
    /// statuses of a step whose active set did not settle, and sweeps per
    /// round (20), before the counted fallback to a full Gauss–Seidel solve.
    pub newton_gs_rounds: u32,
    pub newton_gs_sweeps: u32,
    /// Newton: iterations (4) after which a step releases one row at a
    /// time, the most violated first (the classical primal rule against
    /// cycling; `Newton::release`).
    pub newton_single_release_after: u32,
    /// Newton: status tolerance (1e-11, scaled units g·dt, m g dt): a
    /// multiplier must have the wrong sign by more than this to release a
    /// row, far below the law tolerance, so rounding cannot flip a status
    /// back and forth.
    pub newton_flip: f64,
    /// Newton: a row within this (1e-13, scaled) of its bound after a
    /// partial step has reached it (`Newton::block`).
    pub newton_at_bound: f64,
    /// Newton: the linear tolerance as a share of `law_tolerance` (1e-3):
    /// the equation residual at which the proximal term counts as gone and
    /// a bound row counts as still; a linear solve is refined to a tenth
    /// of it.
    pub newton_linear_share: f64,
    /// Gap projection (`Solver::project`): a loaded contact's gap that the
    /// step opened, or an overlap, above this (1e-9 d) is corrected, in at
    /// most `projection_sweeps` (1000) sweeps. Positions converge as
    /// slowly along a chain as velocities do: at 50 sweeps, loaded
    /// contacts were left with gaps of up to 1e-3 d, whose closing targets
    /// then over-determined the next step (docs/history.md, "Projection variants").
    pub projection_tolerance: f64,
    pub projection_sweeps: u32,
    /// Gap projection, direct phase (`projection.rs`; Newton solver with
    /// `cd.projection_direct`, else `projection_stall = 0`): it starts where the
    /// sweeps' worst correction is above `projection_stall_ratio` (0.5) ×
    /// the worst `projection_stall` (10) sweeps earlier, at most twice a
    /// step (`projection_stall = 0` turns it off). At most
    /// `projection_iterations` (8) Gauss–Newton steps on
    /// `(W + κ JᵀJ) Δx = −κ Jᵀ g`, with `κ = projection_penalty` (1e8) ×
    /// the largest mass, bodies at rest weighted `projection_still_weight`
    /// (1e4) in `W` (Newton solver), and a step that moves a body more than
    /// `projection_trust` (100) × the worst held gap, or more than
    /// `projection_max_move`, damped; a phase that moved a body farther
    /// than `projection_max_move` in all is undone. That bound is `vmax·dt`
    /// (0.09 d by default), the farthest the step itself can move a body:
    /// the projection corrects the step's motion, it does not add another.
    pub projection_stall: u32,
    pub projection_stall_ratio: f64,
    pub projection_iterations: u32,
    pub projection_penalty: f64,
    pub projection_still_weight: f64,
    pub projection_trust: f64,
    pub projection_max_move: f64,
    /// Newton: try the split at the bed at rest first (`split.rs`).
    pub split: bool,
    /// Newton: a step it does not solve is solved by Gauss–Seidel from the
    /// warm start (counted). Off for the split's moving part, whose
    /// failure sends the whole step to the Newton solver instead.
    pub newton_gs_fallback: bool,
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
        let alert = (c.alert_d * scene.diameter()).max(2.2 * c.vmax * c.dt);
        CdParams {
            dt: c.dt,
            gravity: c.gravity,
            vmax: c.vmax,
            tolerance: c.tolerance,
            norm: c.norm,
            max_sweeps: c.max_sweeps as u32,
            relaxation: c.relaxation,
            shuffle: c.shuffle,
            alert,
            neighbour_skin: alert,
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
            newton_first_round: c.newton_first_round as u32,
            newton_dirty_max: 24,
            newton_gs_rounds: 3,
            newton_gs_sweeps: 20,
            newton_single_release_after: 4,
            newton_flip: 1e-11,
            newton_at_bound: 1e-13,
            newton_linear_share: 1e-3,
            projection_tolerance: 1e-9 * scene.diameter(),
            projection_sweeps: 1000,
            // Gauss–Seidel, the paper's method, keeps the sweeps alone.
            projection_stall: if c.solver == SolverKind::Newton
                && c.projection_direct
                    .unwrap_or_else(|| projection_direct_by_default(mu_r))
            {
                10
            } else {
                0
            },
            projection_stall_ratio: 0.5,
            projection_iterations: 8,
            projection_penalty: 1e8,
            projection_still_weight: 1e4,
            projection_trust: 100.0,
            projection_max_move: c.vmax * c.dt,
            split: c.split,
            newton_gs_fallback: true,
        }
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
    contacts: Vec<Interaction>,
    /// Last step's impulses and statuses by contact key (the warm start).
    warm: Vec<(u64, [f64; 3], ContactStatus)>,
    /// Free velocities of the current step (gravity and barrier applied).
    vf: Vec<DVec2>,
    wf: Vec<f64>,
    newton: newton::Newton,
    /// Detection's neighbour list, kept across steps.
    neighbours: neighbours::Neighbours,
    /// The law residual of the current state, where a pass of the step
    /// already measured it (`step.rs`).
    known_law_residual: Option<f64>,
    /// Whether the last step solved its laws (`converged`): only then do its
    /// impulses close their contacts for the next one (`warm_start`).
    last_exact: bool,
    /// The split at the bed at rest (`split.rs`), with its own workspace.
    split: split::Split,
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
    /// Contacts of each body (CSR), for `project`'s lists of contacts to visit.
    proj_start: Vec<usize>,
    proj_list: Vec<u32>,
    /// `project`'s lists of contacts to visit in this sweep (a min-heap)
    /// and the next, and whether each contact is on them (kept across
    /// steps: no allocation a step).
    proj_cur: std::collections::BinaryHeap<std::cmp::Reverse<u32>>,
    proj_next: Vec<u32>,
    proj_listed: (Vec<bool>, Vec<bool>),
    /// Per body: it did not move in this step (`project`).
    still: Vec<bool>,
    /// `project`'s direct phase: the contacts it holds, its workspace.
    proj_held: Vec<u8>,
    proj_direct: projection::Direct,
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
        let mut s = Solver::bare(
            CdParams::from_scene(scene),
            scene.disks.density,
            scene.seed() ^ 0x005e_ed0f_c0de,
        );
        s.sync_bodies(bed);
        s
    }

    /// A solver without bodies or contacts (`split.rs` fills one with the
    /// moving part of a step).
    fn bare(params: CdParams, density: f64, seed: u64) -> Self {
        Solver {
            params,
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
            neighbours: Default::default(),
            known_law_residual: None,
            last_exact: true,
            split: Default::default(),
            order: Vec::new(),
            hot: Vec::new(),
            hot_next: Vec::new(),
            visits: 0,
            cg: (0, 0),
            v_prev: Vec::new(),
            pull: Vec::new(),
            moved: Vec::new(),
            own: Vec::new(),
            proj_start: Vec::new(),
            proj_list: Vec::new(),
            proj_cur: std::collections::BinaryHeap::new(),
            proj_next: Vec::new(),
            proj_listed: (Vec::new(), Vec::new()),
            still: Vec::new(),
            proj_held: Vec::new(),
            proj_direct: Default::default(),
            omega_prev: Vec::new(),
            best: Snapshot::default(),
            held: Vec::new(),
            contact_held: Vec::new(),
            dv: Vec::new(),
            dw: Vec::new(),
            rng: TieBreak::new(seed),
            views: Vec::new(),
            step_index: 0,
            time: 0.0,
            density,
        }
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

    #[inline]
    fn local_velocity(&self, c: &Interaction) -> [f64; 3] {
        local_velocity(c, &self.v, &self.omega)
    }

    #[inline]
    fn apply(&mut self, c: &Interaction, d: [f64; 3]) {
        push_impulse(&mut self.v, &mut self.omega, &self.inv_m, &self.inv_i, c, d);
    }
}
