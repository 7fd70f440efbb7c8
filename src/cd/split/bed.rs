//! The bed of the split (`split.rs`): its least-norm correction, the
//! active set that keeps it admissible, the factor of its `K = Gᵀ G` and
//! the conjugate gradients preconditioned by it.

use super::super::block_llt::BlockLlt;
use super::super::contact::Interaction;
use super::super::{Solver, StepStats};
use super::{NONE, Split};
use crate::world::bed::Other;

/// Corrections of the bed, each after dropping or tying the contacts the
/// last made inadmissible, before the split gives up on a step.
const BED_PASSES: usize = 4;

/// A rolling row within this share of its bound is tied to it.
const TIE_SHARE: f64 = 1e-9;

/// Conjugate-gradient iterations of one bed correction before the factor
/// is made anew.
const BED_CG: usize = 12;

/// The factor of the bed's `K = Gᵀ G` and what it was made for.
#[derive(Default)]
pub(super) struct BedFactor {
    /// The held bodies: the factor's, and this step's.
    bodies: Vec<u32>,
    cur_bodies: Vec<u32>,
    /// This step's bed contacts: index in `contacts`, tie.
    contacts: Vec<(u32, i8)>,
    /// Per body: its first unknown (3 per held body), or `NONE`.
    dof: Vec<usize>,
    /// The factor of `K` (a block per held body).
    llt: BlockLlt,
    /// Whether the factor exists (a singular `K`, a bed that cannot hold a
    /// body, leaves none until the bed changes).
    ok: bool,
    rhs: Vec<f64>,
    /// This step's bed contacts' impulses before the correction, and the
    /// contacts the last pass dropped or tied.
    base: Vec<[f64; 3]>,
    changed: Vec<u32>,
    /// This pass's rows and unknowns per bed contact; the CG solution.
    rows: Vec<([Option<Rows>; 2], [usize; 2])>,
    y: Vec<f64>,
    /// What the symbolic analysis was made for: the held bodies, the
    /// contacts (sorted keys) and, per contact, its blocks in `blocks`
    /// (its bodies' diagonal blocks and the one between them in `llt`'s
    /// blocks; `NONE` for a
    /// fixed body); per block `(row block, column block, first value
    /// index of each of its columns)`.
    sym_bodies: Vec<u32>,
    sym_keys: Vec<u64>,
    sym_slots: Vec<[usize; 3]>,
}

/// A bed contact's rows on one body, in scaled units: rows the contact's
/// unknowns (`Rn`, `Rt`, `M/r_roll`, in `m g dt`; a tied contact has no
/// third), columns the body's `(vx, vy, r ω)`. `None` for a fixed body.
type Rows = [[f64; 3]; 3];

/// `rows.0`, `rows.1`: whether the contact has a tangential and a rolling
/// row (the rows it lacks are zero: their impulses stay zero).
fn bed_rows(
    c: &Interaction,
    rows: (bool, bool),
    tie: f64,
    a_moves: bool,
    b_moves: bool,
) -> [Option<Rows>; 2] {
    let rr = c.r_roll;
    let side = |s: f64, r: f64| -> Rows {
        let n = [s * c.n.x, s * c.n.y, 0.0];
        let roll = if rows.1 {
            [0.0, 0.0, s * rr / r]
        } else {
            [0.0; 3]
        };
        [
            [n[0], n[1], tie * roll[2]],
            if rows.0 {
                [s * c.t.x, s * c.t.y, 1.0]
            } else {
                [0.0; 3]
            },
            if tie != 0.0 { [0.0; 3] } else { roll },
        ]
    };
    [
        a_moves.then(|| side(1.0, c.ra)),
        b_moves.then(|| side(-1.0, c.rb)),
    ]
}

/// `c` of a tied row (`M/r_roll = c Rn`, `c = ±μr`), 0 for one not tied
/// (also where `μr = ∞`: no bound).
fn tie_coefficient(tie: i8, mu: f64) -> f64 {
    if tie == 0 { 0.0 } else { f64::from(tie) * mu }
}

/// `G_k y`: a bed contact's unknowns from body unknowns `y`.
fn gather(rows: &[Option<Rows>; 2], dofs: &[usize; 2], y: &[f64]) -> [f64; 3] {
    let mut z = [0.0; 3];
    for (side, &d) in rows.iter().zip(dofs) {
        if let Some(rw) = side {
            for q in 0..3 {
                z[q] += rw[q][0] * y[d] + rw[q][1] * y[d + 1] + rw[q][2] * y[d + 2];
            }
        }
    }
    z
}

