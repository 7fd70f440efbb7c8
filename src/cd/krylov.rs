//! A conjugate-gradient step on the stick set: the rows that Gauss–Seidel's
//! current statuses hold as equalities (closed contacts in stick, the normal
//! and tangential rows of contacts rolling at their bound) are solved
//! together, matrix-free, for the impulse change that meets them all.
//!
//! Why: Gauss–Seidel needs ~n² sweeps to carry a correction along an
//! n-contact chain; CG on
//! the same symmetric positive semi-definite Delassus operator needs
//! ~n iterations. The statuses still come from Gauss–Seidel. Of the CG step
//! only the part up to the first bound it meets (a normal impulse reaching
//! zero, a torque reaching its rolling bound) is applied, so the impulses
//! stay admissible and Gauss–Seidel goes on from a better iterate; the
//! statuses that bound changes are Gauss–Seidel's to update. (Discarding a
//! step that left the admissible set instead, as the first version did,
//! threw away nine solves in ten at θc = 40°, and at θc = 90° left CD beds
//! 0.028 denser than CA over four seeds; with the partial step the gap at
//! 90° is +0.003 ± 0.013 over seeds 1–4, `granrec bench`.) A rolling
//! contact sits at its bound with its torque not a CG unknown, so a step
//! that unloads it is blocked at once (α = 0); letting the torque follow
//! the normal impulse inside the step was tried and cost more (docs/history.md, "For Gauss–Seidel").

use super::{Interaction, Solver};
use crate::observe::ContactStatus;
use glam::DVec2;

/// Which rows of a contact are unknowns (normal, tangential, rolling).
fn rows(c: &Interaction, rolling_row: bool) -> [bool; 3] {
    match c.status {
        ContactStatus::Stick if c.frictional => [true, true, rolling_row],
        ContactStatus::Rolling if c.frictional => [true, true, false],
        // A contact without friction in this step (`Solver::frictions`) that
        // carries load: its normal row only.
        ContactStatus::Stick | ContactStatus::Rolling | ContactStatus::Sliding
            if !c.frictional && c.r[0] > 0.0 =>
        {
            [true, false, false]
        }
        _ => [false; 3],
    }
}

impl Solver {
    /// Body velocity changes of impulse changes `x` (3 per contact).
    fn spread(&mut self, x: &[[f64; 3]]) {
        self.dv.clear();
        self.dv.resize(self.v.len(), DVec2::ZERO);
        self.dw.clear();
        self.dw.resize(self.v.len(), 0.0);
        for (c, d) in self.contacts.iter().zip(x) {
            super::push_impulse(&mut self.dv, &mut self.dw, &self.inv_m, &self.inv_i, c, *d);
        }
    }

    /// Local velocity change at each contact of the body changes in `dv`.
    fn gather(&self, mask: &[[bool; 3]], out: &mut [[f64; 3]]) {
        for ((c, m), o) in self.contacts.iter().zip(mask).zip(out.iter_mut()) {
            let u = super::local_velocity(c, &self.dv, &self.dw);
            for k in 0..3 {
                o[k] = if m[k] { u[k] } else { 0.0 };
            }
        }
    }

