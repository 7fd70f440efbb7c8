//! The Newton system of one step: its rows and matrix, the factor of the
//! bound-free part and the low-rank (Woodbury) correction for the rows at a
//! bound, and the solves with them.

use super::*;

impl Newton {
    /// `y ← A x`, the linear system of the current statuses: on the `Eq`
    /// rows `W + εI` applied to the impulses the unknowns make (a bound row
    /// `c` times its normal row's), the identity on the other rows.
    pub(super) fn apply(&mut self, x: &[f64], y: &mut [f64]) {
        let mut dq = std::mem::take(&mut self.dq);
        dq.clear();
        dq.resize(self.pm.len(), [0.0; 3]);
        self.push_impulses(&mut dq, |k| {
            [0, 1, 2].map(|q| match self.rows[k][q] {
                Row::Eq => x[3 * k + q],
                Row::Bound(c) => c * x[3 * k],
                Row::Off | Row::Pending => 0.0,
            })
        });
        for k in 0..self.jac.len() {
            let acc = self.row_velocity(k, &dq);
            for p in 0..3 {
                let idx = 3 * k + p;
                y[idx] = if self.rows[k][p] == Row::Eq {
                    acc[p] / self.gdt + self.eps * x[idx]
                } else {
                    x[idx]
                };
            }
        }
        self.dq = dq;
    }

    /// `x ← A0⁻¹ x`, `A0` the system of the factor, in its own row order:
    /// the factor, then the Woodbury correction of its bound rows.
    pub(super) fn precondition_factor(&mut self, x: &mut [f64]) {
        self.precondition_factor_columns(x, 1);
    }

    /// Per-step state: Jacobians, body lists, free velocities, targets, the
    /// warm impulses and the initial statuses.
    pub(super) fn setup(&mut self, s: &Solver, p: f64) {
        let gdt = s.params.gravity * s.params.dt;
        let law = s.params.law;
        let nb = s.v.len();
        self.pm.clear();
        self.pm
            .extend((0..nb).map(|i| [p * s.inv_m[i], p * s.inv_i[i]]));
        self.qf.clear();
        self.qf
            .extend((0..nb).map(|i| [s.vf[i].x, s.vf[i].y, s.wf[i]]));
        self.jac.clear();
        self.fr.clear();
        self.activated.clear();
        self.activated.resize(s.contacts.len(), false);
        self.dropped.clear();
        self.dropped.resize(s.contacts.len(), false);
        self.rows.clear();
        self.r.clear();
        self.target.clear();
        self.cur_keys.clear();
        self.cur_keys.extend(s.contacts.iter().map(|c| c.key));
        let mut count = vec![0usize; nb];
        for c in &s.contacts {
            let a = c.a as usize;
            let rr = c.r_roll;
            let ja = [[c.n.x, c.n.y, 0.0], [c.t.x, c.t.y, c.ra], [0.0, 0.0, rr]];
            // A fixed `a` (a held body in the split's moving part) has no
            // side: its Jacobian is absent, not multiplied by zero, so the
            // factor's record of Jacobians tells its system apart.
            let mut sides = [(NONE, ja), (NONE, [[0.0; 3]; 3])];
            if s.inv_m[a] > 0.0 {
                sides[0].0 = a;
                count[a] += 1;
            }
            if let Other::Body(j) = c.b
                && s.inv_m[j] > 0.0
            {
                let jb = [
                    [-c.n.x, -c.n.y, 0.0],
                    [-c.t.x, -c.t.y, c.rb],
                    [0.0, 0.0, -rr],
                ];
                sides[1] = (j, jb);
                count[j] += 1;
            }
            self.jac.push(sides);
            let fr = (
                c.frictional && law.mu_s > 0.0,
                c.frictional && law.has_rolling_row(),
            );
            self.fr.push(fr);
            let un = s.local_velocity(c)[0];
            // Closed: loaded last step, touching, or closing within the step.
            let closed = c.r[0] > 0.0 || c.closed || c.gap + s.params.dt * un < 0.0;
            self.rows.push(initial_rows(c, &law, closed, fr));
            self.r.push(if closed {
                [c.r[0] / p, c.r[1] / p, c.r[2] / (p * rr)]
            } else {
                [0.0; 3]
            });
            self.target.push([c.un_min / gdt, 0.0, 0.0]);
        }
        self.u.clear();
        self.u.resize(s.contacts.len(), [0.0; 3]);
        self.body_start.clear();
        self.body_start.push(0);
        let mut acc = 0;
        for &n in &count {
            acc += n;
            self.body_start.push(acc);
        }
        self.body_list.clear();
        self.body_list.resize(acc, 0);
        let mut fill = self.body_start.clone();
        for (k, sides) in self.jac.iter().enumerate() {
            for &(i, _) in sides {
                if i != NONE {
                    self.body_list[fill[i]] = k as u32;
                    fill[i] += 1;
                }
            }
        }
    }

