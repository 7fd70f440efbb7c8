//! Detection and warm start: the step's contacts, their targets, which
//! carry friction, last step's impulses.

use super::Solver;
use super::contact::Interaction;
use super::law::Delassus;
use crate::observe::ContactStatus;
use crate::scene::SolverKind;
use crate::world::bed::{Bed, Other};
use glam::DVec2;
impl Solver {
    pub(super) fn detect(&mut self, bed: &Bed) {
        self.contacts.clear();
        let alert = self.params.alert;
        let width = bed.width;
        self.neighbours
            .update(bed, alert, self.params.neighbour_skin);
        self.neighbours
            .for_each_contact(bed, alert, |a, b, n, gap, shift| {
                let ra = bed.radius[a];
                let (bcode, rb, imb, iib) = match b {
                    Other::Body(j) => (j as u64, bed.radius[j], self.inv_m[j], self.inv_i[j]),
                    Other::Floor => (0x3FFF_FFFF, 0.0, 0.0, 0.0),
                };
                let image = ((shift / width).round() as i64 + 1) as u64;
                let r_roll = if rb > 0.0 {
                    2.0 * ra * rb / (ra + rb)
                } else {
                    ra
                };
                self.contacts.push(Interaction {
                    key: (a as u64) << 34 | bcode << 2 | image,
                    a: a as u32,
                    b,
                    n,
                    t: DVec2::new(n.y, -n.x),
                    gap,
                    ra,
                    rb,
                    r_roll,
                    w: Delassus::new(self.inv_m[a], self.inv_i[a], ra, imb, iib, rb),
                    un_min: 0.0,
                    bounce: f64::NEG_INFINITY,
                    closed: true,
                    frictional: true,
                    r: [0.0; 3],
                    status: ContactStatus::Open,
                });
            });
        self.contacts.sort_unstable_by_key(|c| c.key);
    }

