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

mod active_set;
mod lowrank;
mod system;
#[cfg(test)]
mod tests;

use super::block_llt::BlockLlt;
use crate::observe::NewtonIteration;

use super::{Interaction, Snapshot, Solver, StepStats, law::Law};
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
    /// Woodbury: per bound row `(its row, its normal row, c)`, its columns
    /// in the factor's space (`S = Pᵀ L Lᵀ P`): `L⁻¹ P u_j` and
    /// `L⁻¹ P e_{n_j}` (sparse), and the LU of the small capacitance matrix.
    bound: Vec<(usize, usize, f64)>,
    ut: Vec<super::block_llt::SparseVec>,
    vt: Vec<super::block_llt::SparseVec>,
    /// Scratch of `prepare_woodbury` (zero between uses).
    wb_dense: Vec<f64>,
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
            let cap = if round == 0 {
                self.params.newton_first_round
            } else {
                self.params.newton_max_iterations
            };
            let rep = self.newton_solve(cap, |it| obs.cd_newton_iteration(step, it));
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

    /// Solves the step from the warm start, in at most `cap` linear solves:
    /// `vf`, `wf` hold the free
    /// velocities, the contacts their warm impulses. On success the
    /// solver's velocities, impulses and statuses are the solution; on
    /// failure they are left for the fallback to reset.
    pub(super) fn newton_solve<F: FnMut(&NewtonIteration)>(
        &mut self,
        cap: u32,
        mut each: F,
    ) -> NewtonReport {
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
        for it in 1..=cap {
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
fn initial_rows(c: &Interaction, law: &Law, closed: bool, fr: (bool, bool)) -> [Row; 3] {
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
