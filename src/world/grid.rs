//! Uniform cell grid over the box, periodic in x and open upward, so that
//! neighbour queries cost O(1) per disk and the whole run stays O(N).
//!
//! Cells are square with side `h ≥ min_cell`, chosen so that an integer number
//! of columns tiles the periodic width exactly. Rows are added as the bed grows.
//! A query reports each (body, image) pair once: the image is the x shift (a
//! multiple of the width) that brings the stored body next to the query point,
//! so a narrow box where a disk meets two images of the same neighbour is
//! handled correctly instead of by a minimum-image guess.
//!
//! The grid also keeps, per column, the highest disk centre stored in it: the
//! local surface height used to release disks close above the bed.

use glam::DVec2;

#[derive(Clone, Debug)]
pub struct Grid {
    width: f64,
    h: f64,
    ncols: usize,
    cells: Vec<Vec<u32>>,
    col_top: Vec<f64>,
}

impl Grid {
    /// A grid for a box of `width` with cells at least `min_cell` wide.
    pub fn new(width: f64, min_cell: f64) -> Self {
        let ncols = ((width / min_cell).floor() as usize).max(1);
        Grid {
            width,
            h: width / ncols as f64,
            ncols,
            cells: Vec::new(),
            col_top: vec![f64::NEG_INFINITY; ncols],
        }
    }

    pub fn cell_size(&self) -> f64 {
        self.h
    }

    pub fn ncols(&self) -> usize {
        self.ncols
    }

    pub fn nrows(&self) -> usize {
        self.cells.len() / self.ncols
    }

    #[inline]
    fn col_of(&self, x: f64) -> usize {
        ((x / self.h) as usize).min(self.ncols - 1)
    }

    #[inline]
    fn row_of(&self, y: f64) -> usize {
        if y <= 0.0 { 0 } else { (y / self.h) as usize }
    }

    /// Stores `body` at `pos` (x already wrapped into `[0, width)`).
    pub fn insert(&mut self, body: u32, pos: DVec2) {
        let c = self.col_of(pos.x);
        let r = self.row_of(pos.y);
        let need = (r + 1) * self.ncols;
        if self.cells.len() < need {
            self.cells.resize_with(need, Vec::new);
        }
        self.cells[r * self.ncols + c].push(body);
        if pos.y > self.col_top[c] {
            self.col_top[c] = pos.y;
        }
    }

    /// Empties every cell, keeping allocations (for a solver that moves disks).
    pub fn clear(&mut self) {
        for cell in &mut self.cells {
            cell.clear();
        }
        self.col_top.fill(f64::NEG_INFINITY);
    }

    /// Highest stored centre among columns overlapping `[x_lo, x_hi]`
    /// (unwrapped coordinates), or −∞ when they are empty.
    pub fn top_in(&self, x_lo: f64, x_hi: f64) -> f64 {
        let (c0, c1) = self.col_range(x_lo, x_hi);
        let mut top = f64::NEG_INFINITY;
        for cx in c0..=c1 {
            top = top.max(self.col_top[cx.rem_euclid(self.ncols as i64) as usize]);
        }
        top
    }

    #[inline]
    fn col_range(&self, x_lo: f64, x_hi: f64) -> (i64, i64) {
        let c0 = (x_lo / self.h).floor() as i64;
        let c1 = (x_hi / self.h).floor() as i64;
        // Never visit more than one full period plus the ends: beyond that a
        // query would see the same image twice.
        (c0, c1.min(c0 + 2 * self.ncols as i64))
    }

    /// Calls `f(body, shift)` for every body stored in a cell of row `row`
    /// overlapping `[x_lo, x_hi]`; the body's image near the query is at
    /// `pos + (shift, 0)`.
    #[inline]
    pub fn for_each_in_row(&self, row: usize, x_lo: f64, x_hi: f64, mut f: impl FnMut(u32, f64)) {
        if row >= self.nrows() {
            return;
        }
        let (c0, c1) = self.col_range(x_lo, x_hi);
        let n = self.ncols as i64;
        for cx in c0..=c1 {
            let col = cx.rem_euclid(n);
            let shift = self.width * ((cx - col) / n) as f64;
            for &b in &self.cells[row * self.ncols + col as usize] {
                f(b, shift);
            }
        }
    }

    /// Calls `f(body, shift)` for every body in a cell overlapping the square
    /// of half-side `radius` around `p`. Callers test the exact distance.
    #[inline]
    pub fn for_each_near(&self, p: DVec2, radius: f64, mut f: impl FnMut(u32, f64)) {
        if self.cells.is_empty() {
            return;
        }
        let r0 = self.row_of(p.y - radius);
        let r1 = self.row_of(p.y + radius).min(self.nrows() - 1);
        for row in r0..=r1 {
            self.for_each_in_row(row, p.x - radius, p.x + radius, &mut f);
        }
    }

    /// Row index containing height `y`.
    pub fn row_index(&self, y: f64) -> usize {
        self.row_of(y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_reports_periodic_image_with_its_shift() {
        let mut g = Grid::new(10.0, 1.0);
        g.insert(7, DVec2::new(9.8, 0.5));
        let mut seen = Vec::new();
        g.for_each_near(DVec2::new(0.1, 0.5), 1.0, |b, s| seen.push((b, s)));
        assert_eq!(seen, vec![(7, -10.0)]);
    }

    #[test]
    fn narrow_box_reports_both_images_once_each() {
        // Width 2, cell 1: a query of radius 1.5 spans more than a period.
        let mut g = Grid::new(2.0, 1.0);
        g.insert(0, DVec2::new(0.5, 0.5));
        let mut seen = Vec::new();
        g.for_each_near(DVec2::new(1.5, 0.5), 1.5, |b, s| seen.push((b, s)));
        seen.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap());
        assert_eq!(seen, vec![(0, 0.0), (0, 2.0)]);
    }

    #[test]
    fn column_tops_track_highest_centre() {
        let mut g = Grid::new(4.0, 1.0);
        g.insert(0, DVec2::new(0.5, 0.5));
        g.insert(1, DVec2::new(0.6, 3.5));
        g.insert(2, DVec2::new(2.5, 1.5));
        assert_eq!(g.top_in(0.0, 0.9), 3.5);
        assert_eq!(g.top_in(2.0, 2.9), 1.5);
        assert_eq!(g.top_in(3.0, 3.9), f64::NEG_INFINITY);
        // Wrapped range reaches column 0 from the right.
        assert_eq!(g.top_in(3.5, 4.5), 3.5);
    }
}
