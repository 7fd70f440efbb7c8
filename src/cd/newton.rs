//! The exact step solver (`cd.solver = "newton"`, the default): an
//! active-set method on the whole Moreau–Jean step problem, with a sparse
//! Cholesky factorization of the regularised Delassus matrix (faer).
//!
//! **The problem** is the one Gauss–Seidel solves (`docs/physics.md`): body
//! velocities `q = qf + M⁻¹ Hᵀ R` and, per contact, the laws between its
//! local velocity `U = H q` and impulse `R = (Rn, Rt, M)`: Signorini on the
//! normal row with target `un*`, no slip (or Coulomb `|Rt| ≤ μs Rn`) and the
//! rolling cone `|M| ≤ μr r Rn`. In 2D every law is polyhedral, so for a
//! *status* of every row the laws are linear: `Off` (no impulse: an open
//! contact, or a friction row a contact does not have in this step), `Eq`
//! (the row's velocity meets its target: `un = un*`, `ut = 0`, `ωr = 0`),
//! `Bound(c)` (the impulse is `c Rn`, `c = ±μ`: rolling or sliding at the
//! bound) or `Pending` (the friction rows of a contact closing across a gap,
//! until it carries a normal impulse).
//!
//! **The linear system** of given statuses: eliminating the velocities
//! leaves `W R = u* − H qf` on the `Eq` rows, `W = H M⁻¹ Hᵀ`. Without sliding
//! a packing is hyperstatic and `W` is singular (self-stresses move no body),
//! so the matrix factorized is `S = W_EE + εI`, positive definite. Bound rows
//! make the system non-symmetric (their impulse follows their contact's
//! `Rn`); that part has the rank of the number of bound rows and is applied
//! by the Sherman–Morrison–Woodbury formula around the Cholesky factor of
//! `S`. Rows not `Eq` stay in the pattern as identity rows, so the symbolic
//! analysis (AMD ordering, elimination tree) depends on the contact list
//! only. A factor is kept across iterations and steps: a system that
//! differs from the factor's in a few rows (statuses changed, bodies moved,
//! contacts new or gone) is solved by the factor and an exact low-rank
//! correction (`lowrank.rs`), and factorized anew only past
//! `CdParams::newton_dirty_max` such rows.
//!
//! **The iteration**, each loop exact at its limit:
//! - *proximal point*: the subproblem carries `ε (R − R_prox)`; when it is
//!   solved, `R_prox` moves to its solution and it is solved again, which
//!   converges to the exact solution nearest the warm start along the
//!   self-stresses;
//! - *primal active set*: from an admissible iterate, the step to the
//!   equality solution of the current statuses is taken only up to the first
//!   law it would break (a normal impulse reaching zero, a friction impulse
//!   reaching `μ Rn`: the ratio test), and that row joins its bound; at the
//!   equality solution every row whose multiplier has the wrong sign is
//!   released (a contact that would interpenetrate closes, its normal row
//!   first; a friction row at its bound whose velocity runs along its
//!   impulse becomes an equation); pending rows of loaded contacts become
//!   equations.
//!
//! A step is solved when no status changes, the proximal term has vanished
//! and the exact law residual ([`Solver::law_residual`], the change a local
//! solve would still make) is at most `CdParams::law_tolerance`. With bound
//! rows the laws are not associated and the active set can cycle; the caller
//! (`Solver::step`) then lets Gauss–Seidel sweeps correct the statuses and
//! tries again, and falls back to a full Gauss–Seidel solve, counted.
//! Before any of this, a step whose warm start already satisfies every law
//! is accepted as it is (exact quiescence).

mod lowrank;

use super::block_llt::BlockLlt;
use crate::observe::NewtonIteration;

use super::{Contact, Snapshot, Solver, StepStats, law::Law};
use crate::observe::ContactStatus;
use crate::observe::Observer;
use crate::observe::clock::stage_seconds;
use crate::world::bed::Other;

/// Status of one row of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Row {
    Off,
    Eq,
    /// At the bound: the row's impulse is `c · Rn` (`c = ±μ`).
    Bound(f64),
    /// A friction row of a contact closed in this subproblem: no impulse
    /// until the bound update has the contact's first normal impulse.
    Pending,
}

/// A contact's Jacobian rows (normal, tangential, rolling × r) on one body,
/// columns (vx, vy, ω).
type Jac = [[f64; 3]; 3];

