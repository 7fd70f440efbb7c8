//! The projection's direct phase: Gauss–Newton on the gaps of the contacts
//! it holds, factored on the positions of the bodies they move.

use super::*;

impl Solver {
    /// The direct phase of the projection, where position Gauss–Seidel
    /// stalls (a hyperstatic bed propagates its corrections like a Laplace
    /// equation: hundreds of sweeps across tens of disks). It holds the
    /// contacts the sweeps would correct now: *closed*, a loaded contact
    /// with a gap within what it may be pulled (`allowed`) or an overlap;
    /// *apart*, any other overlap. Their gaps `g(x)` are driven to zero by
    /// Gauss–Newton steps on the penalised least-distance problem
    /// `min ½ ΔxᵀWΔx + ½ κ |g + JΔx|²`, i.e. `(W + κJᵀJ) Δx = −κJᵀg`, which
    /// is positive definite whether or not the held gaps can all be closed
    /// at once (an over-determined, hyperstatic set: then it reaches their
    /// least-squares values). `W` is the mass matrix, with the bodies at
    /// rest (`still`, Newton solver) `CdParams::projection_still_weight`
    /// times heavier, so that, as in the sweeps, the moving body takes the
    /// correction; `κ` is `CdParams::projection_penalty` × the largest mass.
    /// A contact held apart is let go where a step leaves it open, and an
    /// overlap that appears is held apart (`g ≥ 0` as an active set). A
    /// step that moves a body more than `CdParams::projection_trust` × the
    /// worst held gap (a near-dependent set), or more than
    /// `CdParams::projection_max_move` (`vmax·dt`, the farthest the step
    /// itself moves a body), is damped (Levenberg–Marquardt: `W(1 + μ)`),
    /// and a phase that moved a body farther than that in all is undone.
    /// Where the closed gaps cannot all be closed, the overlaps alone are
    /// pushed out from the least-squares point. The phase is undone where it leaves the worst held or
    /// overlapping gap no smaller than it was (`None`: the sweeps go on as
    /// if it had not been tried); else returns the largest move of a body
    /// (m), and the sweeps go on over every contact.
    pub(super) fn direct_phase(&mut self, bed: &mut Bed, lift: &mut f64) -> Option<f64> {
        let tol = self.params.projection_tolerance;
        let nc = self.contacts.len();
        let mut held = std::mem::take(&mut self.proj_held);
        held.clear();
        held.resize(nc, FREE);
        let mut any = false;
        for k in 0..nc {
            let gap = self.geometry(bed, k).2;
            let c = &self.contacts[k];
            let loaded = c.r[0] > 0.0 && c.status != ContactStatus::Open;
            if loaded && gap <= self.allowed(k) + tol {
                held[k] = CLOSED;
                any = true;
            } else if gap < -tol {
                held[k] = APART;
                any = true;
            }
        }
        if !any {
            self.proj_held = held;
            return None;
        }
        let start: Vec<DVec2> = bed.pos.clone();
        let before = self.held_worst(bed, &held);
        // The held gaps, then (where they cannot all be closed at once) the
        // overlaps alone.
        let mut ok = self.close_held(bed, &mut held, before);
        if !ok {
            for k in 0..nc {
                held[k] = if self.geometry(bed, k).2 < -tol {
                    APART
                } else {
                    FREE
                };
            }
            let worst = self.held_worst(bed, &held);
            ok = self.close_held(bed, &mut held, worst);
        }
        let after = self.held_worst(bed, &held);
        self.proj_held = held;
        if !ok && after >= before {
            bed.pos.copy_from_slice(&start);
            return None;
        }
        let largest = (bed.n_fixed..bed.len())
            .map(|i| (bed.pos[i] - start[i]).length())
            .fold(0.0, f64::max);
        if largest > self.params.projection_max_move {
            bed.pos.copy_from_slice(&start);
            return None;
        }
        let g = self.params.gravity;
        for i in bed.n_fixed..bed.len() {
            let dx = bed.pos[i] - start[i];
            if dx == DVec2::ZERO {
                continue;
            }
            self.moved[i] += dx.length();
            // m g Δy, as the sweeps count it.
            *lift += g * dx.y / self.inv_m[i];
        }
        Some(largest)
    }