    /// Whether the current contacts are the factor's (`same_keys`); how
    /// they map onto its rows otherwise is `lr_map`'s.
    pub(super) fn map_to_factor(&mut self) {
        self.same_keys = self.llt.analysed() && self.keys == self.cur_keys;
    }

    /// The pattern of the lower triangle of `W` (3 rows per contact; a block
    /// for every pair of contacts that share a moving body) and its symbolic
    /// Cholesky analysis with an AMD ordering.
    pub(super) fn analyse(&mut self) -> Result<(), ()> {
        let nc = self.cur_keys.len();
        let mut pairs: Vec<(u32, u32)> = (0..nc as u32).map(|k| (k, k)).collect();
        for i in 0..self.body_start.len() - 1 {
            let list = &self.body_list[self.body_start[i]..self.body_start[i + 1]];
            for (x, &k) in list.iter().enumerate() {
                for &l in &list[..x] {
                    pairs.push((k.max(l), k.min(l)));
                }
            }
        }
        self.llt.analyse_simplicial(nc, &mut pairs)?;
        self.has_factor = false;
        self.keys.clone_from(&self.cur_keys);
        self.same_keys = true;
        Ok(())
    }

    /// Body velocities of the current impulses, `q = qf + M⁻¹ Hᵀ R`, and
    /// the scaled local velocities `U = H q / (g dt)`.
    pub(super) fn velocities(&mut self, gdt: f64) {
        let mut q = std::mem::take(&mut self.q);
        q.clone_from(&self.qf);
        self.push_impulses(&mut q, |k| self.r[k]);
        for k in 0..self.jac.len() {
            let acc = self.row_velocity(k, &q);
            self.u[k] = [acc[0] / gdt, acc[1] / gdt, acc[2] / gdt];
        }
        self.q = q;
    }

    /// `q += M⁻¹ Hᵀ R` for the impulses `imp(k)` of the contacts: the one
    /// place impulses reach the bodies.
    pub(super) fn push_impulses(&self, q: &mut [[f64; 3]], imp: impl Fn(usize) -> [f64; 3]) {
        for (k, sides) in self.jac.iter().enumerate() {
            let r = imp(k);
            for (i, j) in sides {
                if *i != NONE {
                    let g = spread(j, r);
                    let pm = self.pm[*i];
                    let qi = &mut q[*i];
                    qi[0] += g[0] * pm[0];
                    qi[1] += g[1] * pm[0];
                    qi[2] += g[2] * pm[1];
                }
            }
        }
    }

