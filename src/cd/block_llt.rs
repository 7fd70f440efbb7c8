//! A sparse Cholesky factor of a symmetric matrix of `B`×`B` blocks (faer,
//! simplicial, AMD ordering), its pattern and its solves: the Newton
//! solver's `W + εI` (a 3×3 block per contact), the split's bed matrix
//! `K = Gᵀ G` (a 3×3 block per body) and the projection's `W + κ JᵀJ` (a
//! 2×2 block per body: positions only).
//!
//! A factor analysed by [`BlockLlt::analyse_simplicial`] is `A = Pᵀ L Lᵀ P`
//! with `L` stored column by column, and also solves in its own space:
//! `L⁻¹ P` on dense columns and on a sparse right-hand side (only the
//! columns of `L` on the elimination-tree paths of its nonzeros), and
//! `Pᵀ L⁻ᵀ`. The Newton solver applies its low-rank corrections there.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_lower_triangular_transpose_in_place,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

#[derive(Default)]
pub(super) struct BlockLlt<const B: usize = 3> {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// The lower triangle's values, in the pattern's order (`blocks` says
    /// where each block's columns start).
    pub(super) values: Vec<f64>,
    /// Per block of the lower triangle, sorted by column block then row
    /// block: `(row block, column block, first value index of each of its
    /// `B` columns)`. A diagonal block holds its lower triangle only.
    pub(super) blocks: Vec<(u32, u32, [usize; B])>,
    symbolic: Option<SymbolicCholesky<usize>>,
    l_values: Vec<f64>,
    mem: Option<MemBuffer>,
    /// Scratch of the solves, for `mem_cols` right-hand sides.
    mem_solve: Option<MemBuffer>,
    mem_cols: usize,
    /// Of a simplicial factor: the permutation (`fwd[i]`: the row of `A`
    /// at row `i` of `L`; `inv` its inverse), the elimination tree
    /// (`parent[j]`: the first row below the diagonal of column `j` of
    /// `L`, or `usize::MAX`), and the scratch of the solves in `L`'s space.
    fwd: Vec<usize>,
    inv: Vec<usize>,
    parent: Vec<usize>,
    scratch: Vec<f64>,
    dense: Vec<f64>,
    mark: Vec<bool>,
}

/// A sparse vector in a factor's space: its indices, ascending, and values.
#[derive(Clone, Default, Debug)]
pub(super) struct SparseVec {
    pub(super) idx: Vec<usize>,
    pub(super) val: Vec<f64>,
}

impl SparseVec {
    /// `Σ self[i] x[i]`.
    pub(super) fn dot(&self, x: &[f64]) -> f64 {
        self.idx.iter().zip(&self.val).map(|(&i, v)| v * x[i]).sum()
    }

    /// `x −= a self`.
    pub(super) fn sub_scaled(&self, a: f64, x: &mut [f64]) {
        for (&i, v) in self.idx.iter().zip(&self.val) {
            x[i] -= a * v;
        }
    }
}

impl<const B: usize> BlockLlt<B> {
    /// Whether a symbolic analysis exists.
    pub(super) fn analysed(&self) -> bool {
        self.symbolic.is_some()
    }

    /// The pattern of `n` block rows and columns with the blocks `pairs`
    /// (`(row block, column block)`, row ≥ column; every diagonal block
    /// must be among them), and its symbolic analysis. The values are zero.
    /// A pattern equal to the one analysed last keeps its analysis: the
    /// ordering and the symbolic factor depend on the pattern alone, so
    /// the factor that follows is the same to the bit.
    pub(super) fn analyse(&mut self, n: usize, pairs: &mut Vec<(u32, u32)>) -> Result<(), ()> {
        self.analyse_with(n, pairs, SupernodalThreshold::AUTO)
    }

    /// [`BlockLlt::analyse`] for a simplicial factor (never supernodal),
    /// which also solves in `L`'s space ([`BlockLlt::forward_columns`],
    /// [`BlockLlt::forward_sparse`], [`BlockLlt::backward_columns`]).
    pub(super) fn analyse_simplicial(
        &mut self,
        n: usize,
        pairs: &mut Vec<(u32, u32)>,
    ) -> Result<(), ()> {
        self.analyse_with(n, pairs, SupernodalThreshold::FORCE_SIMPLICIAL)
    }