    /// Gauss–Newton steps on the held contacts' gaps (`worst` the worst
    /// now) until every gap held closed and every overlap is within the
    /// tolerance (true), for `projection_iterations` steps at most, or
    /// until a step cannot be taken. A contact that overlaps is held apart
    /// from then on, and let go again where a step leaves it open.
    pub(super) fn close_held(&mut self, bed: &mut Bed, held: &mut [u8], mut worst: f64) -> bool {
        let tol = self.params.projection_tolerance;
        for _ in 0..self.params.projection_iterations {
            if worst <= tol {
                return true;
            }
            if !self.gauss_newton(bed, held, worst) {
                return false;
            }
            for k in 0..self.contacts.len() {
                let gap = self.geometry(bed, k).2;
                if held[k] == FREE && gap < -tol {
                    held[k] = APART;
                } else if held[k] == APART && gap > tol {
                    held[k] = FREE;
                }
            }
            worst = self.held_worst(bed, held);
        }
        worst <= tol
    }

    /// The worst gap of a contact held closed and the worst overlap of
    /// any (m).
    pub(super) fn held_worst(&self, bed: &Bed, held: &[u8]) -> f64 {
        (0..self.contacts.len())
            .map(|k| {
                let gap = self.geometry(bed, k).2;
                if held[k] == CLOSED {
                    gap.abs()
                } else {
                    (-gap).max(0.0)
                }
            })
            .fold(0.0, f64::max)
    }

    /// Contact `k`'s other body (`a` itself for the floor), the vector from
    /// it (in the image the contact was detected in) to `a`, and the gap.
    pub(super) fn geometry(&self, bed: &Bed, k: usize) -> (usize, DVec2, f64) {
        let c = &self.contacts[k];
        let a = c.a as usize;
        let (jb, pb) = match c.b {
            Other::Body(j) => {
                let shift = ((c.key & 3) as f64 - 1.0) * bed.width;
                (j, bed.pos[j] + DVec2::new(shift, 0.0))
            }
            Other::Floor => (a, DVec2::new(bed.pos[a].x, 0.0)),
        };
        let d = bed.pos[a] - pb;
        (jb, d, d.length() - c.ra - c.rb)
    }

