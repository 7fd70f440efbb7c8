//! The active set of one step: which rows are at a bound, blocking and
//! releasing them, the equality-constrained step between changes, and the
//! impulses written back to the solver.

use super::*;

impl Newton {
    /// Friction coefficient of row 1 (sliding) or 2 (rolling).
    pub(super) fn mu(law: &Law, q: usize) -> f64 {
        if q == 1 { law.mu_s } else { law.mu_r }
    }

    /// Off and pending rows carry no impulse; a bound row `c Rn`.
    pub(super) fn enforce(&mut self) {
        for (r, rows) in self.r.iter_mut().zip(&self.rows) {
            for q in 0..3 {
                match rows[q] {
                    Row::Off | Row::Pending => r[q] = 0.0,
                    Row::Eq => {}
                    Row::Bound(c) => r[q] = c * r[0],
                }
            }
        }
    }

    /// Makes the warm impulses admissible: a friction row past its bound
    /// goes onto it.
    pub(super) fn admissible_start(&mut self, law: &Law) {
        for k in 0..self.rows.len() {
            let rn = self.r[k][0];
            for q in 1..3 {
                let mu = Self::mu(law, q);
                if self.rows[k][q] == Row::Eq
                    && mu.is_finite()
                    && rn > 0.0
                    && self.r[k][q].abs() > mu * rn
                {
                    self.rows[k][q] = Row::Bound(mu.copysign(self.r[k][q]));
                }
            }
        }
        self.enforce();
    }

    /// At the end of a subproblem, the pending friction rows of contacts
    /// that now carry a normal impulse become equations. Returns how many.
    pub(super) fn activate_pending(&mut self) -> u32 {
        let mut n = 0;
        for (k, (rows, r)) in self.rows.iter_mut().zip(&self.r).enumerate() {
            for q in 1..3 {
                if rows[q] == Row::Pending && r[0] > 0.0 {
                    rows[q] = Row::Eq;
                    self.activated[k] = true;
                    n += 1;
                }
            }
        }
        n
    }

    pub(super) fn bound_rows(&self) -> u32 {
        self.rows
            .iter()
            .flatten()
            .filter(|r| matches!(r, Row::Bound(_)))
            .count() as u32
    }

    /// Largest residual of the `Eq` rows, `|u* − U|`.
    pub(super) fn eq_residual(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for ((rows, u), t) in self.rows.iter().zip(&self.u).zip(&self.target) {
            for q in 0..3 {
                if rows[q] == Row::Eq {
                    worst = worst.max((t[q] - u[q]).abs());
                }
            }
        }
        worst
    }

    /// The minimiser on the `Eq` rows: solves `(W_EE + εI + W_EB C) Δ =
    /// u* − U − ε (R − R_prox)` (Woodbury around the factor of `W_EE + εI`;
    /// `C` makes each bound row `c Rn`), then takes it up to the first law
    /// it would break (a normal impulse reaching zero, a friction impulse
    /// reaching `μ Rn`). The full step stays in `self.x`.
    pub(super) fn eqp_step(
        &mut self,
        law: &Law,
        sp: &SolveParams,
        rep: &mut NewtonReport,
    ) -> Result<f64, ()> {
        let eps = self.eps;
        let n = 3 * self.jac.len();
        let mut x = std::mem::take(&mut self.x);
        x.clear();
        x.resize(n, 0.0);
        for k in 0..self.rows.len() {
            let (rows, u, t, r, rp) = (
                self.rows[k],
                self.u[k],
                self.target[k],
                self.r[k],
                self.rprox[k],
            );
            for q in 0..3 {
                if rows[q] == Row::Eq {
                    x[3 * k + q] = t[q] - u[q] - eps * (r[q] - rp[q]);
                }
            }
        }
        if let Err(e) = self.solve(&mut x, sp, rep) {
            self.x = x;
            return Err(e);
        }
        // Ratio test.
        let mut step: f64 = 1.0;
        for k in 0..self.rows.len() {
            let rows = self.rows[k];
            if rows[0] != Row::Eq {
                continue;
            }
            let d = [x[3 * k], x[3 * k + 1], x[3 * k + 2]];
            let r = self.r[k];
            if d[0] < 0.0 && r[0] + d[0] < 0.0 {
                step = step.min((r[0] / -d[0]).max(0.0));
            }
            for q in 1..3 {
                let mu = Self::mu(law, q);
                if rows[q] != Row::Eq || !mu.is_finite() {
                    continue;
                }
                for s in [1.0, -1.0] {
                    // h(α) = μ (Rn + α dn) − s (Rq + α dq) ≥ 0.
                    let h0 = mu * r[0] - s * r[q];
                    let slope = mu * d[0] - s * d[q];
                    if slope < 0.0 && h0 + slope < 0.0 {
                        step = step.min((h0 / -slope).max(0.0));
                    }
                }
            }
        }
        for k in 0..self.rows.len() {
            for q in 0..3 {
                if self.rows[k][q] == Row::Eq {
                    self.r[k][q] += step * x[3 * k + q];
                }
            }
        }
        self.x = x;
        self.enforce();
        Ok(step)
    }