    /// `H q` on contact `k`'s rows: the one place body velocities reach a
    /// contact.
    pub(super) fn row_velocity(&self, k: usize, q: &[[f64; 3]]) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for (i, j) in &self.jac[k] {
            if *i != NONE {
                let v = gather(j, q[*i]);
                for p in 0..3 {
                    acc[p] += v[p];
                }
            }
        }
        acc
    }

    /// Numeric Cholesky factorization of `S`: `W + εI` on the `Eq` rows,
    /// identity on the others.
    pub(super) fn factor(&mut self, eps: f64, gdt: f64) -> Result<(), ()> {
        let is_eq = |rows: &[[Row; 3]], k: usize, p: usize| rows[k][p] == Row::Eq;
        for &(k, l, pos) in &self.llt.blocks {
            let (k, l) = (k as usize, l as usize);
            let mut b = [[0.0; 3]; 3];
            for (i, jk) in &self.jac[k] {
                if *i == NONE {
                    continue;
                }
                for (i2, jl) in &self.jac[l] {
                    if i2 != i {
                        continue;
                    }
                    let pm = self.pm[*i];
                    let m = [pm[0] / gdt, pm[0] / gdt, pm[1] / gdt];
                    for p in 0..3 {
                        for q in 0..3 {
                            b[p][q] += jk[p][0] * m[0] * jl[q][0]
                                + jk[p][1] * m[1] * jl[q][1]
                                + jk[p][2] * m[2] * jl[q][2];
                        }
                    }
                }
            }
            for q in 0..3 {
                let p0 = if k == l { q } else { 0 };
                for p in p0..3 {
                    let idx = pos[q] + (p - p0);
                    let active = is_eq(&self.rows, k, p) && is_eq(&self.rows, l, q);
                    self.llt.values[idx] = if k == l && p == q {
                        if active { b[p][q] + eps } else { 1.0 }
                    } else if active {
                        b[p][q]
                    } else {
                        0.0
                    };
                }
            }
        }
        self.llt.factor()
    }

    /// `Z ← S⁻¹ Z` for the `k` columns of `z` (column-major, `n` rows).
    pub(super) fn solve_s_columns(&mut self, z: &mut [f64], k: usize) {
        self.llt.solve_columns(z, k);
    }

    /// `A0⁻¹` (the factor and its bound rows' Woodbury correction) on the
    /// `k` columns of `z`, column-major, in the factor's row order. With
    /// `S = Pᵀ L Lᵀ P` and the bound rows `A0 = S + U Vᵀ`, in `L`'s space
    /// (`Ũ = L⁻¹ P U`, `Ṽ = L⁻¹ P V`, `C = I + Ṽᵀ Ũ`):
    /// `A0⁻¹ b = Pᵀ L⁻ᵀ (y − Ũ C⁻¹ Ṽᵀ y)`, `y = L⁻¹ P b`. The correction
    /// touches the nonzeros of `Ũ` and `Ṽ` only, between the two
    /// triangular solves that `S⁻¹` makes anyway.
    pub(super) fn precondition_factor_columns(&mut self, z: &mut [f64], k: usize) {
        let Some(cap) = &self.cap else {
            self.solve_s_columns(z, k);
            return;
        };
        let n = z.len() / k.max(1);
        self.llt.forward_columns(z, k);
        let nb = self.bound.len();
        let rhs = faer::Mat::<f64>::from_fn(nb, k, |a, c| self.vt[a].dot(&z[c * n..(c + 1) * n]));
        let alpha = faer::linalg::solvers::Solve::solve(cap, &rhs);
        for c in 0..k {
            let col = &mut z[c * n..(c + 1) * n];
            for (j, ut) in self.ut.iter().enumerate() {
                let aj = alpha[(j, c)];
                if aj != 0.0 {
                    ut.sub_scaled(aj, col);
                }
            }
        }
        self.llt.backward_columns(z, k);
    }

    /// Woodbury columns of the bound rows, in the factor's space:
    /// `u_j = c_j W e_b` on the `Eq` rows and `v_j = e_{n_j}` (`n_j` the
    /// bound row's normal row), `L⁻¹ P u_j` and `L⁻¹ P v_j` by sparse
    /// forward solves, and the LU of `C = I + Ṽᵀ Ũ`. Returns the number of
    /// bound rows.
    pub(super) fn prepare_woodbury(&mut self, gdt: f64) -> usize {
        self.bound.clear();
        for (k, rows) in self.rows.iter().enumerate() {
            for q in 1..3 {
                if let Row::Bound(c) = rows[q] {
                    self.bound.push((3 * k + q, 3 * k, c));
                }
            }
        }
        let nb = self.bound.len();
        self.cap = None;
        if nb == 0 {
            return 0;
        }
        let mut ut = std::mem::take(&mut self.ut);
        let mut vt = std::mem::take(&mut self.vt);
        ut.resize_with(nb, Default::default);
        vt.resize_with(nb, Default::default);
        let mut u: Vec<(usize, f64)> = Vec::new();
        for j in 0..nb {
            let (row, normal, c) = self.bound[j];
            let (k, q) = (row / 3, row % 3);
            u.clear();
            for (i, jk) in &self.jac[k] {
                if *i == NONE {
                    continue;
                }
                let pm = self.pm[*i];
                // Velocity change of body i per unit impulse on row (k, q).
                let dq = [jk[q][0] * pm[0], jk[q][1] * pm[0], jk[q][2] * pm[1]];
                for &l in &self.body_list[self.body_start[*i]..self.body_start[*i + 1]] {
                    let l = l as usize;
                    let jl = self.jac[l].iter().find(|s| s.0 == *i).expect("listed").1;
                    let du = gather(&jl, dq);
                    for p in 0..3 {
                        if self.rows[l][p] == Row::Eq {
                            u.push((3 * l + p, c * du[p] / gdt));
                        }
                    }
                }
            }
            self.llt.forward_sparse(&u, &mut ut[j]);
            self.llt.forward_sparse(&[(normal, 1.0)], &mut vt[j]);
        }
        // `Ṽᵀ Ũ` by scattering each `Ũ` column once.
        let n = 3 * self.jac.len();
        let mut dense = std::mem::take(&mut self.wb_dense);
        dense.clear();
        dense.resize(n, 0.0);
        let mut cap = faer::Mat::<f64>::identity(nb, nb);
        for b in 0..nb {
            for (&i, &v) in ut[b].idx.iter().zip(&ut[b].val) {
                dense[i] = v;
            }
            for a in 0..nb {
                cap[(a, b)] += vt[a].dot(&dense);
            }
            for &i in &ut[b].idx {
                dense[i] = 0.0;
            }
        }
        self.wb_dense = dense;
        self.cap = Some(cap.partial_piv_lu());
        self.ut = ut;
        self.vt = vt;
        nb
    }

    /// `x ← A⁻¹ x` for the current statuses: with the factor and the
    /// low-rank correction of the rows where the system differs from the
    /// factor's (`lowrank.rs`) while there are at most `dirty_max` of them
    /// and the refined solve reaches `tol`; else with a new factor.
    pub(super) fn solve(
        &mut self,
        x: &mut [f64],
        sp: &SolveParams,
        rep: &mut NewtonReport,
    ) -> Result<(), ()> {
        rep.solves += 1;
        if self.has_factor && self.lr_mark(sp.dirty_max) {
            let before = self.lr.solves;
            let done = self.lr_refined(x, sp.tol);
            rep.factor_solves += self.lr.solves - before;
            if done? {
                return Ok(());
            }
        }
        // Until the new factor exists, the old one is gone.
        self.has_factor = false;
        if !self.same_keys {
            self.analyse()?;
            rep.symbolic = true;
        }
        self.factor(self.eps, self.gdt)?;
        self.prepare_woodbury(self.gdt);
        rep.factorizations += 1;
        self.fact_rows.clone_from(&self.rows);
        self.fact_jac.clone_from(&self.jac);
        self.fact_body_start.clone_from(&self.body_start);
        self.fact_body_list.clone_from(&self.body_list);
        self.has_factor = true;
        self.lr = lowrank::LowRank::default();
        self.lr_map();
        self.lr_solve(x)
    }

    /// `x ← A⁻¹ x` by the corrected factor with iterative refinement (the
    /// Woodbury formula loses digits around a nearly singular factor):
    /// corrections `x += A⁻¹ (b − A x)` until the residual is at most
    /// `tol` (or 1e-12 of `b`), checked after each of the first three (the
    /// numbers in docs/bench/solvers.* were made with this loop, which also
    /// computes a fourth correction it does not check). Returns `false`,
    /// with `x` restored to `b`, if it did not get there (factorize).
    pub(super) fn lr_refined(&mut self, x: &mut [f64], tol: f64) -> Result<bool, ()> {
        let mut b = std::mem::take(&mut self.rhs);
        b.clear();
        b.extend_from_slice(x);
        let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = tol.max(1e-12 * bn);
        self.lr_solve(x)?;
        let mut r = std::mem::take(&mut self.resid);
        r.resize(x.len(), 0.0);
        let mut ok = false;
        for _ in 0..4 {
            self.apply(x, &mut r);
            let mut worst: f64 = 0.0;
            for (ri, bi) in r.iter_mut().zip(&b) {
                *ri = bi - *ri;
                // NaN is never within the tolerance (`f64::max` drops it).
                worst = if ri.is_nan() {
                    f64::INFINITY
                } else {
                    worst.max(ri.abs())
                };
            }
            if worst <= tol {
                ok = true;
                break;
            }
            self.lr_solve(&mut r)?;
            for (xi, ri) in x.iter_mut().zip(&r) {
                *xi += ri;
            }
        }
        if !ok {
            x.copy_from_slice(&b);
        }
        self.resid = r;
        self.rhs = b;
        Ok(ok)
    }
}