impl BedFactor {
    /// `out = K x` on this pass's rows.
    fn apply_k(&self, x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (rows, dofs) in &self.rows {
            let z = gather(rows, dofs, x);
            for (side, &d) in rows.iter().zip(dofs) {
                if let Some(rw) = side {
                    for col in 0..3 {
                        out[d + col] += rw[0][col] * z[0] + rw[1][col] * z[1] + rw[2][col] * z[2];
                    }
                }
            }
        }
    }

    /// `x ← K0⁻¹ x` with the factor.
    fn precondition(&mut self, x: &mut [f64]) {
        self.llt.solve_columns(x, 1);
    }

    /// `K y = rhs` by preconditioned conjugate gradients into `y`, to a
    /// relative residual of 1e-12; `false` past `BED_CG` iterations.
    fn cg(&mut self, n: usize) -> bool {
        let mut r = std::mem::take(&mut self.rhs);
        let mut z = r.clone();
        self.y.clear();
        self.y.resize(n, 0.0);
        let norm0 = r.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut ok = norm0 == 0.0;
        self.precondition(&mut z);
        let mut d = z.clone();
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let mut kd = vec![0.0; n];
        for _ in 0..BED_CG {
            if ok {
                break;
            }
            self.apply_k(&d, &mut kd);
            let dkd: f64 = d.iter().zip(&kd).map(|(a, b)| a * b).sum();
            if dkd.is_nan() || dkd <= 0.0 {
                break;
            }
            let alpha = rz / dkd;
            for i in 0..n {
                self.y[i] += alpha * d[i];
                r[i] -= alpha * kd[i];
            }
            if r.iter().map(|x| x * x).sum::<f64>().sqrt() <= 1e-12 * norm0 {
                ok = true;
                break;
            }
            z.clone_from(&r);
            self.precondition(&mut z);
            let rz1: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let beta = rz1 / rz;
            rz = rz1;
            for i in 0..n {
                d[i] = z[i] + beta * d[i];
            }
        }
        self.rhs = r;
        ok
    }
}

impl Solver {
    /// Balances the held bed by the least-norm correction of its loaded
    /// contacts' impulses, as an active set: a contact the correction would
    /// leave in tension is dropped (its impulse zero), a rolling row it
    /// would push past its bound is tied to it, and the correction is made
    /// again from last step's impulses (at most `BED_PASSES` times). Each
    /// correction is up to three solves with the factor, each on the
    /// imbalance the last left. Where the bed cannot be balanced so, the
    /// bodies of the contacts the last pass dropped or tied join the moving
    /// part (`Err(true)`); with none, `Err(false)`.
    pub(super) fn correct_bed(
        &mut self,
        sp: &mut Split,
        radius: &[f64],
        tol: f64,
        out: &mut StepStats,
    ) -> Result<(), bool> {
        let law = self.params.law;
        let p = self.params.impulse_scale;
        let bf = &mut sp.bed;
        bf.contacts.clear();
        bf.base.clear();
        for (k, c) in self.contacts.iter().enumerate() {
            if c.r[0] <= 0.0 || !sp.held[c.a as usize] {
                continue;
            }
            if matches!(c.b, Other::Body(j) if !sp.held[j]) {
                continue;
            }
            bf.contacts.push((k as u32, self.tie(c)));
            bf.base.push(c.r);
        }
        bf.cur_bodies.clear();
        bf.cur_bodies.extend(
            (0..self.v.len() as u32)
                .filter(|&i| sp.held[i as usize] && self.inv_m[i as usize] > 0.0),
        );
        if bf.cur_bodies.is_empty() {
            return Ok(());
        }
        bf.changed.clear();
        for _pass in 0..BED_PASSES {
            // The factor is made anew for other bodies, and for other
            // contacts, ties or geometry only when conjugate gradients with
            // it do not converge.
            let mut fresh = false;
            if bf.bodies != bf.cur_bodies || !bf.ok {
                bf.bodies.clone_from(&bf.cur_bodies);
                bf.ok = self.factor_bed(bf).is_ok();
                out.bed_factorizations += 1;
                fresh = true;
            }
            let mut balanced = false;
            while bf.ok {
                self.bed_system(bf);
                // From last step's impulses.
                for (&(k, _), r) in bf.contacts.iter().zip(&bf.base) {
                    self.contacts[k as usize].r = *r;
                }
                self.recompute_velocities();
                balanced = self.balance_bed(bf, radius, tol);
                if balanced || fresh {
                    break;
                }
                bf.ok = self.factor_bed(bf).is_ok();
                out.bed_factorizations += 1;
                fresh = true;
            }
            if !balanced {
                return Err(self.demote(&mut sp.demoted, &bf.changed));
            }
            // Admissible? Drop contacts in tension, tie rolling rows past
            // their bound, and correct again.
            bf.changed.clear();
            let mut x = 0;
            while x < bf.contacts.len() {
                let (k, tie) = bf.contacts[x];
                let c = self.contacts[k as usize];
                if c.r[0] < -1e-9 * p {
                    bf.contacts.remove(x);
                    bf.base.remove(x);
                    self.contacts[k as usize].r = [0.0; 3];
                    bf.changed.push(k);
                    continue;
                }
                let bound = law.mu_r * c.r_roll * c.r[0];
                if tie == 0 && self.bed_row_kinds(&c).1 && c.r[2].abs() > bound * (1.0 + 1e-12) {
                    bf.contacts[x].1 = if c.r[2] > 0.0 { 1 } else { -1 };
                    bf.changed.push(k);
                }
                x += 1;
            }
            if bf.changed.is_empty() {
                return Ok(());
            }
        }
        Err(self.demote(&mut sp.demoted, &sp.bed.changed))
    }

