//! Solving with a factor made for other statuses or geometry: an exact
//! low-rank (Woodbury) correction whose columns are computed once per row
//! and factor and reused by every later solve.
//!
//! Let `A0` be the system the factor was made for (its statuses, its
//! Jacobians, its bound rows by their own Woodbury columns) and `A` the
//! current one, both on one index space: the factor's rows, then the rows of
//! contacts it lacks (identity in `A0`). They differ only in the rows and
//! columns of a *dirty* set `D`: rows whose status changed, the rows of
//! contacts whose bodies moved, the normal rows of contacts whose bound rows
//! changed, rows of new contacts that are equations, rows of vanished
//! contacts that were. With `E` the unit columns of `D`,
//!
//! `A = A0 + E X + Y Eᵀ`, `X = (A − A0)[D, :]`, `Y = (A − A0)[¬D, D]`,
//!
//! a correction of rank `2|D|`, and by the Woodbury formula
//! `A⁻¹ b = y − Z C⁻¹ Vᵀ y` with `y = A0⁻¹ b`, `Z = A0⁻¹ [E Y]`,
//! `V = [Xᵀ E]`, `C = I + Vᵀ Z`. The columns `A0⁻¹ e_d` are fixed for the
//! factor's life; `A0⁻¹ Y e_d` follows from `A0⁻¹ (A e_d)`, one solve, redone
//! only when column `d` of `A` changes, and from `A0⁻¹ e_d` (as
//! `A0⁻¹ (A0 e_d) = e_d`). A Newton iteration that changes one status thus
//! costs one or two solves with the factor and a small dense system, not a
//! factorization.

use super::{Jac, NONE, Newton, Row};

/// A contact's Jacobian blocks on its (up to) two bodies, as the factor has them.
type FactorJac = [(usize, Jac); 2];

/// One of the two operators, `A` (current) or `A0` (the factor's).
struct Op<'a> {
    jac: &'a [[(usize, Jac); 2]],
    start: &'a [usize],
    list: &'a [u32],
    rows: &'a [[Row; 3]],
    base: &'a dyn Fn(usize) -> usize,
}

/// Cached columns of one dirty row (in the unified index space of
/// `Newton::lr_map`).
#[derive(Clone, Default)]
pub(super) struct DirtyRow {
    pub(super) u: usize,
    /// `A0⁻¹ e_u`.
    ze: Vec<f64>,
    /// Column `u` of `A` (sparse) and `A0⁻¹` of it.
    col: Vec<(usize, f64)>,
    za: Vec<f64>,
    /// Column `u` of `A` is the unit column: `za` is `ze`.
    za_is_ze: bool,
}

/// Workspace of the low-rank correction, kept for the life of a factor.
#[derive(Default)]
pub(super) struct LowRank {
    /// Rows of the factor's space (3 per contact of the factor).
    pub(super) n0: usize,
    /// Dirty rows in the order they became dirty, and each row's position
    /// in that list (or `NONE`).
    pub(super) dirty: Vec<DirtyRow>,
    pub(super) pos: Vec<usize>,
    /// Current contact → its first row in the unified space; unified
    /// contact → current contact (or `NONE`: a contact the factor had that
    /// is gone).
    pub(super) cur_u: Vec<usize>,
    pub(super) u_cur: Vec<usize>,
    /// The capacitance system's LU, and whether it is for the current
    /// dirty set and columns.
    cap: Option<faer::linalg::solvers::PartialPivLu<f64>>,
    cap_valid: bool,
    /// Scratch vector of the unified space.
    y: Vec<f64>,
    /// `K[j', j] = −(A − A0)[d', d]` over the dirty rows.
    kmat: Option<faer::Mat<f64>>,
    /// Solves with the factor so far (each column of a multi-column solve
    /// counted).
    pub(super) solves: u32,
    /// Rows of `A − A0` at the dirty rows (sparse), and solve scratch.
    xrow: Vec<Vec<(usize, f64)>>,
    buf: Vec<f64>,
    /// The current keys the space was made for.
    mapped_keys: Vec<u64>,
}