    /// Records, before the free velocities replace them, what needs the
    /// velocity at the start of the step: touching contacts are closed, and
    /// with restitution an approaching contact gets its bounce target from
    /// the impact velocity (with the free velocity a disk resting on the
    /// floor "impacts" at g·dt every step and, with e > 0, jitters at e·g·dt
    /// for ever; granrec bench found it).
    pub(super) fn prepare(&mut self) {
        let dt = self.params.dt;
        let e = self.params.law.restitution;
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            let mut bounce = f64::NEG_INFINITY;
            if e > 0.0 {
                let un = self.local_velocity(&c)[0];
                if un < 0.0 && c.gap + dt * un <= 0.0 {
                    bounce = -e * un;
                }
            }
            self.contacts[k].bounce = bounce;
            self.contacts[k].closed = c.gap <= self.params.touching;
        }
    }

    /// The normal targets `un*` of the step. Predictive Signorini for a
    /// contact with a gap: the gap at the end of the step, `g + dt·un`, must
    /// not be negative, so the gap closes exactly when the contact is loaded
    /// (`un* = −g/dt`). A touching or overlapping contact (`g ≤
    /// CdParams::touching`) has the velocity form `un ≥ 0` (`un* = 0`): the
    /// targets of a resting network are then homogeneous, so resting is
    /// always kinematically admissible and the step problem is never
    /// over-determined by targets. Overlaps (an inexact step) and the gaps
    /// that the tangent step opens under a rolling disk are removed after
    /// the step by `project`, so loaded contacts start the next step
    /// touching. (Not "closed contacts get `un* = 0`": a contact closed by
    /// its last impulse but left with a gap would keep that gap for ever,
    /// and a disk would rest on contacts it does not touch.) With
    /// restitution, an approaching contact must separate at `−e·un` of its
    /// impact velocity.
    pub(super) fn targets(&mut self) {
        let dt = self.params.dt;
        let touching = self.params.touching;
        for c in &mut self.contacts {
            let gap_target = if c.gap <= touching { 0.0 } else { -c.gap / dt };
            c.un_min = gap_target.max(c.bounce);
        }
    }

    /// Which contacts carry friction in this step. A closed contact does. A
    /// contact that closes during the step (predicted from the velocities
    /// before the solve) does when one of its moving bodies has no other
    /// closed or closing contact: a falling disk meeting the bed at one
    /// point sticks at once, as in the CA model. It is frictionless for that
    /// one step when each body is fixed or has another such contact: a disk
    /// rolling on one support into a second, or landing in a pocket. With
    /// friction there, stick at both supports and exact closure of the new
    /// gap are four conditions on three velocities, with no solution:
    /// measured, Gauss–Seidel ran 1000 sweeps to a residual of 0.34 g·dt and
    /// overlapped the supports by 3e-3 d (θc = 0, a disk rolling into a
    /// pocket), and a disk dropped exactly into a pocket rested 1.3e-3 d off
    /// centre. Making every closing contact frictionless instead raised ρ at
    /// θc = 40° by 0.034 (four seeds, 300 disks): each landing slid a step.
    /// Not "a gap below a threshold" either: a disk rolling over another at
    /// v opens its contact by (v dt)²/2d a step (4e-3 d at the barrier) and
    /// must keep its friction.
    pub(super) fn frictions(&mut self) {
        let dt = self.params.dt;
        self.held.clear();
        self.held.resize(self.v.len(), 0);
        self.contact_held.clear();
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            let closing = c.gap + dt * self.local_velocity(&c)[0] < 0.0;
            let held = c.closed || closing;
            self.contact_held.push(held);
            if held {
                self.held[c.a as usize] += 1;
                if let Other::Body(j) = c.b {
                    self.held[j] += 1;
                }
            }
        }
        for k in 0..self.contacts.len() {
            let c = self.contacts[k];
            // The contact's own count, if it is held itself: "alone" is "no
            // other closed or closing contact". (Counting it whether held or
            // not gave friction to a contact closing unpredicted on a disk
            // that already sat on another: stick at both is over-determined.)
            let own = u32::from(self.contact_held[k]);
            let alone_a = self.held[c.a as usize] <= own;
            let alone_b = match c.b {
                Other::Body(j) => self.inv_m[j] > 0.0 && self.held[j] <= own,
                Other::Floor => false,
            };
            self.contacts[k].frictional = c.closed || alone_a || alone_b;
        }
    }

    pub(super) fn warm_start(&mut self) {
        // Closed by its last impulse, if that impulse was part of a
        // solution. After a Newton step that ended unconverged (its
        // Gauss–Seidel fallback's impulses are not one), a contact with a
        // gap counts as closing, not closed: given friction and its closing
        // target beside a stuck contact, it had no solution again, the
        // fallback loaded it again, and the chain ran on (a disk in an
        // exact-width pocket: 1450 unconverged steps in a row, 5 with this
        // rule; `tests/cd_projection.rs`). Gauss–Seidel's steps are all
        // inexact, and keep the rule as it was.
        let trusted = self.last_exact || self.params.solver != SolverKind::Newton;
        // Merge-join of two lists sorted by key.
        let mut j = 0;
        for k in 0..self.contacts.len() {
            let key = self.contacts[k].key;
            while j < self.warm.len() && self.warm[j].0 < key {
                j += 1;
            }
            if j < self.warm.len() && self.warm[j].0 == key {
                let (_, r, status) = self.warm[j];
                self.contacts[k].r = r;
                self.contacts[k].status = status;
                if trusted || self.contacts[k].gap <= self.params.touching {
                    self.contacts[k].closed = true;
                }
                let c = self.contacts[k];
                self.apply(&c, r);
            }
        }
    }

    pub(super) fn store_impulses(&mut self) {
        self.warm.clear();
        self.warm.extend(
            self.contacts
                .iter()
                .filter(|c| c.r[0] > 0.0)
                .map(|c| (c.key, c.r, c.status)),
        );
    }
}
