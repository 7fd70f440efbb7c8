//! The split at the bed at rest (`cd.split`, with the Newton solver): a step
//! solved on its moving part, with the resting bed held fixed, and the bed's
//! impulses corrected to carry what the moving part puts on it.
//!
//! In a deposition most solved steps move a few disks (one landing, one
//! rolling) on a bed that stays at rest, yet the whole-step Newton solver
//! works on every contact of the bed. A step has a solution in which the
//! resting bed `B` keeps velocity zero exactly when
//! 1. the moving part `S` (the bodies not in `B`), solved with the bodies of
//!    `B` fixed, has a solution — a small step problem of the same laws,
//!    solved by the same Newton solver (`child`), and
//! 2. the bed can carry it: there are admissible impulses on its loaded
//!    contacts that balance, body by body, its weight and the impulses of
//!    `S` on it. Starting from last step's impulses, the least-norm
//!    correction that restores the balance is `ΔR = G y`, `K y = f`, with
//!    `G` the Jacobian of the bed's contact rows (scaled units), `K = Gᵀ G`
//!    and `f` the imbalance (`bed.rs`): conjugate gradients preconditioned
//!    by a sparse Cholesky factor of `K`, made anew only when the bed's
//!    bodies change or the iteration does not converge with the old one. An
//!    active set keeps it admissible: a contact left in tension is dropped,
//!    a rolling row pushed past its bound is *tied* to it (its torque
//!    follows its normal impulse, `M = c Rn`), and the correction is made
//!    again. Where the bed still cannot be balanced, the bodies of the
//!    contacts last dropped or tied join `S`, and the split is tried again.
//!
//! The assembled velocities and impulses are accepted only if the exact law
//! residual of the whole step ([`Solver::law_residual`]) is within
//! `CdParams::law_tolerance`, the acceptance test of the Newton solver;
//! where a contact fails it, its bed bodies join `S` for another attempt;
//! otherwise the step is solved whole from the warm start (counted,
//! `StepStats::split_failed`). The split is a shortcut to a solution of the
//! same step problem, never an approximation of it. Which solution: with a
//! hyperstatic bed the impulses are not unique; the moving part's are the
//! child's (nearest its warm start), the bed's are last step's plus the
//! least-norm correction.
//!
//! `B` is a guess, and only speed depends on it: the bodies whose speed at
//! the end of the last step was at most the law tolerance (`resting`) and
//! that are held, through loaded contacts between such bodies, by the fixed
//! substrate or the floor (one such contact holds a disk if its rolling row
//! is below its bound, two otherwise).

mod bed;

use super::contact::Interaction;
use super::law::Delassus;
use super::{Snapshot, Solver, StepStats};
use crate::observe::Observer;
use crate::observe::clock::stage_seconds;
use crate::world::bed::Other;
use bed::BedFactor;

const NONE: usize = usize::MAX;

/// Attempts of the split in one step, each with the bed bodies the last
/// could not keep at rest moved to the moving part.
const SPLIT_ATTEMPTS: usize = 4;

/// Workspace of the split, kept across steps.
#[derive(Default)]
pub(super) struct Split {
    /// Per body: at rest at the end of the last step.
    resting: Vec<bool>,
    /// Whether this is the fallback of a step neither the split nor the
    /// whole-step Newton solver solved: the moving part's Newton solver
    /// falls back to Gauss–Seidel, and the result is kept even if inexact.
    fallback: bool,
    /// The attempt of this step whose moving part the Newton solver did
    /// not solve (the fallback goes to Gauss–Seidel there at once).
    newton_failed_at: Option<usize>,
    /// Per body: moved to the moving part by an earlier attempt of this
    /// step (see `split_solve`).
    demoted: Vec<bool>,
    /// Per body: in the held bed of this step (fixed bodies always).
    held: Vec<bool>,
    count: Vec<u32>,
    queue: Vec<u32>,
    /// Contacts of each body (CSR), loaded ones only.
    start: Vec<usize>,
    list: Vec<u32>,
    /// The moving part as a solver of its own, and the index in `contacts`
    /// of each of its contacts.
    child: Option<Box<Solver>>,
    child_of: Vec<u32>,
    /// Their `frictional` flags before the child's solve (restored if the
    /// split fails: the whole step starts from the same problem).
    frictional: Vec<bool>,
    bed: BedFactor,
}

impl Split {
    /// Records which bodies ended the step at rest (speed `|v| + r|ω|` at
    /// most `still`).
    pub(super) fn mark_resting(&mut self, s: &Solver, radius: &[f64], still: f64) {
        self.resting.clear();
        self.resting.extend(
            (0..s.v.len()).map(|i| s.v[i].length() + radius[i] * s.omega[i].abs() <= still),
        );
    }
}

