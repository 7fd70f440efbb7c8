//! A contact of the step: its frame, Delassus block, target and impulse;
//! the one place a contact impulse reaches the bodies and the one place
//! body velocities reach a contact.

use super::law::Delassus;
use crate::observe::{CdContactView, ContactStatus};
use crate::world::bed::Other;
use glam::DVec2;

/// A contact of the step as the solver holds it (LMGC90's "interaction";
/// the bed's geometric contact is `world::bed::Contact`): disk `a` on body
/// `b` (a disk or the floor), normal `n` from `b` to `a`, tangent
/// `t = (n_y, −n_x)`, with its Delassus block, target and impulse
/// `r = (Rn, Rt, M)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Interaction {
    pub(super) key: u64,
    pub(super) a: u32,
    pub(super) b: Other,
    pub(super) n: DVec2,
    pub(super) t: DVec2,
    pub(super) gap: f64,
    pub(super) ra: f64,
    pub(super) rb: f64,
    pub(super) r_roll: f64,
    pub(super) w: Delassus,
    /// Normal target `un*` of the step (`Solver::targets`).
    pub(super) un_min: f64,
    /// Restitution target from the impact velocity, −∞ without one.
    pub(super) bounce: f64,
    /// Whether the contact is closed: it carried a normal impulse in the
    /// last step, or touches (`CdParams::touching`).
    pub(super) closed: bool,
    /// Whether its friction acts in this step: closed, or closing onto a
    /// body while the other is not yet supported (see `Solver::frictions`).
    pub(super) frictional: bool,
    pub(super) r: [f64; 3],
    pub(super) status: ContactStatus,
}

impl Interaction {
    /// Its disk, and the other body if it is one (not the floor).
    pub(super) fn bodies(&self) -> impl Iterator<Item = usize> {
        let b = match self.b {
            Other::Body(j) => Some(j),
            Other::Floor => None,
        };
        std::iter::once(self.a as usize).chain(b)
    }

    pub(super) fn view(&self, point: DVec2) -> CdContactView {
        CdContactView {
            a: self.a as usize,
            b: self.b,
            point,
            normal: self.n,
            gap: self.gap,
            rn: self.r[0],
            rt: self.r[1],
            m: self.r[2],
            status: self.status,
        }
    }
}

/// Adds to the body velocities `v`, `omega` the change an impulse change
/// `d = (Rn, Rt, M)` at contact `c` makes: `Rn n + Rt t` and torque
/// `ra Rt + M` on a, the opposite force and torque `rb Rt − M` on b.
#[inline]
pub(super) fn push_impulse(
    v: &mut [DVec2],
    omega: &mut [f64],
    inv_m: &[f64],
    inv_i: &[f64],
    c: &Interaction,
    d: [f64; 3],
) {
    let a = c.a as usize;
    let p = c.n * d[0] + c.t * d[1];
    v[a] += p * inv_m[a];
    omega[a] += (c.ra * d[1] + d[2]) * inv_i[a];
    if let Other::Body(j) = c.b {
        v[j] -= p * inv_m[j];
        omega[j] += (c.rb * d[1] - d[2]) * inv_i[j];
    }
}

/// The local velocities `(un, ut, ωr)` at contact `c` of body velocities
/// `v`, `omega`: `un = (va − vb)·n`, `ut = (va − vb)·t + ra ωa + rb ωb`,
/// `ωr = ωa − ωb`; the one place body velocities reach a contact (the
/// Newton solver keeps the same map as Jacobian rows, `newton.rs`).
#[inline]
pub(super) fn local_velocity(c: &Interaction, v: &[DVec2], omega: &[f64]) -> [f64; 3] {
    let a = c.a as usize;
    let (vb, wb) = match c.b {
        Other::Body(j) => (v[j], omega[j]),
        Other::Floor => (DVec2::ZERO, 0.0),
    };
    let dv = v[a] - vb;
    [
        dv.dot(c.n),
        dv.dot(c.t) + c.ra * omega[a] + c.rb * wb,
        omega[a] - wb,
    ]
}

/// The contacts of each body, as compressed rows: body `i`'s are
/// `list[start[i]..start[i + 1]]`, in contact order, of the contacts
/// `keep` selects among `nb` bodies (both sides of a disk–disk contact).
pub(super) fn contacts_by_body(
    contacts: &[Interaction],
    nb: usize,
    keep: impl Fn(&Interaction) -> bool,
    start: &mut Vec<usize>,
    list: &mut Vec<u32>,
) {
    start.clear();
    start.resize(nb + 1, 0);
    for c in contacts.iter().filter(|c| keep(c)) {
        for i in c.bodies() {
            start[i + 1] += 1;
        }
    }
    for i in 0..nb {
        start[i + 1] += start[i];
    }
    list.clear();
    list.resize(start[nb], 0);
    let mut fill = start[..nb].to_vec();
    for (k, c) in contacts.iter().enumerate().filter(|(_, c)| keep(c)) {
        for i in c.bodies() {
            list[fill[i]] = k as u32;
            fill[i] += 1;
        }
    }
}