    fn analyse_with(
        &mut self,
        n: usize,
        pairs: &mut Vec<(u32, u32)>,
        threshold: SupernodalThreshold,
    ) -> Result<(), ()> {
        // Column-major order: by column block l, then row block k.
        pairs.sort_unstable_by_key(|&(k, l)| (l, k));
        pairs.dedup();
        if self.symbolic.is_some()
            && self.col_ptr.len() == B * n + 1
            && self.blocks.len() == pairs.len()
            && self
                .blocks
                .iter()
                .zip(pairs.iter())
                .all(|(b, &(k, l))| b.0 == k && b.1 == l)
        {
            self.values.fill(0.0);
            return Ok(());
        }
        self.symbolic = None;
        self.col_ptr.clear();
        self.row_idx.clear();
        self.blocks.clear();
        self.blocks
            .extend(pairs.iter().map(|&(k, l)| (k, l, [0usize; B])));
        let mut b0 = 0;
        for l in 0..n {
            let mut b1 = b0;
            while b1 < self.blocks.len() && self.blocks[b1].1 as usize == l {
                b1 += 1;
            }
            for q in 0..B {
                self.col_ptr.push(self.row_idx.len());
                for b in &mut self.blocks[b0..b1] {
                    let k = b.0 as usize;
                    b.2[q] = self.row_idx.len();
                    let p0 = if k == l { q } else { 0 };
                    self.row_idx.extend((p0..B).map(|p| B * k + p));
                }
            }
            b0 = b1;
        }
        self.col_ptr.push(self.row_idx.len());
        self.values.clear();
        self.values.resize(self.row_idx.len(), 0.0);
        let sym =
            SymbolicSparseColMatRef::new_checked(B * n, B * n, &self.col_ptr, None, &self.row_idx);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: threshold,
                ..Default::default()
            },
        )
        .map_err(|_| ())?;
        self.fwd.clear();
        self.inv.clear();
        self.parent.clear();
        if let SymbolicCholeskyRaw::Simplicial(sym) = symbolic.raw() {
            let nn = B * n;
            match symbolic.perm() {
                Some(perm) => {
                    let (fwd, inv) = perm.arrays();
                    self.fwd.extend(fwd.iter().copied());
                    self.inv.extend(inv.iter().copied());
                }
                None => {
                    self.fwd.extend(0..nn);
                    self.inv.extend(0..nn);
                }
            }
            let (cp, ri) = (sym.col_ptr(), sym.row_idx());
            self.parent.extend((0..nn).map(|j| {
                ri[cp[j]..cp[j + 1]]
                    .iter()
                    .copied()
                    .filter(|&i| i > j)
                    .min()
                    .unwrap_or(usize::MAX)
            }));
            self.dense.clear();
            self.dense.resize(nn, 0.0);
            self.mark.clear();
            self.mark.resize(nn, false);
        }
        self.l_values.clear();
        self.l_values.resize(symbolic.len_val(), 0.0);
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        self.mem = Some(MemBuffer::try_new(req).map_err(|_| ())?);
        self.symbolic = Some(symbolic);
        self.mem_cols = 0;
        Ok(())
    }

    /// The index in `blocks` of block `(k, l)`, `k ≥ l`, if in the pattern.
    pub(super) fn block(&self, k: u32, l: u32) -> Option<usize> {
        self.blocks
            .binary_search_by_key(&(l, k), |b| (b.1, b.0))
            .ok()
    }

    /// The numeric factorization of `values`; fails on a matrix that is not
    /// positive definite.
    pub(super) fn factor(&mut self) -> Result<(), ()> {
        let symbolic = self.symbolic.as_ref().ok_or(())?;
        let n = self.col_ptr.len() - 1;
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let a = SparseColMatRef::new(sym, &self.values);
        let mem = self.mem.as_mut().ok_or(())?;
        symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(mem),
                Default::default(),
            )
            .map_err(|_| ())?;
        Ok(())
    }

    /// `Z ← A⁻¹ Z` for the `k` columns of `z` (column-major).
    pub(super) fn solve_columns(&mut self, z: &mut [f64], k: usize) {
        let symbolic = self.symbolic.as_ref().expect("factorized");
        if self.mem_cols < k {
            let req = symbolic.solve_in_place_scratch::<f64>(k, Par::Seq);
            self.mem_solve = Some(MemBuffer::new(req));
            self.mem_cols = k;
        }
        let llt = LltRef::new(symbolic, &self.l_values);
        let n = z.len() / k.max(1);
        let mem = self.mem_solve.as_mut().expect("allocated above");
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(z, n, k),
            Par::Seq,
            MemStack::new(mem),
        );
    }
}