impl Newton {
    /// Unified index space for the current contacts: the factor's rows,
    /// then 3 rows per current contact the factor lacks (both key lists are
    /// sorted, so one merge matches them).
    pub(super) fn lr_map(&mut self) {
        let nf = self.keys.len();
        let lr = &mut self.lr;
        lr.n0 = 3 * nf;
        lr.cur_u.clear();
        lr.u_cur.clear();
        lr.u_cur.resize(nf, NONE);
        let mut extra = 0;
        let mut j = 0;
        for (k, &key) in self.cur_keys.iter().enumerate() {
            while j < nf && self.keys[j] < key {
                j += 1;
            }
            let k0 = if j < nf && self.keys[j] == key {
                j
            } else {
                NONE
            };
            if k0 != NONE {
                lr.cur_u.push(3 * k0);
                lr.u_cur[k0] = k;
            } else {
                lr.cur_u.push(3 * (nf + extra));
                lr.u_cur.push(k);
                extra += 1;
            }
        }
        let n = 3 * lr.u_cur.len();
        if lr.mapped_keys != self.cur_keys {
            // The rows past the factor's now belong to other contacts: their
            // dirty entries go; the factor's rows keep theirs (`A0⁻¹ e_d`
            // holds; the column of `A` is compared before each use).
            lr.mapped_keys.clone_from(&self.cur_keys);
            let n0 = lr.n0;
            lr.dirty.retain(|d| d.u < n0);
            for d in &mut lr.dirty {
                d.ze.resize(n, 0.0);
                d.col.clear();
                d.za.clear();
            }
            lr.pos.clear();
            lr.pos.resize(n, NONE);
            for (j, d) in lr.dirty.iter().enumerate() {
                lr.pos[d.u] = j;
            }
            lr.cap_valid = false;
        }
    }

    /// Marks the rows where the current system differs from the factor's.
    /// Returns `false` if there are more than `max` of them (factorize).
    pub(super) fn lr_mark(&mut self, max: usize) -> bool {
        let nu = self.lr.u_cur.len();
        let nf = self.keys.len();
        for uc in 0..nu {
            let k = self.lr.u_cur[uc];
            let base = 3 * uc;
            // The factor's rows and Jacobian blocks of the contact, if it had it.
            let (fr, fj): ([Row; 3], Option<&FactorJac>) = if uc < nf {
                (self.fact_rows[uc], Some(&self.fact_jac[uc]))
            } else {
                ([Row::Off; 3], None)
            };
            let cr = if k == NONE {
                [Row::Off; 3]
            } else {
                self.rows[k]
            };
            let moved = match (k, fj) {
                (NONE, _) | (_, None) => true,
                (k, Some(j)) => self.jac[k] != *j,
            };
            let bound = |r: &[Row; 3]| r[1..].iter().any(|x| matches!(x, Row::Bound(_)));
            let bound_changed = (bound(&cr) || bound(&fr)) && cr[1..] != fr[1..];
            for p in 0..3 {
                let eq = cr[p] == Row::Eq || fr[p] == Row::Eq;
                let dirty = if moved {
                    eq || (p == 0 && (bound(&cr) || bound(&fr)))
                } else {
                    cr[p] != fr[p] || (p == 0 && bound_changed)
                };
                if dirty && self.lr.pos[base + p] == NONE {
                    self.lr.pos[base + p] = self.lr.dirty.len();
                    self.lr.dirty.push(DirtyRow {
                        u: base + p,
                        ..Default::default()
                    });
                    self.lr.cap_valid = false;
                }
            }
        }
        self.lr.dirty.len() <= max
    }

    /// The impulse rows of contact `l` (of an operator with statuses
    /// `rows`) that unknown `q0` of `l` sets, per unit of it: an `Eq` row
    /// its own, a bound row `c` times the normal's.
    fn unit_impulse(rows: &[Row; 3], q0: usize) -> [f64; 3] {
        [0, 1, 2].map(|q| match rows[q] {
            Row::Eq if q == q0 => 1.0,
            Row::Bound(c) if q0 == 0 => c,
            _ => 0.0,
        })
    }

    /// One `W` entry's share through body `i`: row `p` of Jacobian `jk`
    /// against the generalised impulse `g` on the body.
    #[inline]
    fn through(&self, i: usize, jk: &super::Jac, p: usize, g: [f64; 3]) -> f64 {
        let pm = self.pm[i];
        (jk[p][0] * g[0] + jk[p][1] * g[1]) * pm[0] + jk[p][2] * g[2] * pm[1]
    }