impl Solver {
    /// Solves the step by the split; `true` if the result satisfies every
    /// law of the step (then it is the solver's state), `false` with the
    /// state left for the caller to reset from the warm start.
    pub(super) fn split_solve<O: Observer>(
        &mut self,
        radius: &[f64],
        obs: &mut O,
        out: &mut StepStats,
        warm: &Snapshot,
        fallback: bool,
    ) -> bool {
        let gdt = self.params.gravity * self.params.dt;
        let tol = self.params.law_tolerance * gdt;
        let mut sp = std::mem::take(&mut self.split);
        sp.fallback = fallback;
        if !fallback {
            sp.newton_failed_at = None;
        }
        sp.demoted.clear();
        sp.demoted.resize(self.v.len(), false);
        let mut ok = false;
        for attempt in 0..SPLIT_ATTEMPTS {
            if attempt > 0 {
                warm.restore(&mut self.v, &mut self.omega, &mut self.contacts);
            }
            match self.split_in(attempt, &mut sp, radius, obs, out, tol) {
                Ok(worst) => {
                    // The step's law residual, measured by the acceptance
                    // pass on the state the step ends with.
                    self.known_law_residual = Some(worst);
                    ok = true;
                    break;
                }
                Err(grown) => {
                    for (&k, &f) in sp.child_of.iter().zip(&sp.frictional) {
                        self.contacts[k as usize].frictional = f;
                    }
                    if !grown {
                        break;
                    }
                }
            }
        }
        self.split = sp;
        out.split |= ok && !fallback;
        ok
    }

    /// One attempt: `Ok` with the step's law residual (m/s). `Err(true)`:
    /// bodies of the bed that could not be kept at rest were moved to the
    /// moving part (`demoted`), try again; `Err(false)`: give up.
    fn split_in<O: Observer>(
        &mut self,
        attempt: usize,
        sp: &mut Split,
        radius: &[f64],
        obs: &mut O,
        out: &mut StepStats,
        tol: f64,
    ) -> Result<f64, bool> {
        self.find_held(sp);
        // The moving part: every contact with a body not held.
        self.load_child(sp);
        let child = sp.child.as_mut().expect("loaded");
        if !child.contacts.is_empty() && !child.quiescence().0 {
            let mut cs = StepStats::default();
            // In the fallback, the attempt whose moving part Newton did not
            // solve before has the same moving part (the attempts before it
            // ran as they did): Gauss–Seidel at once, not the same Newton
            // iterations again.
            let t0 = stage_seconds();
            let (sweeps, _, _) = if sp.fallback && sp.newton_failed_at == Some(attempt) {
                let mut warm = Snapshot::default();
                warm.take(0.0, &child.v, &child.omega, &child.contacts);
                child.gs_fallback(radius, obs, &mut cs, &warm)
            } else {
                child.newton_step(radius, obs, &mut cs)
            };
            if !sp.fallback {
                out.stage.split_moving += stage_seconds() - t0;
            }
            out.newton_iterations += cs.newton_iterations;
            out.factorizations += cs.factorizations;
            out.factor_solves += cs.factor_solves;
            out.sweeps += cs.sweeps + sweeps;
            out.symbolic |= cs.symbolic;
            if child.law_residual() > tol && !sp.fallback {
                sp.newton_failed_at = Some(attempt);
                return Err(false);
            }
        }
        for (cc, &k) in child.contacts.iter().zip(&sp.child_of) {
            let c = &mut self.contacts[k as usize];
            c.r = cc.r;
            c.status = cc.status;
            c.frictional = cc.frictional;
        }
        // The velocities of these impulses; the bed's are its imbalance.
        self.recompute_velocities();
        let t1 = stage_seconds();
        let corrected = self.correct_bed(sp, radius, tol, out);
        if !sp.fallback {
            out.stage.split_bed += stage_seconds() - t1;
        }
        corrected?;

        // The whole step's laws: where one fails, its held bodies join the
        // moving part.
        let (mut grown, mut failed) = (false, false);
        let mut worst: f64 = 0.0;
        for c in &self.contacts {
            let res = self.contact_residual(c);
            worst = worst.max(res);
            if res > tol {
                failed = true;
                for i in c.bodies() {
                    if sp.held[i] && self.inv_m[i] > 0.0 {
                        sp.demoted[i] = true;
                        grown = true;
                    }
                }
            }
        }
        if grown {
            return Err(true);
        }
        // (`law_residual` is the largest of these: no second pass.)
        if failed && !sp.fallback {
            return Err(false);
        }
        Ok(worst)
    }