impl<const B: usize> BlockLlt<B> {
    /// `L`, of a simplicial factor.
    fn l(&self) -> SparseColMatRef<'_, usize, f64> {
        let symbolic = self.symbolic.as_ref().expect("factorized");
        match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(sym) => {
                SparseColMatRef::new(sym.factor(), &self.l_values)
            }
            SymbolicCholeskyRaw::Supernodal(_) => panic!("analyse_simplicial makes the factor"),
        }
    }

    /// `Z ← L⁻¹ P Z` for the `k` columns of `z` (column-major): rows of
    /// `A` in, rows of `L` out.
    pub(super) fn forward_columns(&mut self, z: &mut [f64], k: usize) {
        let n = self.fwd.len();
        let mut t = std::mem::take(&mut self.scratch);
        t.clear();
        t.resize(n * k, 0.0);
        for c in 0..k {
            let (src, dst) = (&z[c * n..(c + 1) * n], &mut t[c * n..(c + 1) * n]);
            for (d, &f) in dst.iter_mut().zip(&self.fwd) {
                *d = src[f];
            }
        }
        solve_lower_triangular_in_place(
            self.l(),
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut t, n, k),
            Par::Seq,
        );
        z.copy_from_slice(&t);
        self.scratch = t;
    }

    /// `Z ← Pᵀ L⁻ᵀ Z` for the `k` columns of `z`: rows of `L` in, rows of
    /// `A` out. After [`BlockLlt::forward_columns`], the solve with `A`.
    pub(super) fn backward_columns(&mut self, z: &mut [f64], k: usize) {
        let n = self.fwd.len();
        let mut t = std::mem::take(&mut self.scratch);
        t.clear();
        t.extend_from_slice(z);
        solve_lower_triangular_transpose_in_place(
            self.l(),
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut t, n, k),
            Par::Seq,
        );
        for c in 0..k {
            let (src, dst) = (&t[c * n..(c + 1) * n], &mut z[c * n..(c + 1) * n]);
            for (d, &i) in dst.iter_mut().zip(&self.inv) {
                *d = src[i];
            }
        }
        self.scratch = t;
    }

    /// `L⁻¹ P b` for a sparse `b` (`(row of A, value)`, rows may repeat:
    /// their values add): only the columns of `L` on the elimination-tree
    /// paths from `b`'s rows to the root are visited, in ascending order
    /// (a topological order: a column's parent comes after it).
    pub(super) fn forward_sparse(&mut self, b: &[(usize, f64)], out: &mut SparseVec) {
        out.idx.clear();
        out.val.clear();
        for &(r, _) in b {
            let mut j = self.inv[r];
            while j != usize::MAX && !self.mark[j] {
                self.mark[j] = true;
                out.idx.push(j);
                j = self.parent[j];
            }
        }
        out.idx.sort_unstable();
        for &(r, v) in b {
            self.dense[self.inv[r]] += v;
        }
        let symbolic = self.symbolic.as_ref().expect("factorized");
        let SymbolicCholeskyRaw::Simplicial(sym) = symbolic.raw() else {
            panic!("analyse_simplicial makes the factor");
        };
        let (cp, ri) = (sym.col_ptr(), sym.row_idx());
        let x = &mut self.dense;
        for &j in &out.idx {
            // The diagonal is the first entry of its column.
            let xj = x[j] / self.l_values[cp[j]];
            x[j] = xj;
            if xj != 0.0 {
                for p in cp[j] + 1..cp[j + 1] {
                    x[ri[p]] -= self.l_values[p] * xj;
                }
            }
        }
        out.val.extend(out.idx.iter().map(|&j| x[j]));
        for &j in &out.idx {
            x[j] = 0.0;
            self.mark[j] = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BlockLlt, SparseVec};

    /// Fills `llt`'s pattern with a diagonally dominant matrix (a value per
    /// entry from its position), factors it and solves for `b`.
    fn solve(llt: &mut BlockLlt, b: &[f64]) -> Vec<f64> {
        let blocks = llt.blocks.clone();
        for (k, l, cols) in blocks {
            for (q, &start) in cols.iter().enumerate() {
                let p0 = if k == l { q } else { 0 };
                for p in p0..3 {
                    let v = if k == l && p == q {
                        20.0 + k as f64
                    } else {
                        0.1 * (1 + 3 * k as usize + p + 7 * (3 * l as usize + q)) as f64 / 50.0
                    };
                    llt.values[start + p - p0] = v;
                }
            }
        }
        llt.factor().expect("positive definite");
        let mut x = b.to_vec();
        llt.solve_columns(&mut x, 1);
        x
    }

    #[test]
    fn a_pattern_analysed_again_gives_the_same_factor_to_the_bit() {
        let b: Vec<f64> = (0..12).map(|i| 1.0 + (i as f64).sin()).collect();
        let chain = || vec![(0, 0), (1, 1), (2, 2), (3, 3), (1, 0), (2, 1), (3, 2)];
        // A star: the same size and number of blocks, another pattern.
        let star = || vec![(0, 0), (1, 1), (2, 2), (3, 3), (1, 0), (2, 0), (3, 0)];
        let mut fresh = BlockLlt::default();
        fresh.analyse(4, &mut chain()).unwrap();
        let x_chain = solve(&mut fresh, &b);
        let mut fresh = BlockLlt::default();
        fresh.analyse(4, &mut star()).unwrap();
        let x_star = solve(&mut fresh, &b);
        assert_ne!(x_chain, x_star, "the two patterns must give two systems");
        // One factor reused: chain, chain again (kept), star (analysed
        // anew), chain (anew): each solve is a fresh factor's, bit for bit,
        // and the values start at zero each time.
        let mut llt = BlockLlt::default();
        for (pairs, want) in [
            (chain(), &x_chain),
            (chain(), &x_chain),
            (star(), &x_star),
            (chain(), &x_chain),
        ] {
            let mut pairs = pairs;
            llt.analyse(4, &mut pairs).unwrap();
            assert!(llt.values.iter().all(|&v| v == 0.0));
            let x = solve(&mut llt, &b);
            assert_eq!(
                x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    /// In `L`'s space: a sparse right-hand side's forward solve is the
    /// dense one's, its nonzeros only on the elimination-tree paths of its
    /// rows; the forward then the backward solve is the solve, on several
    /// columns at once.
    #[test]
    fn solves_in_the_factors_space_compose_to_the_solve() {
        let mut pairs = vec![
            (1, 0),
            (2, 0),
            (3, 1),
            (4, 2),
            (5, 4),
            (6, 0),
            (7, 5),
            (7, 3),
            (9, 8),
        ];
        pairs.extend((0..10).map(|k| (k, k)));
        let mut llt = BlockLlt::default();
        llt.analyse_simplicial(10, &mut pairs).unwrap();
        let n = 30;
        let b: Vec<f64> = (0..2 * n).map(|i| 1.0 + (i as f64).sin()).collect();
        let x1 = solve(&mut llt, &b[..n]);
        let x2 = solve(&mut llt, &b[n..]);
        let mut z = b.clone();
        llt.forward_columns(&mut z, 2);
        llt.backward_columns(&mut z, 2);
        for (got, want) in z.iter().zip(x1.iter().chain(&x2)) {
            assert!(
                (got - want).abs() <= 1e-14 * want.abs().max(1.0),
                "{got} {want}"
            );
        }
        // Rows 4 and 25 (blocks 1 and 8, of the two components of the
        // pattern), one of them twice: 4 gets 0.5 + 1.5.
        let sparse = [(4, 0.5), (25, -1.0), (4, 1.5)];
        let mut dense = vec![0.0; n];
        dense[4] = 2.0;
        dense[25] = -1.0;
        llt.forward_columns(&mut dense, 1);
        let mut sv = SparseVec::default();
        llt.forward_sparse(&sparse, &mut sv);
        assert!(sv.idx.windows(2).all(|w| w[0] < w[1]), "ascending");
        assert!(sv.idx.len() < n - 3, "reach {} of {n}", sv.idx.len());
        let mut scattered = vec![0.0; n];
        for (&i, &v) in sv.idx.iter().zip(&sv.val) {
            scattered[i] = v;
        }
        for (i, (got, want)) in scattered.iter().zip(&dense).enumerate() {
            assert!((got - want).abs() <= 1e-14, "row {i}: {got} {want}");
        }
        assert!(dense.iter().filter(|v| **v != 0.0).count() > 3);
        // The scratch is clean: the same solve again gives the same bits.
        let mut again = SparseVec::default();
        llt.forward_sparse(&sparse, &mut again);
        assert_eq!((&sv.idx, &sv.val), (&again.idx, &again.val));
    }
}