/// Outcome of a Newton solve of one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct NewtonReport {
    pub converged: bool,
    pub iterations: u32,
    pub factorizations: u32,
    /// Solves with a factor made for other statuses or geometry, one per
    /// right-hand side (`lowrank.rs`: its columns, the iterate's solve and
    /// its refinement).
    pub factor_solves: u32,
    /// Linear solves, with a corrected factor or a new one.
    pub solves: u32,
    /// Whether the symbolic analysis was redone (the contact list changed).
    pub symbolic: bool,
}

/// Workspace of the Newton solver, kept across steps (the symbolic analysis
/// and every buffer).
#[derive(Default)]
pub(super) struct Newton {
    /// Contact keys the symbolic analysis was made for.
    keys: Vec<u64>,
    /// The factor of `S` (a block per contact); its `blocks` are those of
    /// `W`.
    llt: BlockLlt,
    /// Per contact: its moving bodies (or `NONE`) and Jacobian on each.
    jac: Vec<[(usize, Jac); 2]>,
    /// Per contact: whether it has a tangential and a rolling row.
    fr: Vec<(bool, bool)>,
    /// Per contact: its pending friction was activated in this solve, and
    /// its friction was dropped for the step (see `release`).
    activated: Vec<bool>,
    dropped: Vec<bool>,
    /// Per body: velocity change per unit scaled impulse (translation, rotation).
    pm: Vec<[f64; 2]>,
    /// Contacts of each body (CSR).
    body_start: Vec<usize>,
    body_list: Vec<u32>,
    rows: Vec<[Row; 3]>,
    /// Scaled impulses (in m g dt; the rolling row M / r), the proximal
    /// centre, the frozen bounds of the friction rows, local velocities (in
    /// g dt; the rolling row ωr · r) and the targets of the rows.
    r: Vec<[f64; 3]>,
    rprox: Vec<[f64; 3]>,
    u: Vec<[f64; 3]>,
    target: Vec<[f64; 3]>,
    /// Body velocities (vx, vy, ω) of the current impulses, and free ones.
    q: Vec<[f64; 3]>,
    qf: Vec<[f64; 3]>,
    x: Vec<f64>,
    /// Woodbury: per bound row `(its row, its normal row, c)`, the columns
    /// `S⁻¹ u_j`, and the LU of the small capacitance matrix.
    bound: Vec<(usize, usize, f64)>,
    z: Vec<f64>,
    cap: Option<faer::linalg::solvers::PartialPivLu<f64>>,
    /// The statuses the factor (and its Woodbury columns) were made for,
    /// and whether there is one for the current symbolic analysis.
    fact_rows: Vec<[Row; 3]>,
    has_factor: bool,
    /// Keys of the current contacts, and whether they are the factor's
    /// (`keys`).
    cur_keys: Vec<u64>,
    same_keys: bool,
    /// Scratch: the residual of the refinement.
    resid: Vec<f64>,
    /// The one friction row the last release moved off its bound `c`:
    /// `(contact, row, c)` (see `block`).
    released: Option<(usize, usize, f64)>,
    /// The factor's Jacobians and body lists (for its operator `A0`), and
    /// the low-rank correction to the current system.
    fact_jac: Vec<[(usize, Jac); 2]>,
    fact_body_start: Vec<usize>,
    fact_body_list: Vec<u32>,
    lr: lowrank::LowRank,
    /// `ε` and `g dt` of the system.
    eps: f64,
    gdt: f64,
    /// Scratch: per body velocity change (the operator), right-hand side.
    dq: Vec<[f64; 3]>,
    rhs: Vec<f64>,
}

const NONE: usize = usize::MAX;

impl Solver {
    /// The exact quiescence check (one residual pass, no iteration):
    /// whether every contact law already holds for the warm-started
    /// impulses, and the law residual it measured (m/s).
    pub(super) fn quiescence(&self) -> (bool, f64) {
        let residual = self.law_residual();
        let tol = self.params.law_tolerance * self.params.gravity * self.params.dt;
        (residual <= tol, residual)
    }