    /// One Gauss–Newton step of the direct phase on the held contacts,
    /// damped until no body moves more than `projection_trust` × `worst`.
    /// Returns whether a step was taken.
    pub(super) fn gauss_newton(&mut self, bed: &mut Bed, held: &[u8], worst: f64) -> bool {
        let exact = self.params.solver == SolverKind::Newton;
        let (penalty, still_weight) = (
            self.params.projection_penalty,
            self.params.projection_still_weight,
        );
        let trust = (self.params.projection_trust * worst).min(self.params.projection_max_move);
        let rows: Vec<(usize, usize, DVec2, f64)> = (0..self.contacts.len())
            .filter(|&k| held[k] != FREE)
            .map(|k| {
                let (jb, d, gap) = self.geometry(bed, k);
                (self.contacts[k].a as usize, jb, d / d.length(), gap)
            })
            .collect();
        let w = &mut self.proj_direct;
        // The bodies that move: the movable bodies of held contacts.
        w.local.clear();
        w.local.resize(bed.len(), u32::MAX);
        w.bodies.clear();
        for &(a, jb, _, _) in &rows {
            for body in [a, jb] {
                if self.inv_m[body] > 0.0 && w.local[body] == u32::MAX {
                    w.local[body] = w.bodies.len() as u32;
                    w.bodies.push(body);
                }
            }
        }
        let nb = w.bodies.len();
        if nb == 0 {
            return false;
        }
        let mass = |i: usize| {
            let m = 1.0 / self.inv_m[i];
            if exact && self.still[i] {
                m * still_weight
            } else {
                m
            }
        };
        let kappa = penalty
            * w.bodies
                .iter()
                .map(|&i| 1.0 / self.inv_m[i])
                .fold(0.0, f64::max);
        let mut pairs: Vec<(u32, u32)> = (0..nb as u32).map(|l| (l, l)).collect();
        for &(a, jb, _, _) in &rows {
            let (la, lb) = (w.local[a], w.local[jb]);
            if jb != a && la != u32::MAX && lb != u32::MAX && la != lb {
                pairs.push((la.max(lb), la.min(lb)));
            }
        }
        if w.llt.analyse(nb, &mut pairs).is_err() {
            return false;
        }
        let start: Vec<DVec2> = w.bodies.iter().map(|&i| bed.pos[i]).collect();
        // Each body's diagonal block in the pattern, and each row's block
        // between its two bodies (found once, not per entry).
        let find = |llt: &BlockLlt<2>, k: u32, l: u32| llt.block(k, l).expect("in the pattern");
        let diag: Vec<usize> = (0..nb as u32).map(|l| find(&w.llt, l, l)).collect();
        let off: Vec<usize> = rows
            .iter()
            .map(|&(a, jb, _, _)| {
                let (la, lb) = (w.local[a], w.local[jb]);
                if jb != a && la != u32::MAX && lb != u32::MAX && la != lb {
                    find(&w.llt, la.max(lb), la.min(lb))
                } else {
                    usize::MAX
                }
            })
            .collect();
        let mut mu = 0.0;
        for _ in 0..PROJECTION_DAMPING_TRIES {
            let llt = &mut w.llt;
            llt.values.iter_mut().for_each(|x| *x = 0.0);
            let mut rhs = vec![0.0; 2 * nb];
            // The value index of entry (p, q) of block `b` (a diagonal
            // block holds its lower triangle only).
            let at = |llt: &BlockLlt<2>, b: usize, diagonal: bool, p: usize, q: usize| {
                let p0 = if diagonal { q } else { 0 };
                llt.blocks[b].2[q] + (p - p0)
            };
            for (l, &i) in w.bodies.iter().enumerate() {
                let m = mass(i) * (1.0 + mu);
                for q in 0..2 {
                    let ix = at(llt, diag[l], true, q, q);
                    llt.values[ix] += m;
                }
            }
            for (x, &(a, jb, n, gap)) in rows.iter().enumerate() {
                let nn = [n.x, n.y];
                let ends = [(a, 1.0), (jb, -1.0)];
                for (e, &(i, si)) in ends.iter().enumerate() {
                    if (e == 1 && jb == a) || w.local[i] == u32::MAX {
                        continue;
                    }
                    let li = w.local[i];
                    for p in 0..2 {
                        rhs[2 * li as usize + p] -= kappa * si * nn[p] * gap;
                        for q in 0..=p {
                            let ix = at(llt, diag[li as usize], true, p, q);
                            llt.values[ix] += kappa * nn[p] * nn[q];
                        }
                    }
                    for &(j, sj) in &ends[e + 1..] {
                        // Two distinct bodies that both move (`off` says).
                        if off[x] == usize::MAX {
                            continue;
                        }
                        let lj = w.local[j];
                        let (shi, slo) = if li > lj { (si, sj) } else { (sj, si) };
                        for p in 0..2 {
                            for q in 0..2 {
                                let ix = at(llt, off[x], false, p, q);
                                llt.values[ix] += kappa * shi * slo * nn[p] * nn[q];
                            }
                        }
                    }
                }
            }
            if llt.factor().is_err() {
                return false;
            }
            llt.solve_columns(&mut rhs, 1);
            let largest = (0..nb)
                .map(|l| DVec2::new(rhs[2 * l], rhs[2 * l + 1]).length())
                .fold(0.0, f64::max);
            if largest <= trust {
                for (l, &i) in w.bodies.iter().enumerate() {
                    bed.pos[i] = start[l] + DVec2::new(rhs[2 * l], rhs[2 * l + 1]);
                }
                return true;
            }
            mu = if mu == 0.0 { 1.0 } else { mu * 100.0 };
        }
        false
    }
}
