//! A sparse Cholesky factor of a symmetric matrix of `B`×`B` blocks (faer,
//! simplicial, AMD ordering), its pattern and its solves: the Newton
//! solver's `W + εI` (a 3×3 block per contact), the split's bed matrix
//! `K = Gᵀ G` (a 3×3 block per body) and the projection's `W + κ JᵀJ` (a
//! 2×2 block per body: positions only).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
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
            CholeskySymbolicParams::default(),
        )
        .map_err(|_| ())?;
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

#[cfg(test)]
mod tests {
    use super::BlockLlt;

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
}