    /// `v = vf + M⁻¹ Hᵀ R` from the contacts' impulses.
    fn recompute_velocities(&mut self) {
        self.v.clone_from(&self.vf);
        self.omega.clone_from(&self.wf);
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            self.apply(&c, c.r);
        }
    }

    /// The held bed: resting bodies reached from the fixed ones through
    /// loaded contacts between resting bodies (a worklist, O(contacts)).
    fn find_held(&self, sp: &mut Split) {
        let nb = self.v.len();
        // A contact that locks rotation (an untied rolling row) holds a
        // disk alone; one that does not (no rolling row, or one at its
        // bound) holds it with another.
        let weight = |c: &Interaction| {
            if self.bed_row_kinds(c).1 && self.tie(c) == 0 {
                2
            } else {
                1
            }
        };
        let need = 2;
        sp.resting.resize(nb, false);
        sp.held.clear();
        sp.held.extend((0..nb).map(|i| self.inv_m[i] == 0.0));
        sp.count.clear();
        sp.count.resize(nb, 0);
        let loaded = |c: &Interaction| c.r[0] > 0.0;
        super::contact::contacts_by_body(&self.contacts, nb, loaded, &mut sp.start, &mut sp.list);
        sp.queue.clear();
        // Seeds: the fixed bodies' contacts and the floor's.
        for c in self.contacts.iter().filter(|c| loaded(c)) {
            let a = c.a as usize;
            let b_fixed = match c.b {
                Other::Body(j) => self.inv_m[j] == 0.0,
                Other::Floor => true,
            };
            if b_fixed && !sp.held[a] && sp.resting[a] && !sp.demoted[a] {
                sp.count[a] += weight(c);
                if sp.count[a] >= need {
                    sp.held[a] = true;
                    sp.queue.push(a as u32);
                }
            }
        }
        let mut head = 0;
        while head < sp.queue.len() {
            let i = sp.queue[head] as usize;
            head += 1;
            for &k in &sp.list[sp.start[i]..sp.start[i + 1]] {
                let c = &self.contacts[k as usize];
                let o = match c.b {
                    Other::Body(j) if j == i => c.a as usize,
                    Other::Body(j) => j,
                    Other::Floor => continue,
                };
                if o == i || sp.held[o] || !sp.resting[o] || sp.demoted[o] {
                    continue;
                }
                sp.count[o] += weight(c);
                if sp.count[o] >= need {
                    sp.held[o] = true;
                    sp.queue.push(o as u32);
                }
            }
        }
    }

    /// Fills the child solver with the moving part: every body, the held
    /// ones fixed at rest; the contacts with a body not held, their
    /// Delassus blocks with the held bodies fixed.
    fn load_child(&self, sp: &mut Split) {
        let mut params = self.params;
        params.split = false;
        params.newton_gs_fallback = sp.fallback;
        let child = sp
            .child
            .get_or_insert_with(|| Box::new(Solver::bare(params, self.density, 0)));
        child.params = params;
        child.step_index = self.step_index;
        child.time = self.time;
        child.v.clone_from(&self.v);
        child.omega.clone_from(&self.omega);
        child.vf.clone_from(&self.vf);
        child.wf.clone_from(&self.wf);
        child.inv_m.clone_from(&self.inv_m);
        child.inv_i.clone_from(&self.inv_i);
        for (i, &h) in sp.held.iter().enumerate() {
            if h {
                child.inv_m[i] = 0.0;
                child.inv_i[i] = 0.0;
                child.v[i] = glam::DVec2::ZERO;
                child.omega[i] = 0.0;
                child.vf[i] = glam::DVec2::ZERO;
                child.wf[i] = 0.0;
            }
        }
        child.contacts.clear();
        sp.child_of.clear();
        sp.frictional.clear();
        for (k, c) in self.contacts.iter().enumerate() {
            let moving_b = matches!(c.b, Other::Body(j) if !sp.held[j]);
            if sp.held[c.a as usize] && !moving_b {
                continue;
            }
            let mut cc = *c;
            let a = c.a as usize;
            let (imb, iib) = match c.b {
                Other::Body(j) => (child.inv_m[j], child.inv_i[j]),
                Other::Floor => (0.0, 0.0),
            };
            cc.w = Delassus::new(child.inv_m[a], child.inv_i[a], c.ra, imb, iib, c.rb);
            child.contacts.push(cc);
            sp.child_of.push(k as u32);
            sp.frictional.push(c.frictional);
        }
    }
    /// Moves the moving bodies of `contacts` out of the held bed; whether
    /// there were any.
    fn demote(&self, demoted: &mut [bool], contacts: &[u32]) -> bool {
        let mut any = false;
        for &k in contacts {
            for i in self.contacts[k as usize].bodies() {
                if self.inv_m[i] > 0.0 && !demoted[i] {
                    demoted[i] = true;
                    any = true;
                }
            }
        }
        any
    }
}