    /// Sums the `(index, share)` pairs of `acc` by index, in the order they
    /// were pushed, into the entries `share / g dt + ε δ(index, u)` of an
    /// `Eq` row or column `u` (`u` always present), sorted by index.
    fn finish(&self, u: usize, acc: &mut Vec<(usize, f64)>) -> Vec<(usize, f64)> {
        acc.push((u, 0.0));
        acc.sort_by_key(|e| e.0);
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(acc.len());
        for &(v, x) in acc.iter() {
            match out.last_mut() {
                Some(last) if last.0 == v => last.1 += x,
                _ => out.push((v, 0.0 + x)),
            }
        }
        for e in &mut out {
            e.1 = e.1 / self.gdt + if e.0 == u { self.eps } else { 0.0 };
        }
        out
    }

    /// Row `p` of contact `k` of an operator (`A` or `A0`: its Jacobians,
    /// body lists and statuses; `base(l)` the unified row of contact `l`'s
    /// normal), sparse and sorted, with unified row `u`: on an `Eq` row the
    /// row of `W + εI` on the impulses the unknowns make (`Eq` rows their
    /// own, a bound row `c` times the normal's), else the unit row. One
    /// pass over the contacts of the row's bodies; an index it lacks is an
    /// exact zero.
    fn lr_row(&self, op: &Op, k: usize, p: usize, u: usize) -> Vec<(usize, f64)> {
        if op.rows[k][p] != Row::Eq {
            return vec![(u, 1.0)];
        }
        let mut acc = Vec::new();
        for (i, jk) in &op.jac[k] {
            if *i == NONE {
                continue;
            }
            for &l in &op.list[op.start[*i]..op.start[*i + 1]] {
                let l = l as usize;
                let jl = &op.jac[l].iter().find(|s| s.0 == *i).expect("listed").1;
                let b = (op.base)(l);
                for q0 in 0..3 {
                    let imp = Self::unit_impulse(&op.rows[l], q0);
                    if imp != [0.0; 3] {
                        let g = super::spread(jl, imp);
                        acc.push((b + q0, self.through(*i, jk, p, g)));
                    }
                }
            }
        }
        self.finish(u, &mut acc)
    }

    /// Row `u` (unified) of the current operator `A`.
    pub(super) fn lr_row_cur(&self, u: usize) -> Vec<(usize, f64)> {
        let k = self.lr.u_cur[u / 3];
        if k == NONE {
            return vec![(u, 1.0)];
        }
        let base = |l: usize| self.lr.cur_u[l];
        let op = Op {
            jac: &self.jac,
            start: &self.body_start,
            list: &self.body_list,
            rows: &self.rows,
            base: &base,
        };
        self.lr_row(&op, k, u % 3, u)
    }

    /// Row `u` (unified) of the factor's operator `A0` (its statuses and
    /// Jacobians, its bound rows).
    fn lr_row_fact(&self, u: usize) -> Vec<(usize, f64)> {
        let k0 = u / 3;
        if k0 >= self.keys.len() {
            return vec![(u, 1.0)];
        }
        let base = |l: usize| 3 * l;
        let op = Op {
            jac: &self.fact_jac,
            start: &self.fact_body_start,
            list: &self.fact_body_list,
            rows: &self.fact_rows,
            base: &base,
        };
        self.lr_row(&op, k0, u % 3, u)
    }

    /// Column `u` of the current operator, sparse and sorted, without its
    /// zeros: the `Eq` rows of the contacts that share a moving body with
    /// `u`'s contact (and `u` itself). One pass over those contacts.
    pub(super) fn lr_column_cur(&self, u: usize) -> Vec<(usize, f64)> {
        let k = self.lr.u_cur[u / 3];
        let own_eq = k != NONE && self.rows[k][u % 3] == Row::Eq;
        let mut col = Vec::new();
        if k != NONE {
            let imp = Self::unit_impulse(&self.rows[k], u % 3);
            if imp != [0.0; 3] {
                let mut acc = Vec::new();
                for (i, jk) in &self.jac[k] {
                    if *i == NONE {
                        continue;
                    }
                    let g = super::spread(jk, imp);
                    for &l in &self.body_list[self.body_start[*i]..self.body_start[*i + 1]] {
                        let l = l as usize;
                        let jl = &self.jac[l].iter().find(|s| s.0 == *i).expect("listed").1;
                        let b = self.lr.cur_u[l];
                        for q in 0..3 {
                            if self.rows[l][q] == Row::Eq {
                                acc.push((b + q, self.through(*i, jl, q, g)));
                            }
                        }
                    }
                }
                col = self.finish(u, &mut acc);
            }
        }
        if !own_eq {
            // Row `u` of `A` is the unit row: its entry is 1, not `W + ε`.
            match col.binary_search_by_key(&u, |e| e.0) {
                Ok(i) => col[i].1 = 1.0,
                Err(i) => col.insert(i, (u, 1.0)),
            }
        }
        col.retain(|&(_, a)| a != 0.0);
        col
    }

