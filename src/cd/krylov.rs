//! A conjugate-gradient step on the stick set: the rows that Gauss–Seidel's
//! current statuses hold as equalities (closed contacts in stick, the normal
//! and tangential rows of contacts rolling at their bound) are solved
//! together, matrix-free, for the impulse change that meets them all.
//!
//! Why: Gauss–Seidel needs ~n² sweeps to carry a correction along an
//! n-contact chain (57 188 sweeps for a 200-disk column from cold); CG on
//! the same symmetric positive semi-definite Delassus operator needs
//! ~n iterations. The statuses still come from Gauss–Seidel, and a CG step
//! whose impulses leave the admissible set (a normal impulse below zero, a
//! rolling torque above its bound) is discarded, so the step can only help.

use super::{Contact, Solver};
use crate::bed::Other;
use crate::observer::ContactStatus;
use glam::DVec2;

/// Which rows of a contact are unknowns (normal, tangential, rolling).
fn rows(c: &Contact, rolling_row: bool) -> [bool; 3] {
    match c.status {
        ContactStatus::Stick if c.frictional => [true, true, rolling_row],
        ContactStatus::Rolling if c.frictional => [true, true, false],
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
            let a = c.a as usize;
            let (vb, wb) = match c.b {
                Other::Body(j) => (self.dv[j], self.dw[j]),
                Other::Floor => (DVec2::ZERO, 0.0),
            };
            let d = self.dv[a] - vb;
            let u = [
                d.dot(c.n),
                d.dot(c.t) + c.ra * self.dw[a] + c.rb * wb,
                self.dw[a] - wb,
            ];
            for k in 0..3 {
                o[k] = if m[k] { u[k] } else { 0.0 };
            }
        }
    }

    /// One CG solve of the equality rows; keeps it if the impulses stay
    /// admissible. Returns whether it was kept.
    pub(super) fn stick_solve(&mut self, max_iter: usize, tol_v: f64) -> bool {
        let rolling_row = self.params.law.has_rolling_row();
        let mask: Vec<[bool; 3]> = self.contacts.iter().map(|c| rows(c, rolling_row)).collect();
        let n_rows: usize = mask.iter().map(|m| m.iter().filter(|&&b| b).count()).sum();
        if n_rows == 0 {
            return false;
        }
        // Residual: target minus current local velocity on the rows.
        let mut r: Vec<[f64; 3]> = self
            .contacts
            .iter()
            .zip(&mask)
            .map(|(c, m)| {
                let u = self.local_velocity(c);
                let want = [c.un_min, 0.0, 0.0];
                let mut o = [0.0; 3];
                for k in 0..3 {
                    if m[k] {
                        o[k] = want[k] - u[k];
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
        let worst = |r: &[[f64; 3]], contacts: &[Contact]| -> f64 {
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
        for _ in 0..max_iter {
            if worst(&r, &self.contacts) <= tol_v {
                break;
            }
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
        // Admissible? Normal impulses stay non-negative and stick torques
        // within the rolling bound; rolling torques follow their normal
        // impulse. Otherwise the step is discarded (projecting it onto the
        // admissible set instead let a CA packing at θc = 90° move by 2.3 d).
        let law = self.params.law;
        for (k, d) in x.iter_mut().enumerate() {
            let c = &self.contacts[k];
            if d == &[0.0; 3] {
                continue;
            }
            let rn = c.r[0] + d[0];
            if rn < 0.0 {
                return false;
            }
            let bm = law.mu_r * c.r_roll;
            if c.status == ContactStatus::Rolling && rolling_row && bm.is_finite() {
                d[2] = bm * d[0] * c.r[2].signum();
            } else if rolling_row && bm.is_finite() && (c.r[2] + d[2]).abs() > bm * rn {
                return false;
            }
        }
        self.apply_all(&x, 1.0);
        true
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
