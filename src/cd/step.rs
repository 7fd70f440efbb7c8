//! The stages of one time step, in order, and the motion they end with:
//! free velocities, the solve, `x += dt v`, the gap projection.

use super::diagnostics::StepStats;
use super::{Solver, SolverKind};
use crate::bed::{Bed, Other};
use crate::observer::{CdStepView, ContactStatus, Observer};
use glam::DVec2;
impl Solver {
    /// Advances the bed by one time step.
    pub fn step<O: Observer>(&mut self, bed: &mut Bed, obs: &mut O) -> StepStats {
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
        let mut out = StepStats::default();
        // A pass that measured the law residual of the state the step ends
        // with leaves it here, so that it is not measured twice (one pass
        // over every contact: a tenth of a step on a bed at rest).
        self.known_law_residual = None;
        let (sweeps, residual, converged) = match self.params.solver {
            SolverKind::Nlgs => self.solve(&bed.radius, obs),
            SolverKind::Newton => match self.quiescence() {
                (true, warm) => {
                    out.quiescent = true;
                    self.known_law_residual = Some(warm);
                    (0, 0.0, true)
                }
                (false, _) => self.newton_step(&bed.radius, obs, &mut out),
            },
        };
        if self.params.solver == SolverKind::Newton && self.params.split {
            let still = self.params.law_tolerance * self.params.gravity * self.params.dt;
            let mut sp = std::mem::take(&mut self.split);
            sp.mark_resting(self, &bed.radius, still);
            self.split = sp;
        }
        let law_residual = self
            .known_law_residual
            .take()
            .unwrap_or_else(|| self.law_residual())
            / (self.params.gravity * self.params.dt);
        let projected = self.integrate(bed);
        self.store_impulses();
        self.step_index += 1;
        self.time += self.params.dt;
        let (ke, vmax) = self.kinetic(bed);
        // Gauss–Seidel work of the step: the solve's, plus Newton's rounds.
        let gs = sweeps > 0;
        let stats = StepStats {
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
            ..out
        };
        self.build_views(bed, obs.wants_cd_contacts());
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
    /// Returns what it did ([`Projected`]).
    pub(super) fn project(&mut self, bed: &mut Bed) -> Projected {
        let tol = self.params.projection_tolerance;
        let width = bed.width;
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
            sweeps = sweep + 1;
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
                let c = &self.contacts[k];
                let a = c.a as usize;
                // The other body (`a` itself for the floor), its position
                // in the image the contact was detected in, its inverse mass.
                let (jb, pb, imb) = match c.b {
                    Other::Body(j) => {
                        let shift = ((c.key & 3) as f64 - 1.0) * width;
                        (j, bed.pos[j] + DVec2::new(shift, 0.0), self.inv_m[j])
                    }
                    Other::Floor => (a, DVec2::new(bed.pos[a].x, 0.0), 0.0),
                };
                let d = bed.pos[a] - pb;
                let dist = d.length();
                let gap = dist - c.ra - c.rb;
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
                    if self.pull[k].is_nan() {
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
                    // What others moved its bodies by.
                    let mut by_others = self.moved[a] - self.own[k][0];
                    if jb != a {
                        by_others += self.moved[jb] - self.own[k][1];
                    }
                    let allowed = self.pull[k] + by_others;
                    if gap > allowed + tol {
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
                    for &k2 in &self.proj_list[self.proj_start[body]..self.proj_start[body + 1]] {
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
            capped = sweeps == self.params.projection_sweeps;
        }
        self.proj_cur = cur;
        self.proj_next = next;
        self.proj_listed = (in_cur, in_next);
        Projected {
            largest,
            lift,
            sweeps,
            capped,
        }
    }
}

/// What the gap projection did: its largest correction (m), the potential
/// energy it added (J), its sweeps, and whether it stopped at its sweep cap
/// with a correction above its tolerance in the last sweep.
pub(super) struct Projected {
    largest: f64,
    lift: f64,
    sweeps: u32,
    capped: bool,
}