    /// `A0⁻¹` on the unified space: the factor on its rows, the identity on
    /// the rows of contacts it lacks.
    fn lr_a0_solve(&mut self, x: &mut [f64]) {
        let n0 = self.lr.n0;
        self.precondition_factor(&mut x[..n0]);
        self.lr.solves += 1;
    }

    /// Row `u` of `A − A0`, sparse and sorted, without its zeros.
    fn lr_diff_row(&self, u: usize) -> Vec<(usize, f64)> {
        let a = self.lr_row_cur(u);
        let a0 = self.lr_row_fact(u);
        let (mut i, mut j) = (0, 0);
        let mut out = Vec::with_capacity(a.len().max(a0.len()));
        while i < a.len() || j < a0.len() {
            let va = a.get(i).map_or(usize::MAX, |e| e.0);
            let vb = a0.get(j).map_or(usize::MAX, |e| e.0);
            let v = va.min(vb);
            let x = if va == v {
                i += 1;
                a[i - 1].1
            } else {
                0.0
            };
            let y = if vb == v {
                j += 1;
                a0[j - 1].1
            } else {
                0.0
            };
            if x - y != 0.0 {
                out.push((v, x - y));
            }
        }
        out
    }

    /// Brings every dirty row's columns up to date (the solves they need in
    /// one multi-column pass over the factor) and factorizes the
    /// capacitance matrix.
    fn lr_prepare(&mut self) -> Result<(), ()> {
        let n = 3 * self.lr.u_cur.len();
        let n0 = self.lr.n0;
        let m = self.lr.dirty.len();
        let mut changed = !self.lr.cap_valid;
        // (dirty index, whether it is the `ze` column) of each solve.
        let mut jobs: Vec<(usize, bool)> = Vec::new();
        for j in 0..m {
            let u = self.lr.dirty[j].u;
            if self.lr.dirty[j].ze.is_empty() {
                let mut ze = vec![0.0; n];
                ze[u] = 1.0;
                self.lr.dirty[j].ze = ze;
                if u < n0 {
                    jobs.push((j, true));
                }
                changed = true;
            }
            let col = self.lr_column_cur(u);
            if col != self.lr.dirty[j].col || self.lr.dirty[j].za.is_empty() {
                // A unit column (a row that is no equation now and feeds no
                // bound row): `A0⁻¹ (A e_u)` is `A0⁻¹ e_u`.
                let unit = col.len() == 1 && col[0] == (u, 1.0);
                let mut za = vec![0.0; n];
                for &(v, a) in &col {
                    za[v] = a;
                }
                self.lr.dirty[j].za = za;
                self.lr.dirty[j].za_is_ze = unit;
                if !unit && col.iter().any(|&(v, _)| v < n0) {
                    jobs.push((j, false));
                }
                self.lr.dirty[j].col = col;
                changed = true;
            }
        }
        if !jobs.is_empty() {
            let k = jobs.len();
            let mut buf = std::mem::take(&mut self.lr.buf);
            buf.clear();
            buf.resize(k * n0, 0.0);
            for (c, &(j, is_ze)) in jobs.iter().enumerate() {
                let d = &self.lr.dirty[j];
                let v = if is_ze { &d.ze } else { &d.za };
                buf[c * n0..(c + 1) * n0].copy_from_slice(&v[..n0]);
            }
            self.precondition_factor_columns(&mut buf, k);
            self.lr.solves += k as u32;
            for (c, &(j, is_ze)) in jobs.iter().enumerate() {
                let d = &mut self.lr.dirty[j];
                let v = if is_ze { &mut d.ze } else { &mut d.za };
                v[..n0].copy_from_slice(&buf[c * n0..(c + 1) * n0]);
            }
            self.lr.buf = buf;
        }
        for j in 0..m {
            if self.lr.dirty[j].za_is_ze {
                let d = &mut self.lr.dirty[j];
                d.za.clone_from(&d.ze);
            }
        }
        // Rebuilt when the dirty set or a column changed. (A row of `A` that
        // changed while every column stayed would go unseen: the residual
        // check of `Newton::lr_refined` catches any such inexact solve.)
        if !changed {
            return Ok(());
        }
        let xrow: Vec<Vec<(usize, f64)>> = (0..m)
            .map(|j| self.lr_diff_row(self.lr.dirty[j].u))
            .collect();
        let at = |row: &[(usize, f64)], v: usize| {
            row.binary_search_by_key(&v, |e| e.0)
                .map_or(0.0, |i| row[i].1)
        };
        let dot = |row: &[(usize, f64)], z: &[f64]| row.iter().map(|&(c, x)| x * z[c]).sum::<f64>();
        let d = &self.lr.dirty;
        // With ZE = A0⁻¹ E, ZA = A0⁻¹ A E and K[j', j] = −(A − A0)[d', d]:
        // ZY = ZA − E + ZE K, and C = I + Vᵀ [ZE ZY] has the blocks
        //   [I + X ZE,  X ZA − X E + X ZE K]
        //   [Eᵀ ZE,     Eᵀ ZA + Eᵀ ZE K    ].
        let kmat = faer::Mat::<f64>::from_fn(m, m, |a, b| -at(&xrow[a], d[b].u));
        let xe = faer::Mat::<f64>::from_fn(m, m, |a, b| dot(&xrow[a], &d[b].ze));
        let xa = faer::Mat::<f64>::from_fn(m, m, |a, b| dot(&xrow[a], &d[b].za));
        let xu = faer::Mat::<f64>::from_fn(m, m, |a, b| at(&xrow[a], d[b].u));
        let ee = faer::Mat::<f64>::from_fn(m, m, |a, b| d[b].ze[d[a].u]);
        let ea = faer::Mat::<f64>::from_fn(m, m, |a, b| d[b].za[d[a].u]);
        let c12 = &xa - &xu + &xe * &kmat;
        let c22 = &ea + &ee * &kmat;
        let cap = faer::Mat::<f64>::from_fn(2 * m, 2 * m, |a, b| match (a < m, b < m) {
            (true, true) => xe[(a, b)] + if a == b { 1.0 } else { 0.0 },
            (true, false) => c12[(a, b - m)],
            (false, true) => ee[(a - m, b)],
            (false, false) => c22[(a - m, b - m)],
        });
        self.lr.kmat = Some(kmat);
        self.lr.xrow = xrow;
        self.lr.cap = Some(cap.partial_piv_lu());
        self.lr.cap_valid = true;
        Ok(())
    }

