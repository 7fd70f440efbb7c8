//! The stages of one time step, in order, and the motion they end with:
//! free velocities, the solve, `x += dt v`, the gap projection.

use super::diagnostics::StepStats;
use super::projection::Projected;
use super::{Solver, SolverKind};
use crate::observe::clock::stage_seconds;
use crate::observe::{CdStepView, Observer};
use crate::world::bed::Bed;
use glam::DVec2;
impl Solver {
    /// Advances the bed by one time step.
    pub fn step<O: Observer>(&mut self, bed: &mut Bed, obs: &mut O) -> StepStats {
        let t0 = stage_seconds();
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
        let frictional = self.frictional_contacts();
        let mut out = StepStats::default();
        // A pass that measured the law residual of the state the step ends
        // with leaves it here, so that it is not measured twice (one pass
        // over every contact: a tenth of a step on a bed at rest).
        self.known_law_residual = None;
        let (sweeps, residual, converged) = match self.params.solver {
            SolverKind::Nlgs => {
                let t1 = stage_seconds();
                out.stage.setup = t1 - t0;
                let solved = self.solve(&bed.radius, obs);
                out.stage.gauss_seidel = stage_seconds() - t1;
                solved
            }
            SolverKind::Newton => match self.quiescence() {
                (true, warm) => {
                    out.stage.setup = stage_seconds() - t0;
                    out.quiescent = true;
                    self.known_law_residual = Some(warm);
                    (0, 0.0, true)
                }
                (false, _) => {
                    out.stage.setup = stage_seconds() - t0;
                    self.newton_step(&bed.radius, obs, &mut out)
                }
            },
        };
        if self.params.solver == SolverKind::Newton && self.params.split {
            let still = self.params.law_tolerance * self.params.gravity * self.params.dt;
            let mut sp = std::mem::take(&mut self.split);
            sp.mark_resting(self, &bed.radius, still);
            self.split = sp;
        }
        // The Newton solver drops the friction of a contact that re-closes
        // after its friction was switched on (`newton.rs`, `close`): the law
        // of that contact for the step, counted.
        out.friction_drops = frictional.saturating_sub(self.frictional_contacts()) as u32;
        let law_residual = self
            .known_law_residual
            .take()
            .unwrap_or_else(|| self.law_residual())
            / (self.params.gravity * self.params.dt);
        let t2 = stage_seconds();
        let projected = self.integrate(bed);
        out.stage.projection = stage_seconds() - t2;
        self.store_impulses();
        self.step_index += 1;
        self.time += self.params.dt;
        let (ke, vmax) = self.kinetic(bed);
        // Gauss–Seidel work of the step: the solve's, plus Newton's rounds.
        let gs = sweeps > 0;
        let mut stats = StepStats {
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
            projection: projected.largest / (2.0 * bed.max_radius),
            projection_sweeps: projected.sweeps,
            projection_capped: projected.capped,
            projection_direct: projected.direct,
            ..out
        };
        self.last_exact = converged;
        self.build_views(bed, obs.wants_cd_contacts());
        stats.stage.other = (stage_seconds() - t0) - stats.stage.total();
        obs.cd_step(&CdStepView {
            step: self.step_index,
            sim_time: self.time,
            sweeps: stats.sweeps,
            residual,
            law_residual,
            converged,
            kinetic_energy: ke,
            max_speed: vmax,
            projection_lift: projected.lift,
            bed,
            velocities: &self.v,
            omegas: &self.omega,
            contacts: &self.views,
        });
        stats
    }

    pub(super) fn free_velocities(&mut self, bed: &Bed) {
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

    pub(super) fn integrate(&mut self, bed: &mut Bed) -> Projected {
        let dt = self.params.dt;
        for i in bed.n_fixed..bed.len() {
            bed.pos[i] += self.v[i] * dt;
            self.phi[i] += self.omega[i] * dt;
        }
        let projected = self.project(bed);
        bed.reindex();
        projected
    }
}
