//! The gap projection after `x += dt·v`: position Gauss–Seidel along the
//! contact normals, and where it stalls, a direct phase (Gauss–Newton on
//! the gaps it is closing, with a sparse Cholesky factor) before its
//! sweeps go on.

mod direct;

use super::block_llt::BlockLlt;
use super::{Solver, SolverKind};
use crate::observe::ContactStatus;
use crate::world::bed::{Bed, Other};
use glam::DVec2;

impl Solver {
    /// Gap projection, after the positions have moved: no contact ends
    /// overlapped, and a loaded contact (`Rn > 0`, not open) ends touching
    /// again if this step opened it. `x += dt·v` moves a disk along the
    /// tangent of its path: one rolling over a support at speed v leaves a
    /// gap of `(v dt)²/2d` however exact the step (4e-3 d at the barrier),
    /// whose closing target would over-determine the next step (`targets`).
    /// Each contact moves its two bodies along its current normal, in
    /// proportion to their inverse masses, to the exact gap zero (a
    /// nonlinear Gauss–Seidel on positions, `CdParams::projection_sweeps`
    /// sweeps at most, until every gap is within `projection_tolerance`).
    /// Only positions move, along normals: no velocity, impulse or rotation
    /// changes, and a disk at rest on touching contacts is not touched.
    ///
    /// Sweeps that reach their cap have met a cycle: a disk caught by
    /// no-slip friction on two nearly opposite contacts (an exact-width
    /// pocket of the row substrate's second layer) whose loaded gaps,
    /// pulled closed, push its neighbours into the layer below, while the
    /// pushes re-open them and every sweep's moves raise the pull limit.
    /// With an exact step, more sweeps then follow over every contact that
    /// leave a loaded gap up to `touching` between two bodies at rest open
    /// (the next step counts it as touching, with the target `un* = 0`) and
    /// do the rest as before: they push out what the cycle overlapped and
    /// pull the other gaps. `capped` reports the first sweeps' cap.
    /// Returns what it did ([`Projected`]).
    pub(super) fn project(&mut self, bed: &mut Bed) -> Projected {
        let tol = self.params.projection_tolerance;
        let touching = self.params.touching;
        let mut largest = 0.0f64;
        let mut lift = 0.0;
        let g = self.params.gravity;
        let dt = self.params.dt;
        // How far each loaded contact may be pulled closed: the gap this
        // step opened. That is the gap of the tangent step of its relative
        // motion, `(vt dt)²/2L` about a disk of centre distance L (taken
        // twice), the normal velocity an inexact solve left it (`un dt`,
        // zero when the step is exact), and how far the projection's other
        // corrections have moved its two bodies (`moved` less its own). A
        // gap that was there before the step is left to the next step's
        // target, and a disk locked in place is not pulled: the projection
        // cannot let it creep.
        self.moved.clear();
        self.moved.resize(bed.len(), 0.0);
        self.own.clear();
        self.own.resize(self.contacts.len(), [0.0; 2]);
        // Only a contact whose bodies moved since its last visit can decide
        // otherwise than then (its gap and `allowed` depend on nothing
        // else), so after the first sweep only those are visited: the same
        // corrections in the same order, without a pass over every contact
        // each sweep (in a long chain a sweep moves a few bodies, and
        // positions converge in tens of sweeps). A body moved by contact
        // `k` puts its contacts after `k` on this sweep's list (`cur`, a
        // min-heap, visited in contact order) and the others, `k` with
        // them, on the next sweep's (`next`).
        let nc = self.contacts.len();
        super::contact::contacts_by_body(
            &self.contacts,
            bed.len(),
            |_| true,
            &mut self.proj_start,
            &mut self.proj_list,
        );
        let mut cur = std::mem::take(&mut self.proj_cur);
        let mut next = std::mem::take(&mut self.proj_next);
        let (mut in_cur, mut in_next) = std::mem::take(&mut self.proj_listed);
        cur.clear();
        next.clear();
        in_cur.clear();
        in_cur.resize(nc, false);
        in_next.clear();
        in_next.resize(nc, false);
        // Only an exact step tells a body at rest: with Gauss–Seidel a
        // resting body keeps the solver's error (its tolerance is 100× the
        // law tolerance), so there every body counts as moving (the
        // paper's method, unchanged).
        let still = self.params.law_tolerance * g * dt;
        let exact = self.params.solver == SolverKind::Newton;
        self.still.clear();
        self.still.extend(
            (0..bed.len()).map(|i| {
                exact && self.v[i].length() + bed.radius[i] * self.omega[i].abs() <= still
            }),
        );
        // `pull` is computed when first needed (NaN until then).
        self.pull.clear();
        self.pull.resize(nc, f64::NAN);
        let mut sweeps = 0;
        let mut capped = false;
        let mut direct = 0;
        let mut history: Vec<f64> = Vec::new();
        for after_cap in [false, true] {
            if after_cap {
                // Only an exact step tells which bodies are at rest: with
                // Gauss–Seidel these sweeps would be the first ones again.
                if !capped || !exact {
                    break;
                }
                cur.clear();
                in_cur.iter_mut().for_each(|x| *x = false);
                next.clear();
                in_next.iter_mut().for_each(|x| *x = false);
            }
            let before = sweeps;
            for sweep in 0..self.params.projection_sweeps {
                let mut worst = 0.0f64;
                if sweep > 0 {
                    if next.is_empty() {
                        break;
                    }
                    for &k in &next {
                        in_next[k as usize] = false;
                        in_cur[k as usize] = true;
                        cur.push(std::cmp::Reverse(k));
                    }
                    next.clear();
                }
                sweeps = before + sweep + 1;
                let mut scan = 0usize;
                loop {
                    let k = if sweep == 0 {
                        if scan == nc {
                            break;
                        }
                        scan += 1;
                        scan - 1
                    } else {
                        match cur.pop() {
                            Some(std::cmp::Reverse(k)) => {
                                in_cur[k as usize] = false;
                                k as usize
                            }
                            None => break,
                        }
                    };
                    let c = self.contacts[k];
                    let a = c.a as usize;
                    let (jb, d, gap) = self.geometry(bed, k);
                    let imb = if jb == a { 0.0 } else { self.inv_m[jb] };
                    let dist = d.length();
                    if gap.abs() <= tol {
                        continue;
                    }
                    if gap > 0.0 {
                        // Loaded: its last local solve (or Newton row) kept it
                        // closed. Not `Rn > 0` alone: under-relaxed Gauss–Seidel
                        // leaves a separating contact a decaying Rn (0.2× a
                        // sweep) that would glue a falling disk to its support.
                        let loaded = c.r[0] > 0.0 && c.status != ContactStatus::Open;
                        if !loaded {
                            continue;
                        }
                        if after_cap && self.still[a] && self.still[jb] && gap <= touching {
                            continue;
                        }
                        if gap > self.allowed(k) + tol {
                            continue;
                        }
                    }
                    // A body that did not move in this step (slower than the
                    // law tolerance) has an exact position: the step's tangent
                    // error is the moving body's alone, so it takes the whole
                    // correction. (Sharing it pushed a resting bed down, disk by
                    // disk to the substrate, tens of sweeps a step.)
                    let (mut ima, mut imb) = (self.inv_m[a], imb);
                    let (sa, sb) = (self.still[a], self.still[jb]);
                    if jb != a && sa != sb {
                        if sa {
                            ima = 0.0;
                        } else {
                            imb = 0.0;
                        }
                    }
                    let n = d / dist;
                    let share = gap / (ima + imb);
                    // m·Δy = −n_y·share on a, +n_y·share on b: equal and opposite.
                    bed.pos[a] -= n * (share * ima);
                    let step_a = (share * ima).abs();
                    self.moved[a] += step_a;
                    self.own[k][0] += step_a;
                    if jb != a {
                        bed.pos[jb] += n * (share * imb);
                        let step_b = (share * imb).abs();
                        self.moved[jb] += step_b;
                        self.own[k][1] += step_b;
                    }
                    // m g Δy of the bodies moved: zero when both move.
                    lift += g
                        * n.y
                        * share
                        * (f64::from(u8::from(imb > 0.0)) - f64::from(u8::from(ima > 0.0)));
                    worst = worst.max(gap.abs());
                    for body in [a, jb] {
                        for &k2 in &self.proj_list[self.proj_start[body]..self.proj_start[body + 1]]
                        {
                            let k2u = k2 as usize;
                            if k2u > k {
                                // Sweep 0 visits every contact anyway.
                                if sweep > 0 && !in_cur[k2u] {
                                    in_cur[k2u] = true;
                                    cur.push(std::cmp::Reverse(k2));
                                }
                            } else if !in_next[k2u] {
                                in_next[k2u] = true;
                                next.push(k2);
                            }
                        }
                    }
                }
                largest = largest.max(worst);
                if worst <= tol {
                    break;
                }
                if after_cap {
                    continue;
                }
                capped = sweeps == self.params.projection_sweeps;
                // Stalled: the worst correction has not halved in the last
                // `projection_stall` sweeps. One direct phase, then the sweeps
                // go on over every contact (they find the gaps it closed within
                // the tolerance, and check the contacts it did not hold).
                history.push(worst);
                let stall = self.params.projection_stall as usize;
                if !capped
                    && stall > 0
                    && direct < 2
                    && history.len() > stall
                    && worst
                        > self.params.projection_stall_ratio * history[history.len() - 1 - stall]
                {
                    direct += 1;
                    let Some(moved) = self.direct_phase(bed, &mut lift) else {
                        // Undone: the sweeps go on as if it had not been tried.
                        continue;
                    };
                    largest = largest.max(moved);
                    history.clear();
                    cur.clear();
                    in_cur.iter_mut().for_each(|x| *x = false);
                    for k in 0..nc {
                        if !in_next[k] {
                            in_next[k] = true;
                            next.push(k as u32);
                        }
                    }
                }
            }
        }
        self.proj_cur = cur;
        self.proj_next = next;
        self.proj_listed = (in_cur, in_next);
        Projected {
            largest,
            lift,
            sweeps,
            capped,
            direct,
        }
    }