    /// `x ← A⁻¹ x` (current row order) by the corrected factor.
    pub(super) fn lr_solve(&mut self, x: &mut [f64]) -> Result<(), ()> {
        self.lr_prepare()?;
        let n = 3 * self.lr.u_cur.len();
        let m = self.lr.dirty.len();
        let mut y = std::mem::take(&mut self.lr.y);
        y.clear();
        y.resize(n, 0.0);
        for (k, &u) in self.lr.cur_u.iter().enumerate() {
            y[u..u + 3].copy_from_slice(&x[3 * k..3 * k + 3]);
        }
        self.lr_a0_solve(&mut y);
        if m > 0 {
            let w = faer::Mat::<f64>::from_fn(2 * m, 1, |a, _| {
                if a < m {
                    self.lr.xrow[a].iter().map(|&(c, x)| x * y[c]).sum::<f64>()
                } else {
                    y[self.lr.dirty[a - m].u]
                }
            });
            let cap = self.lr.cap.as_ref().ok_or(())?;
            let alpha = faer::linalg::solvers::Solve::solve(cap, &w);
            // x = y − ZE α1 − ZY α2 = y − ZE (α1 + K α2) − ZA α2 + E α2,
            // with ZA = ZE on the rows that are no equation now.
            let a2 = faer::Mat::<f64>::from_fn(m, 1, |j, _| alpha[(m + j, 0)]);
            let ka2 = self.lr.kmat.as_ref().ok_or(())? * &a2;
            for j in 0..m {
                let dj = &self.lr.dirty[j];
                let a2j = a2[(j, 0)];
                let mut be = alpha[(j, 0)] + ka2[(j, 0)];
                if dj.za_is_ze {
                    be += a2j;
                } else if a2j != 0.0 {
                    for (yi, zi) in y.iter_mut().zip(&dj.za) {
                        *yi -= a2j * zi;
                    }
                }
                if be != 0.0 {
                    for (yi, zi) in y.iter_mut().zip(&dj.ze) {
                        *yi -= be * zi;
                    }
                }
                y[dj.u] += a2j;
            }
        }
        for (k, &u) in self.lr.cur_u.iter().enumerate() {
            x[3 * k..3 * k + 3].copy_from_slice(&y[u..u + 3]);
        }
        self.lr.y = y;
        Ok(())
    }
}