    /// One step by the Newton solver: Newton, then up to
    /// `CdParams::newton_gs_rounds` rounds of Gauss–Seidel sweeps and Newton again,
    /// then the counted fallback to a full Gauss–Seidel solve from the warm
    /// start. Fills the Newton counters of `out`; returns what
    /// [`Solver::solve`] returns for the solve that ended the step.
    pub(super) fn newton_step<O: Observer>(
        &mut self,
        radius: &[f64],
        obs: &mut O,
        out: &mut StepStats,
    ) -> (u32, f64, bool) {
        let mut warm = Snapshot::default();
        warm.take(0.0, &self.v, &self.omega, &self.contacts);
        let t0 = stage_seconds();
        if self.params.split {
            let solved = self.split_solve(radius, obs, out, &warm, false);
            let st = &mut out.stage;
            st.split_other += (stage_seconds() - t0) - st.split_moving - st.split_bed;
            if solved {
                return (0, 0.0, true);
            }
            out.split_failed = true;
            warm.restore(&mut self.v, &mut self.omega, &mut self.contacts);
        }
        let t1 = stage_seconds();
        let solved = self.newton_whole(radius, obs, out, &warm);
        out.stage.whole_step += stage_seconds() - t1;
        solved
    }

    /// The whole-step solve of [`Solver::newton_step`]: Newton, its
    /// Gauss–Seidel rounds, then the fallback.
    fn newton_whole<O: Observer>(
        &mut self,
        radius: &[f64],
        obs: &mut O,
        out: &mut StepStats,
        warm: &Snapshot,
    ) -> (u32, f64, bool) {
        let step = self.step_index + 1;
        let mut converged = false;
        for round in 0..=self.params.newton_gs_rounds {
            if round > 0 {
                // Globalisation: where the active set cycles (a
                // disk landing on one that rolls at its bound), a
                // few Gauss–Seidel sweeps, whose local solves are
                // exact per contact, correct the statuses; Newton
                // starts again from there.
                let (sw, _, _) = self.solve_capped(radius, self.params.newton_gs_sweeps, obs);
                out.sweeps += sw;
                out.visits += self.visits;
                out.cg_solves += self.cg.0;
                out.cg_iterations += self.cg.1;
            }
            let rep = self.newton_solve(|it| obs.cd_newton_iteration(step, it));
            out.newton_iterations += rep.iterations;
            out.factorizations += rep.factorizations;
            out.factor_solves += rep.factor_solves;
            out.symbolic |= rep.symbolic;
            if rep.converged {
                converged = true;
                break;
            }
            if rep.solves == 0 {
                break;
            }
        }
        if converged {
            self.visits = 0;
            self.cg = (0, 0);
            (0, 0.0, true)
        } else if !self.params.newton_gs_fallback {
            // The split's moving part: the whole step is solved instead.
            (0, 0.0, false)
        } else {
            self.gs_fallback(radius, obs, out, warm)
        }
    }

    /// The counted fallback: Gauss–Seidel with its CG steps from the warm
    /// start, on the moving part with the bed held at rest if the bed can
    /// carry it (its Newton solver tries first, unless it already failed on
    /// the same moving part in this step), else on the whole step. Either
    /// way the step counts as converged only if its laws hold to the law
    /// tolerance, the Newton solver's own test (not Gauss–Seidel's stopping
    /// rule).
    pub(super) fn gs_fallback<O: Observer>(
        &mut self,
        radius: &[f64],
        obs: &mut O,
        out: &mut StepStats,
        warm: &Snapshot,
    ) -> (u32, f64, bool) {
        out.fallback = true;
        warm.restore(&mut self.v, &mut self.omega, &mut self.contacts);
        let tol = self.params.law_tolerance * self.params.gravity * self.params.dt;
        let (sweeps, residual) =
            if self.params.split && self.split_solve(radius, obs, out, warm, true) {
                (0, 0.0)
            } else {
                warm.restore(&mut self.v, &mut self.omega, &mut self.contacts);
                let (sweeps, residual, _) = self.solve(radius, obs);
                (sweeps, residual)
            };
        let law_residual = self.law_residual();
        self.known_law_residual = Some(law_residual);
        (sweeps, residual, law_residual <= tol)
    }