    /// The rows of this pass's bed contacts, and their bodies' unknowns.
    pub(super) fn bed_system(&self, bf: &mut BedFactor) {
        let mu = self.params.law.mu_r;
        bf.rows.clear();
        for &(k, tie) in &bf.contacts {
            let c = &self.contacts[k as usize];
            let moves = |i: usize| i != NONE && self.inv_m[i] > 0.0;
            let jb = match c.b {
                Other::Body(j) => j,
                Other::Floor => NONE,
            };
            let a = c.a as usize;
            let rows = bed_rows(
                c,
                self.bed_row_kinds(c),
                tie_coefficient(tie, mu),
                moves(a),
                moves(jb),
            );
            let dofs = [bf.dof[a], if moves(jb) { bf.dof[jb] } else { NONE }];
            bf.rows.push((rows, dofs));
        }
    }

    /// Stops every held body (to 1e-3 of `tol`): up to two corrections,
    /// each `ΔR = G y` with `K y = f` (`f` the imbalance left) solved by
    /// conjugate gradients on this pass's `K = Gᵀ G`, preconditioned by the
    /// factor — exact in one iteration when the factor is this pass's, in
    /// a few when it was made for other ties, for contacts since unloaded
    /// or for a geometry since moved a little. `false` if that does not
    /// converge in `BED_CG` iterations.
    pub(super) fn balance_bed(&mut self, bf: &mut BedFactor, radius: &[f64], tol: f64) -> bool {
        let p = self.params.impulse_scale;
        let mu = self.params.law.mu_r;
        let n = 3 * bf.bodies.len();
        for round in 0..=2 {
            // The imbalance, as the generalised impulse that stops each
            // held body: −(m vx, m vy, I ω / r), scaled by m g dt.
            bf.rhs.clear();
            bf.rhs.resize(n, 0.0);
            let mut worst: f64 = 0.0;
            for (x, &i) in bf.bodies.iter().enumerate() {
                let i = i as usize;
                let (m, inertia, r) = (1.0 / self.inv_m[i], 1.0 / self.inv_i[i], radius[i]);
                bf.rhs[3 * x] = -m * self.v[i].x / p;
                bf.rhs[3 * x + 1] = -m * self.v[i].y / p;
                bf.rhs[3 * x + 2] = -inertia * self.omega[i] / (r * p);
                worst = worst.max(self.v[i].length() + r * self.omega[i].abs());
            }
            if worst <= 1e-3 * tol {
                return true;
            }
            if round == 2 || !bf.cg(n) {
                break;
            }
            for (&(k, tie), (rows, dofs)) in bf.contacts.iter().zip(&bf.rows) {
                let c = self.contacts[k as usize];
                let z = gather(rows, dofs, &bf.y);
                let dm = if tie != 0 {
                    tie_coefficient(tie, mu) * z[0]
                } else {
                    z[2]
                };
                let d = [p * z[0], p * z[1], p * c.r_roll * dm];
                self.contacts[k as usize].r = [c.r[0] + d[0], c.r[1] + d[1], c.r[2] + d[2]];
                self.apply(&c, d);
            }
        }
        false
    }

    /// The tie of a loaded contact: the sign of its torque if its rolling
    /// row is at its bound (to a relative 1e-9), else 0.
    pub(super) fn tie(&self, c: &Interaction) -> i8 {
        let law = &self.params.law;
        let bound = law.mu_r * c.r_roll * c.r[0];
        if law.mu_r.is_finite()
            && self.bed_row_kinds(c).1
            && c.r[2].abs() >= (1.0 - TIE_SHARE) * bound
        {
            if c.r[2] > 0.0 { 1 } else { -1 }
        } else {
            0
        }
    }