    /// How far the projection may pull loaded contact `k` closed: the gap
    /// this step opened (`pull`, computed when first needed) plus what the
    /// projection's other corrections moved its two bodies by.
    fn allowed(&mut self, k: usize) -> f64 {
        let c = &self.contacts[k];
        let a = c.a as usize;
        if self.pull[k].is_nan() {
            let dt = self.params.dt;
            let curvature = match c.b {
                Other::Body(j) => {
                    let vt = (self.v[a] - self.v[j]).dot(c.t) * dt;
                    vt * vt / (c.ra + c.rb)
                }
                Other::Floor => 0.0,
            };
            let opened = self.local_velocity(c)[0].max(0.0) * dt;
            self.pull[k] = curvature + opened;
        }
        let mut by_others = self.moved[a] - self.own[k][0];
        if let Other::Body(j) = c.b {
            by_others += self.moved[j] - self.own[k][1];
        }
        self.pull[k] + by_others
    }
}

/// Damping tries (μ = 0, 1, 100, 1e4) before a step is given up.
const PROJECTION_DAMPING_TRIES: usize = 4;

/// A contact in a direct phase: not held, held closed (a loaded gap pulled
/// to zero, an equation), held apart (an overlap pushed out to zero, let go
/// where it opens).
const FREE: u8 = 0;
const CLOSED: u8 = 1;
const APART: u8 = 2;

/// The direct phase's workspace: the bodies it moves, a map from body to
/// their index, and the factor of `W + κ JᵀJ`.
#[derive(Default)]
pub(super) struct Direct {
    local: Vec<u32>,
    bodies: Vec<usize>,
    /// Positions only: a 2×2 block per body.
    llt: BlockLlt<2>,
}

/// What the gap projection did: its largest correction (m), the potential
/// energy it added (J), its sweeps, whether it stopped at its sweep cap
/// with a correction above its tolerance in the last sweep, and its direct
/// phases.
pub(super) struct Projected {
    pub(super) largest: f64,
    pub(super) lift: f64,
    pub(super) sweeps: u32,
    pub(super) capped: bool,
    pub(super) direct: u32,
}