    /// Solves the step from the warm start: `vf`, `wf` hold the free
    /// velocities, the contacts their warm impulses. On success the
    /// solver's velocities, impulses and statuses are the solution; on
    /// failure they are left for the fallback to reset.
    pub(super) fn newton_solve<F: FnMut(&NewtonIteration)>(&mut self, mut each: F) -> NewtonReport {
        let mut rep = NewtonReport::default();
        let gdt = self.params.gravity * self.params.dt;
        let p = self.params.impulse_scale;
        let law = self.params.law;
        let mut nw = std::mem::take(&mut self.newton);
        let lin_tol = self.params.newton_linear_share * self.params.law_tolerance;
        let eps = self.params.regularization;
        nw.eps = eps;
        nw.gdt = gdt;
        nw.setup(self, p);
        nw.map_to_factor();
        if nw.has_factor {
            nw.lr_map();
        }
        let solve = SolveParams {
            dirty_max: self.params.newton_dirty_max as usize,
            tol: 0.1 * lin_tol,
        };
        nw.admissible_start(&law);
        nw.rprox.clone_from(&nw.r);
        nw.velocities(gdt);
        let mut settled = false;
        let mut stalled = false;
        nw.released = None;
        for it in 1..=self.params.newton_max_iterations {
            rep.iterations = it;
            let Ok(step) = nw.eqp_step(&law, &solve, &mut rep) else {
                break;
            };
            nw.velocities(gdt);
            let mut changes = nw.block(&law, step, self.params.newton_at_bound);
            let blocked_at_once = changes > 0 && step <= 0.0;
            // A row released at a minimiser still biased by the proximal
            // term (residual above `lin_tol`) may be blocked again at once
            // (a wrong sign of 1e-9 on a rolling row: measured, a 2-cycle
            // for 40 iterations); after such a block, the proximal centre
            // moves before anything is released again.
            let biased = nw.eq_residual() > lin_tol;
            if changes == 0 && !(stalled && biased) {
                // All wrong-sign rows at once while that converges; one at a
                // time (the most violated) once it may be cycling: the
                // classical primal active-set rule.
                changes = nw.release(
                    eps,
                    self.params.newton_flip,
                    it > self.params.newton_single_release_after,
                );
            }
            if !biased {
                stalled = false;
            }
            stalled |= blocked_at_once;
            let mut view = NewtonIteration {
                iteration: it,
                status_changes: changes,
                residual: nw.eq_residual(),
                step_length: step,
                bound_rows: nw.bound_rows(),
                outer: false,
            };
            if changes == 0 {
                changes = nw.activate_pending();
                view.status_changes = changes;
            }
            if changes > 0 {
                nw.velocities(gdt);
                each(&view);
                continue;
            }
            // The subproblem is solved; so is the step once the proximal
            // term has vanished. Else move the proximal centre.
            if view.residual <= lin_tol {
                each(&view);
                settled = true;
                break;
            }
            view.outer = true;
            each(&view);
            nw.rprox.clone_from(&nw.r);
        }
        // The iterate is admissible even when unsettled: write it back, for
        // the Gauss–Seidel round that follows or for the caller's check.
        if rep.solves > 0 {
            nw.write_back(self, p, gdt, lin_tol);
            rep.converged = settled && self.law_residual() <= self.params.law_tolerance * gdt;
        }
        self.newton = nw;
        rep
    }
}

/// Statuses of a contact's rows at the start of a step: open, or closed
/// with its friction rows as last step left them (stick for a new contact).
fn initial_rows(c: &Contact, law: &Law, closed: bool, fr: (bool, bool)) -> [Row; 3] {
    if !closed {
        return [Row::Off; 3];
    }
    if c.r[0] <= 0.0 && !c.closed {
        // Predicted to close across a gap: its friction follows once it
        // carries load. (A touching contact, as in a packing placed by
        // hand or by CA, sticks from the start.)
        return [
            Row::Eq,
            if fr.0 { Row::Pending } else { Row::Off },
            if fr.1 { Row::Pending } else { Row::Off },
        ];
    }
    let t = if !fr.0 {
        Row::Off
    } else if c.status == ContactStatus::Sliding && law.mu_s.is_finite() && c.r[1] != 0.0 {
        Row::Bound(law.mu_s.copysign(c.r[1]))
    } else {
        Row::Eq
    };
    let r = if !fr.1 {
        Row::Off
    } else if c.status == ContactStatus::Rolling && law.mu_r.is_finite() && c.r[2] != 0.0 {
        Row::Bound(law.mu_r.copysign(c.r[2]))
    } else {
        Row::Eq
    };
    [Row::Eq, t, r]
}

/// `Jᵀ r`: the generalised impulse (x, y, torque) of row impulses `r`.
#[inline]
fn spread(j: &Jac, r: [f64; 3]) -> [f64; 3] {
    [
        j[0][0] * r[0] + j[1][0] * r[1] + j[2][0] * r[2],
        j[0][1] * r[0] + j[1][1] * r[1] + j[2][1] * r[2],
        j[0][2] * r[0] + j[1][2] * r[1] + j[2][2] * r[2],
    ]
}