    /// One CG solve of the equality rows, applied up to the first bound it
    /// meets. Returns the fraction `α ∈ [0, 1]` of it that was applied.
    pub(super) fn stick_solve(&mut self, max_iter: usize, tol_v: f64) -> f64 {
        let rolling_row = self.params.law.has_rolling_row();
        let mask: Vec<[bool; 3]> = self.contacts.iter().map(|c| rows(c, rolling_row)).collect();
        let n_rows: usize = mask.iter().map(|m| m.iter().filter(|&&b| b).count()).sum();
        if n_rows == 0 {
            return 0.0;
        }
        // Residual: minus the current relative velocity on the rows. The
        // target is zero relative motion, not the normal rows' gap targets
        // `un_min`: a held network has more rows than its bodies have
        // degrees of freedom, and the push-out of overlaps of 1e-6 d then
        // lies outside the operator's range; CG on such a system diverged
        // along the self-stress directions (impulses of 1e22 after 200
        // iterations, measured). Zero motion is always in the range; the gap
        // targets, small and local, stay with Gauss–Seidel.
        let mut r: Vec<[f64; 3]> = self
            .contacts
            .iter()
            .zip(&mask)
            .map(|(c, m)| {
                let u = self.local_velocity(c);
                let mut o = [0.0; 3];
                for k in 0..3 {
                    if m[k] {
                        o[k] = -u[k];
                    }
                }
                o
            })
            .collect();
        // Jacobi preconditioner: the diagonal of the Delassus blocks.
        let diag: Vec<[f64; 3]> = self
            .contacts
            .iter()
            .map(|c| [c.w.nn, c.w.tt, c.w.rr])
            .collect();
        let prec = |r: &[[f64; 3]], z: &mut Vec<[f64; 3]>| {
            z.clear();
            z.extend(r.iter().zip(&diag).map(|(r, d)| {
                [
                    r[0] / d[0],
                    r[1] / d[1],
                    if d[2] > 0.0 { r[2] / d[2] } else { 0.0 },
                ]
            }));
        };
        let dot = |a: &[[f64; 3]], b: &[[f64; 3]]| -> f64 {
            a.iter()
                .zip(b)
                .map(|(a, b)| a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
                .sum()
        };
        let worst = |r: &[[f64; 3]], contacts: &[Interaction]| -> f64 {
            r.iter()
                .zip(contacts)
                .map(|(r, c)| r[0].abs().max(r[1].abs()).max((r[2] * c.r_roll).abs()))
                .fold(0.0, f64::max)
        };
        let nc = self.contacts.len();
        let mut x = vec![[0.0; 3]; nc];
        let mut z = Vec::with_capacity(nc);
        prec(&r, &mut z);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut ap = vec![[0.0; 3]; nc];
        self.cg.0 += 1;
        for _ in 0..max_iter {
            if worst(&r, &self.contacts) <= tol_v {
                break;
            }
            self.cg.1 += 1;
            self.spread(&p);
            self.gather(&mask, &mut ap);
            let pap = dot(&p, &ap);
            if pap <= 0.0 {
                break;
            }
            let alpha = rz / pap;
            for k in 0..nc {
                for i in 0..3 {
                    x[k][i] += alpha * p[k][i];
                    r[k][i] -= alpha * ap[k][i];
                }
            }
            prec(&r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for k in 0..nc {
                for i in 0..3 {
                    p[k][i] = z[k][i] + beta * p[k][i];
                }
            }
        }
        // The longest admissible part of the CG step: the current impulses
        // are admissible and the admissible set is convex, so every point
        // of the segment up to the first blocking bound is too, and the
        // stick-set energy falls monotonically along it (CG's end point is
        // its minimum over the Krylov space).
        let law = self.params.law;
        let mut alpha: f64 = 1.0;
        for (k, d) in x.iter().enumerate() {
            let c = &self.contacts[k];
            if d == &[0.0; 3] {
                continue;
            }
            if d[0] < 0.0 {
                alpha = alpha.min(c.r[0] / -d[0]);
            }
            // |x + α dx| ≤ b (Rn + α dRn), both signs, for the rolling torque
            // (b = μr r) and, with finite sliding friction, the tangential
            // impulse (b = μs) of a frictional contact.
            let bm = law.mu_r * c.r_roll;
            let mut bound = |x: f64, dx: f64, b: f64| {
                for s in [1.0, -1.0] {
                    let slack = b * c.r[0] - s * x;
                    let rate = s * dx - b * d[0];
                    if rate > 0.0 {
                        alpha = alpha.min((slack / rate).max(0.0));
                    }
                }
            };
            if rolling_row && bm.is_finite() {
                bound(c.r[2], d[2], bm);
            }
            if c.frictional && law.mu_s.is_finite() {
                bound(c.r[1], d[1], law.mu_s);
            }
        }
        let alpha = alpha.clamp(0.0, 1.0);
        if alpha > 0.0 {
            self.apply_all(&x, alpha);
        }
        alpha
    }

    /// Adds `sign · x` to the impulses and the body velocities.
    fn apply_all(&mut self, x: &[[f64; 3]], sign: f64) {
        let xs: Vec<[f64; 3]> = x
            .iter()
            .map(|d| [sign * d[0], sign * d[1], sign * d[2]])
            .collect();
        self.spread(&xs);
        for i in 0..self.v.len() {
            self.v[i] += self.dv[i];
            self.omega[i] += self.dw[i];
        }
        for (c, d) in self.contacts.iter_mut().zip(&xs) {
            for i in 0..3 {
                c.r[i] += d[i];
            }
        }
    }
}