    /// Whether contact `c` has a tangential and a rolling row in this step
    /// (the Newton solver's rule).
    pub(super) fn bed_row_kinds(&self, c: &Interaction) -> (bool, bool) {
        let law = &self.params.law;
        (
            c.frictional && law.mu_s > 0.0,
            c.frictional && law.has_rolling_row(),
        )
    }

    /// Numeric Cholesky factorization of the bed's `K = Gᵀ G` (3 unknowns
    /// per held body), after its symbolic analysis if the bodies changed or
    /// a contact is new to it (contacts that unloaded keep their place in
    /// the pattern, with zeros).
    pub(super) fn factor_bed(&self, bf: &mut BedFactor) -> Result<(), ()> {
        let mut j = 0;
        let known = bf.sym_bodies == bf.bodies
            && bf.llt.analysed()
            && bf.contacts.iter().all(|&(k, _)| {
                let key = self.contacts[k as usize].key;
                while j < bf.sym_keys.len() && bf.sym_keys[j] < key {
                    j += 1;
                }
                j < bf.sym_keys.len() && bf.sym_keys[j] == key
            });
        if !known {
            self.analyse_bed(bf)?;
        }
        let mu = self.params.law.mu_r;
        bf.llt.values.fill(0.0);
        let mut j = 0;
        for &(k, tie) in &bf.contacts {
            let c = &self.contacts[k as usize];
            while bf.sym_keys[j] < c.key {
                j += 1;
            }
            let slots = bf.sym_slots[j];
            let a = c.a as usize;
            let jb = match c.b {
                Other::Body(j) => j,
                Other::Floor => NONE,
            };
            let moves = |i: usize| i != NONE && self.inv_m[i] > 0.0;
            let rows = bed_rows(
                c,
                self.bed_row_kinds(c),
                tie_coefficient(tie, mu),
                moves(a),
                moves(jb),
            );
            let dofs = [bf.dof[a], if jb == NONE { NONE } else { bf.dof[jb] }];
            // (s, t, slot): the two diagonal blocks and the one below it.
            let off = if dofs[1] != NONE && dofs[1] > dofs[0] {
                (1, 0)
            } else {
                (0, 1)
            };
            for (s, t, slot) in [(0, 0, slots[0]), (1, 1, slots[1]), (off.0, off.1, slots[2])] {
                let (Some(rs), Some(rt)) = (&rows[s], &rows[t]) else {
                    continue;
                };
                let pos = bf.llt.blocks[slot].2;
                let diag = s == t;
                for q in 0..3 {
                    let p0 = if diag { q } else { 0 };
                    for p in p0..3 {
                        let v: f64 = (0..3).map(|x| rs[x][p] * rt[x][q]).sum();
                        bf.llt.values[pos[q] + (p - p0)] += v;
                    }
                }
            }
        }
        bf.llt.factor()
    }

    /// The pattern of the bed's `K` (a 3×3 block per held body and per pair
    /// of held bodies in contact) and its symbolic Cholesky analysis with an
    /// AMD ordering.
    pub(super) fn analyse_bed(&self, bf: &mut BedFactor) -> Result<(), ()> {
        bf.sym_bodies.clear();
        let nb = self.v.len();
        bf.dof.clear();
        bf.dof.resize(nb, NONE);
        for (x, &i) in bf.bodies.iter().enumerate() {
            bf.dof[i as usize] = 3 * x;
        }
        let block = |i: usize| if i == NONE { NONE } else { bf.dof[i] / 3 };
        let nx = bf.bodies.len();
        let mut pairs: Vec<(u32, u32)> = (0..nx as u32).map(|x| (x, x)).collect();
        let mut ends = Vec::with_capacity(bf.contacts.len());
        for &(k, _) in &bf.contacts {
            let c = &self.contacts[k as usize];
            let xa = block(c.a as usize);
            let xb = match c.b {
                Other::Body(j) if self.inv_m[j] > 0.0 => block(j),
                _ => NONE,
            };
            if xb != NONE {
                pairs.push((xa.max(xb) as u32, xa.min(xb) as u32));
            }
            ends.push((xa as u32, xb));
        }
        bf.llt.analyse(nx, &mut pairs)?;
        let find = |k: u32, l: u32| bf.llt.block(k, l).expect("in the pattern");
        bf.sym_keys.clear();
        bf.sym_slots.clear();
        for (&(k, _), &(xa, xb)) in bf.contacts.iter().zip(&ends) {
            bf.sym_keys.push(self.contacts[k as usize].key);
            let (db, off) = if xb == NONE {
                (NONE, NONE)
            } else {
                let xb = xb as u32;
                (find(xb, xb), find(xa.max(xb), xa.min(xb)))
            };
            bf.sym_slots.push([find(xa, xa), db, off]);
        }
        bf.sym_bodies.clone_from(&bf.bodies);
        Ok(())
    }
}
