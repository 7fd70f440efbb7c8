//! Nonlinear Gauss–Seidel (`cd.solver = "nlgs"`, the paper's method):
//! sweeps of exact local solves, its best iterate, its stopping rule.

use super::contact::{Interaction, push_impulse};
use super::law::{self, Local};
use super::{Norm, Solver};
use crate::observe::{CdSweepView, ContactStatus, Observer};
use crate::world::bed::Other;
use glam::DVec2;
/// A copy of the solver's iterate: velocities and contact impulses.
#[derive(Default)]
pub(super) struct Snapshot {
    pub(super) residual: f64,
    pub(super) v: Vec<DVec2>,
    pub(super) omega: Vec<f64>,
    pub(super) r: Vec<([f64; 3], ContactStatus)>,
}

impl Snapshot {
    pub(super) fn take(
        &mut self,
        residual: f64,
        v: &[DVec2],
        omega: &[f64],
        contacts: &[Interaction],
    ) {
        self.residual = residual;
        self.v.clear();
        self.v.extend_from_slice(v);
        self.omega.clear();
        self.omega.extend_from_slice(omega);
        self.r.clear();
        self.r.extend(contacts.iter().map(|c| (c.r, c.status)));
    }

    pub(super) fn restore(&self, v: &mut [DVec2], omega: &mut [f64], contacts: &mut [Interaction]) {
        v.copy_from_slice(&self.v);
        omega.copy_from_slice(&self.omega);
        for (c, &(r, s)) in contacts.iter_mut().zip(&self.r) {
            c.r = r;
            c.status = s;
        }
    }
}

impl Solver {
    pub(super) fn solve<O: Observer>(
        &mut self,
        bed_radius: &[f64],
        obs: &mut O,
    ) -> (u32, f64, bool) {
        self.solve_capped(bed_radius, self.params.max_sweeps, obs)
    }

    /// Gauss–Seidel from the current impulses, at most `cap` sweeps.
    pub(super) fn solve_capped<O: Observer>(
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

    /// Norm of the body-velocity change over the last sweep (m/s).
    pub(super) fn velocity_change(&self, radius: &[f64]) -> f64 {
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
}