/// `J q`: the row velocities of a body velocity `q`.
#[inline]
fn gather(j: &Jac, q: [f64; 3]) -> [f64; 3] {
    [
        j[0][0] * q[0] + j[0][1] * q[1] + j[0][2] * q[2],
        j[1][0] * q[0] + j[1][1] * q[1] + j[1][2] * q[2],
        j[2][0] * q[0] + j[2][1] * q[1] + j[2][2] * q[2],
    ]
}

/// What a linear solve of a Newton iteration needs to know.
struct SolveParams {
    /// Rows a system may differ from its factor's in before it is
    /// factorized anew (`CdParams::newton_dirty_max`).
    dirty_max: usize,
    /// Largest residual of a solve, scaled units (g·dt).
    tol: f64,
}

impl Newton {
    /// `y ← A x`, the linear system of the current statuses: on the `Eq`
    /// rows `W + εI` applied to the impulses the unknowns make (a bound row
    /// `c` times its normal row's), the identity on the other rows.
    fn apply(&mut self, x: &[f64], y: &mut [f64]) {
        let mut dq = std::mem::take(&mut self.dq);
        dq.clear();
        dq.resize(self.pm.len(), [0.0; 3]);
        self.push_impulses(&mut dq, |k| {
            [0, 1, 2].map(|q| match self.rows[k][q] {
                Row::Eq => x[3 * k + q],
                Row::Bound(c) => c * x[3 * k],
                Row::Off | Row::Pending => 0.0,
            })
        });
        for k in 0..self.jac.len() {
            let acc = self.row_velocity(k, &dq);
            for p in 0..3 {
                let idx = 3 * k + p;
                y[idx] = if self.rows[k][p] == Row::Eq {
                    acc[p] / self.gdt + self.eps * x[idx]
                } else {
                    x[idx]
                };
            }
        }
        self.dq = dq;
    }

    /// `x ← A0⁻¹ x`, `A0` the system of the factor, in its own row order:
    /// the factor, then the Woodbury correction of its bound rows.
    fn precondition_factor(&mut self, x: &mut [f64]) {
        self.precondition_factor_columns(x, 1);
    }

    /// Per-step state: Jacobians, body lists, free velocities, targets, the
    /// warm impulses and the initial statuses.
    fn setup(&mut self, s: &Solver, p: f64) {
        let gdt = s.params.gravity * s.params.dt;
        let law = s.params.law;
        let nb = s.v.len();
        self.pm.clear();
        self.pm
            .extend((0..nb).map(|i| [p * s.inv_m[i], p * s.inv_i[i]]));
        self.qf.clear();
        self.qf
            .extend((0..nb).map(|i| [s.vf[i].x, s.vf[i].y, s.wf[i]]));
        self.jac.clear();
        self.fr.clear();
        self.activated.clear();
        self.activated.resize(s.contacts.len(), false);
        self.dropped.clear();
        self.dropped.resize(s.contacts.len(), false);
        self.rows.clear();
        self.r.clear();
        self.target.clear();
        self.cur_keys.clear();
        self.cur_keys.extend(s.contacts.iter().map(|c| c.key));
        let mut count = vec![0usize; nb];
        for c in &s.contacts {
            let a = c.a as usize;
            let rr = c.r_roll;
            let ja = [[c.n.x, c.n.y, 0.0], [c.t.x, c.t.y, c.ra], [0.0, 0.0, rr]];
            // A fixed `a` (a held body in the split's moving part) has no
            // side: its Jacobian is absent, not multiplied by zero, so the
            // factor's record of Jacobians tells its system apart.
            let mut sides = [(NONE, ja), (NONE, [[0.0; 3]; 3])];
            if s.inv_m[a] > 0.0 {
                sides[0].0 = a;
                count[a] += 1;
            }
            if let Other::Body(j) = c.b
                && s.inv_m[j] > 0.0
            {
                let jb = [
                    [-c.n.x, -c.n.y, 0.0],
                    [-c.t.x, -c.t.y, c.rb],
                    [0.0, 0.0, -rr],
                ];
                sides[1] = (j, jb);
                count[j] += 1;
            }
            self.jac.push(sides);
            let fr = (
                c.frictional && law.mu_s > 0.0,
                c.frictional && law.has_rolling_row(),
            );
            self.fr.push(fr);
            let un = s.local_velocity(c)[0];
            // Closed: loaded last step, touching, or closing within the step.
            let closed = c.r[0] > 0.0 || c.closed || c.gap + s.params.dt * un < 0.0;
            self.rows.push(initial_rows(c, &law, closed, fr));
            self.r.push(if closed {
                [c.r[0] / p, c.r[1] / p, c.r[2] / (p * rr)]
            } else {
                [0.0; 3]
            });
            self.target.push([c.un_min / gdt, 0.0, 0.0]);
        }
        self.u.clear();
        self.u.resize(s.contacts.len(), [0.0; 3]);
        self.body_start.clear();
        self.body_start.push(0);
        let mut acc = 0;
        for &n in &count {
            acc += n;
            self.body_start.push(acc);
        }
        self.body_list.clear();
        self.body_list.resize(acc, 0);
        let mut fill = self.body_start.clone();
        for (k, sides) in self.jac.iter().enumerate() {
            for &(i, _) in sides {
                if i != NONE {
                    self.body_list[fill[i]] = k as u32;
                    fill[i] += 1;
                }
            }
        }
    }