    /// After a partial step: the rows that reached a bound join it (a
    /// normal impulse at zero opens its contact). Returns how many.
    ///
    /// A rolling (or sliding) row released from its bound `c` by the last
    /// iteration and blocked at once (a step of zero) at the same bound
    /// goes onto the opposite bound `−c` instead. At `c` its velocity ran
    /// along its impulse; sticking, its impulse would pass `c` at once: with
    /// the other statuses as they are, neither is a solution, and the
    /// primal rule alone can only alternate between the two (measured: a
    /// 2-cycle to the iteration cap, the commonest way a step failed at
    /// θc = 40°). The velocity that ran along `c` is the one the opposite
    /// bound needs, so `−c` is the status the release would reach if the
    /// iterate could pass through the stick interior. Only the status
    /// changes; the step is still accepted by the exact law residual alone.
    pub(super) fn block(&mut self, law: &Law, step: f64, at_bound: f64) -> u32 {
        let released = self.released.take();
        if step >= 1.0 {
            return 0;
        }
        let mut changes = 0;
        for k in 0..self.rows.len() {
            if self.rows[k][0] != Row::Eq {
                continue;
            }
            let r = self.r[k];
            let d = [self.x[3 * k], self.x[3 * k + 1], self.x[3 * k + 2]];
            if r[0] <= at_bound && d[0] < 0.0 {
                self.rows[k] = [Row::Off; 3];
                self.r[k] = [0.0; 3];
                changes += 1;
                continue;
            }
            for q in 1..3 {
                let mu = Self::mu(law, q);
                if self.rows[k][q] != Row::Eq || !mu.is_finite() {
                    continue;
                }
                for s in [1.0, -1.0] {
                    let h0 = mu * r[0] - s * r[q];
                    let slope = mu * d[0] - s * d[q];
                    if h0 <= at_bound * (1.0 + mu * r[0]) && slope < 0.0 {
                        let c = s * mu;
                        self.rows[k][q] = if step <= 0.0 && released == Some((k, q, c)) {
                            Row::Bound(-c)
                        } else {
                            Row::Bound(c)
                        };
                        changes += 1;
                        break;
                    }
                }
            }
        }
        self.enforce();
        changes
    }