    /// Whether the current contacts are the factor's (`same_keys`); how
    /// they map onto its rows otherwise is `lr_map`'s.
    fn map_to_factor(&mut self) {
        self.same_keys = self.llt.analysed() && self.keys == self.cur_keys;
    }

    /// The pattern of the lower triangle of `W` (3 rows per contact; a block
    /// for every pair of contacts that share a moving body) and its symbolic
    /// Cholesky analysis with an AMD ordering.
    fn analyse(&mut self) -> Result<(), ()> {
        let nc = self.cur_keys.len();
        let mut pairs: Vec<(u32, u32)> = (0..nc as u32).map(|k| (k, k)).collect();
        for i in 0..self.body_start.len() - 1 {
            let list = &self.body_list[self.body_start[i]..self.body_start[i + 1]];
            for (x, &k) in list.iter().enumerate() {
                for &l in &list[..x] {
                    pairs.push((k.max(l), k.min(l)));
                }
            }
        }
        self.llt.analyse(nc, &mut pairs)?;
        self.has_factor = false;
        self.keys.clone_from(&self.cur_keys);
        self.same_keys = true;
        Ok(())
    }

    /// Body velocities of the current impulses, `q = qf + M⁻¹ Hᵀ R`, and
    /// the scaled local velocities `U = H q / (g dt)`.
    fn velocities(&mut self, gdt: f64) {
        let mut q = std::mem::take(&mut self.q);
        q.clone_from(&self.qf);
        self.push_impulses(&mut q, |k| self.r[k]);
        for k in 0..self.jac.len() {
            let acc = self.row_velocity(k, &q);
            self.u[k] = [acc[0] / gdt, acc[1] / gdt, acc[2] / gdt];
        }
        self.q = q;
    }

    /// `q += M⁻¹ Hᵀ R` for the impulses `imp(k)` of the contacts: the one
    /// place impulses reach the bodies.
    fn push_impulses(&self, q: &mut [[f64; 3]], imp: impl Fn(usize) -> [f64; 3]) {
        for (k, sides) in self.jac.iter().enumerate() {
            let r = imp(k);
            for (i, j) in sides {
                if *i != NONE {
                    let g = spread(j, r);
                    let pm = self.pm[*i];
                    let qi = &mut q[*i];
                    qi[0] += g[0] * pm[0];
                    qi[1] += g[1] * pm[0];
                    qi[2] += g[2] * pm[1];
                }
            }
        }
    }

    /// `H q` on contact `k`'s rows: the one place body velocities reach a
    /// contact.
    fn row_velocity(&self, k: usize, q: &[[f64; 3]]) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for (i, j) in &self.jac[k] {
            if *i != NONE {
                let v = gather(j, q[*i]);
                for p in 0..3 {
                    acc[p] += v[p];
                }
            }
        }
        acc
    }

    /// Numeric Cholesky factorization of `S`: `W + εI` on the `Eq` rows,
    /// identity on the others.
    fn factor(&mut self, eps: f64, gdt: f64) -> Result<(), ()> {
        let is_eq = |rows: &[[Row; 3]], k: usize, p: usize| rows[k][p] == Row::Eq;
        for &(k, l, pos) in &self.llt.blocks {
            let (k, l) = (k as usize, l as usize);
            let mut b = [[0.0; 3]; 3];
            for (i, jk) in &self.jac[k] {
                if *i == NONE {
                    continue;
                }
                for (i2, jl) in &self.jac[l] {
                    if i2 != i {
                        continue;
                    }
                    let pm = self.pm[*i];
                    let m = [pm[0] / gdt, pm[0] / gdt, pm[1] / gdt];
                    for p in 0..3 {
                        for q in 0..3 {
                            b[p][q] += jk[p][0] * m[0] * jl[q][0]
                                + jk[p][1] * m[1] * jl[q][1]
                                + jk[p][2] * m[2] * jl[q][2];
                        }
                    }
                }
            }
            for q in 0..3 {
                let p0 = if k == l { q } else { 0 };
                for p in p0..3 {
                    let idx = pos[q] + (p - p0);
                    let active = is_eq(&self.rows, k, p) && is_eq(&self.rows, l, q);
                    self.llt.values[idx] = if k == l && p == q {
                        if active { b[p][q] + eps } else { 1.0 }
                    } else if active {
                        b[p][q]
                    } else {
                        0.0
                    };
                }
            }
        }
        self.llt.factor()
    }

    /// `Z ← S⁻¹ Z` for the `k` columns of `z` (column-major, `n` rows).
    fn solve_s_columns(&mut self, z: &mut [f64], k: usize) {
        self.llt.solve_columns(z, k);
    }

    /// `P⁻¹` (the factor, then its bound rows' Woodbury correction) on the
    /// `k` columns of `z`, column-major, in the factor's row order.
    fn precondition_factor_columns(&mut self, z: &mut [f64], k: usize) {
        let n = z.len() / k.max(1);
        self.solve_s_columns(z, k);
        if let Some(cap) = &self.cap {
            let nb = self.bound.len();
            let rhs = faer::Mat::<f64>::from_fn(nb, k, |a, c| z[c * n + self.bound[a].1]);
            let alpha = faer::linalg::solvers::Solve::solve(cap, &rhs);
            for c in 0..k {
                let col = &mut z[c * n..(c + 1) * n];
                for j in 0..nb {
                    let aj = alpha[(j, c)];
                    if aj != 0.0 {
                        for (xi, zi) in col.iter_mut().zip(&self.z[j * n..(j + 1) * n]) {
                            *xi -= zi * aj;
                        }
                    }
                }
            }
        }
    }

    /// Friction coefficient of row 1 (sliding) or 2 (rolling).
    fn mu(law: &Law, q: usize) -> f64 {
        if q == 1 { law.mu_s } else { law.mu_r }
    }

    /// Off and pending rows carry no impulse; a bound row `c Rn`.
    fn enforce(&mut self) {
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
    fn admissible_start(&mut self, law: &Law) {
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
    fn activate_pending(&mut self) -> u32 {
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

    fn bound_rows(&self) -> u32 {
        self.rows
            .iter()
            .flatten()
            .filter(|r| matches!(r, Row::Bound(_)))
            .count() as u32
    }

    /// Largest residual of the `Eq` rows, `|u* − U|`.
    fn eq_residual(&self) -> f64 {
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

    /// Woodbury columns of the bound rows: `u_j = c_j W e_b` on the `Eq`
    /// rows, `Z = S⁻¹ U`, and the LU of `I + Vᵀ Z` (`V` picks each bound
    /// row's normal row). Returns the number of bound rows.
    fn prepare_woodbury(&mut self, gdt: f64) -> usize {
        self.bound.clear();
        for (k, rows) in self.rows.iter().enumerate() {
            for q in 1..3 {
                if let Row::Bound(c) = rows[q] {
                    self.bound.push((3 * k + q, 3 * k, c));
                }
            }
        }
        let nb = self.bound.len();
        self.cap = None;
        if nb == 0 {
            return 0;
        }
        let n = 3 * self.jac.len();
        let mut z = std::mem::take(&mut self.z);
        z.clear();
        z.resize(nb * n, 0.0);
        for j in 0..nb {
            let (row, _, c) = self.bound[j];
            let (k, q) = (row / 3, row % 3);
            let col = &mut z[j * n..(j + 1) * n];
            for (i, jk) in &self.jac[k] {
                if *i == NONE {
                    continue;
                }
                let pm = self.pm[*i];
                // Velocity change of body i per unit impulse on row (k, q).
                let dq = [jk[q][0] * pm[0], jk[q][1] * pm[0], jk[q][2] * pm[1]];
                for &l in &self.body_list[self.body_start[*i]..self.body_start[*i + 1]] {
                    let l = l as usize;
                    let jl = self.jac[l].iter().find(|s| s.0 == *i).expect("listed").1;
                    let du = gather(&jl, dq);
                    for p in 0..3 {
                        if self.rows[l][p] == Row::Eq {
                            col[3 * l + p] += c * du[p] / gdt;
                        }
                    }
                }
            }
        }
        // All columns in one multi-right-hand-side solve: one pass over the
        // factor instead of one per bound row.
        self.solve_s_columns(&mut z, nb);
        let cap = faer::Mat::<f64>::from_fn(nb, nb, |a, b| {
            let na = self.bound[a].1;
            (if a == b { 1.0 } else { 0.0 }) + z[b * n + na]
        });
        self.cap = Some(cap.partial_piv_lu());
        self.z = z;
        nb
    }

    /// The minimiser on the `Eq` rows: solves `(W_EE + εI + W_EB C) Δ =
    /// u* − U − ε (R − R_prox)` (Woodbury around the factor of `W_EE + εI`;
    /// `C` makes each bound row `c Rn`), then takes it up to the first law
    /// it would break (a normal impulse reaching zero, a friction impulse
    /// reaching `μ Rn`). The full step stays in `self.x`.
    fn eqp_step(&mut self, law: &Law, sp: &SolveParams, rep: &mut NewtonReport) -> Result<f64, ()> {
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

    /// `x ← A⁻¹ x` for the current statuses: with the factor and the
    /// low-rank correction of the rows where the system differs from the
    /// factor's (`lowrank.rs`) while there are at most `dirty_max` of them
    /// and the refined solve reaches `tol`; else with a new factor.
    fn solve(&mut self, x: &mut [f64], sp: &SolveParams, rep: &mut NewtonReport) -> Result<(), ()> {
        rep.solves += 1;
        if self.has_factor && self.lr_mark(sp.dirty_max) {
            let before = self.lr.solves;
            let done = self.lr_refined(x, sp.tol);
            rep.factor_solves += self.lr.solves - before;
            if done? {
                return Ok(());
            }
        }
        // Until the new factor exists, the old one is gone.
        self.has_factor = false;
        if !self.same_keys {
            self.analyse()?;
            rep.symbolic = true;
        }
        self.factor(self.eps, self.gdt)?;
        self.prepare_woodbury(self.gdt);
        rep.factorizations += 1;
        self.fact_rows.clone_from(&self.rows);
        self.fact_jac.clone_from(&self.jac);
        self.fact_body_start.clone_from(&self.body_start);
        self.fact_body_list.clone_from(&self.body_list);
        self.has_factor = true;
        self.lr = lowrank::LowRank::default();
        self.lr_map();
        self.lr_solve(x)
    }

    /// `x ← A⁻¹ x` by the corrected factor with iterative refinement (the
    /// Woodbury formula loses digits around a nearly singular factor):
    /// corrections `x += A⁻¹ (b − A x)` until the residual is at most
    /// `tol` (or 1e-12 of `b`), checked after each of the first three (the
    /// numbers in docs/bench/solvers.* were made with this loop, which also
    /// computes a fourth correction it does not check). Returns `false`,
    /// with `x` restored to `b`, if it did not get there (factorize).
    fn lr_refined(&mut self, x: &mut [f64], tol: f64) -> Result<bool, ()> {
        let mut b = std::mem::take(&mut self.rhs);
        b.clear();
        b.extend_from_slice(x);
        let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = tol.max(1e-12 * bn);
        self.lr_solve(x)?;
        let mut r = std::mem::take(&mut self.resid);
        r.resize(x.len(), 0.0);
        let mut ok = false;
        for _ in 0..4 {
            self.apply(x, &mut r);
            let mut worst: f64 = 0.0;
            for (ri, bi) in r.iter_mut().zip(&b) {
                *ri = bi - *ri;
                // NaN is never within the tolerance (`f64::max` drops it).
                worst = if ri.is_nan() {
                    f64::INFINITY
                } else {
                    worst.max(ri.abs())
                };
            }
            if worst <= tol {
                ok = true;
                break;
            }
            self.lr_solve(&mut r)?;
            for (xi, ri) in x.iter_mut().zip(&r) {
                *xi += ri;
            }
        }
        if !ok {
            x.copy_from_slice(&b);
        }
        self.resid = r;
        self.rhs = b;
        Ok(ok)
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
    fn block(&mut self, law: &Law, step: f64, at_bound: f64) -> u32 {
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
    fn release(&mut self, eps: f64, flip: f64, single: bool) -> u32 {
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
                if let Row::Bound(c) = self.rows[k][q] {
                    if c * u[q] > flip {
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
    fn close(&mut self, k: usize) {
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
    fn write_back(&mut self, s: &mut Solver, p: f64, gdt: f64, still: f64) {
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