    /// At the minimiser on the current rows: releases every row whose
    /// multiplier has the wrong sign — an open contact that would
    /// interpenetrate (its normal row alone; its friction rows are pending
    /// until it carries a normal impulse), a friction row at its bound whose
    /// velocity runs along its impulse. Returns how many.
    pub(super) fn release(&mut self, eps: f64, flip: f64, single: bool) -> u32 {
        // (contact, row, violation) of the most violated row, for `single`.
        let mut worst: Option<(usize, usize, f64)> = None;
        // The last friction row released from its bound, for `block`.
        let mut from_bound = None;
        let mut changes = 0;
        for k in 0..self.rows.len() {
            let (r, u, t, rp) = (self.r[k], self.u[k], self.target[k], self.rprox[k]);
            if self.rows[k][0] == Row::Off {
                let g = u[0] - t[0] + eps * (r[0] - rp[0]);
                if g < -flip {
                    if single {
                        if worst.is_none_or(|w| -g > w.2) {
                            worst = Some((k, 0, -g));
                        }
                        continue;
                    }
                    self.close(k);
                    changes += 1;
                }
                continue;
            }
            for q in 1..3 {
                if let Row::Bound(c) = self.rows[k][q]
                    && c * u[q] > flip
                {
                    if single {
                        if worst.is_none_or(|w| c * u[q] > w.2) {
                            worst = Some((k, q, c * u[q]));
                        }
                        continue;
                    }
                    self.rows[k][q] = Row::Eq;
                    from_bound = Some((k, q, c));
                    changes += 1;
                }
            }
        }
        if let Some((k, q, _)) = worst {
            if q == 0 {
                self.close(k);
                from_bound = None;
            } else {
                if let Row::Bound(c) = self.rows[k][q] {
                    from_bound = Some((k, q, c));
                }
                self.rows[k][q] = Row::Eq;
            }
            changes = 1;
        }
        self.released = if changes == 1 { from_bound } else { None };
        changes
    }

    /// Closes contact `k`: its normal row an equation, its friction rows
    /// pending until it carries a normal impulse. A contact that closes
    /// again after its friction was activated (with friction it unloads,
    /// without it interpenetrates: no solution has it frictional) closes
    /// frictionless for the rest of the step, as one closing onto two held
    /// bodies does (`Solver::frictions`).
    pub(super) fn close(&mut self, k: usize) {
        if self.activated[k] {
            self.fr[k] = (false, false);
            self.dropped[k] = true;
        }
        let fr = self.fr[k];
        self.rows[k] = [
            Row::Eq,
            if fr.0 { Row::Pending } else { Row::Off },
            if fr.1 { Row::Pending } else { Row::Off },
        ];
    }

    /// Writes the solution back into the solver: physical impulses,
    /// statuses and body velocities. A friction row at its bound whose
    /// velocity is zero (within `still`, g·dt) is as much a stuck row as a
    /// rolling one (both laws hold); it is reported stuck, as the local
    /// solve of Gauss–Seidel reports it, so the next step starts it as an
    /// equation: a bed at rest then carries no bound rows, whose Woodbury
    /// columns each cost a solve with the factor.
    pub(super) fn write_back(&mut self, s: &mut Solver, p: f64, gdt: f64, still: f64) {
        for (r, rows) in self.r.iter_mut().zip(&self.rows) {
            if rows[0] == Row::Off {
                *r = [0.0; 3];
            }
            r[0] = r[0].max(0.0);
        }
        self.velocities(gdt);
        for (k, c) in s.contacts.iter_mut().enumerate() {
            let (r, rows) = (self.r[k], self.rows[k]);
            if self.dropped[k] {
                c.frictional = false;
            }
            c.r = [r[0] * p, r[1] * p, r[2] * p * c.r_roll];
            let u = self.u[k];
            let moving = |q: usize| matches!(rows[q], Row::Bound(_)) && u[q].abs() > still;
            c.status = if rows[0] == Row::Off {
                ContactStatus::Open
            } else if moving(2) {
                ContactStatus::Rolling
            } else if moving(1) || !c.frictional {
                ContactStatus::Sliding
            } else {
                ContactStatus::Stick
            };
        }
        for (i, q) in self.q.iter().enumerate() {
            s.v[i] = glam::DVec2::new(q[0], q[1]);
            s.omega[i] = q[2];
        }
    }
}
