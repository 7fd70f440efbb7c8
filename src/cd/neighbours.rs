//! The neighbour list of contact detection (a Verlet list).
//!
//! Detection asks, every step, for every pair of bodies within the alert
//! distance. Querying the cell grid for every disk made it the largest
//! single cost of a step on a bed at rest (measured with `perf`: 29 % of a
//! 2000-disk deposition at θc = 90°, where a step costs about N^1.1). The
//! list keeps the pairs within `alert + skin` and re-queries the grid only
//! for a disk that moved more than `skin / 3` since its last query (or is
//! new, or wrapped across the periodic boundary: its raw displacement is
//! then a box width). A pair missing from the list had a gap of at least
//! `alert + skin` when the later of its two disks was queried; since then
//! that disk moved at most `skin / 3` and the other at most `2 skin / 3`
//! (`skin / 3` on each side of its own last query), so the gap is still
//! above `alert`. The step's contacts are then the listed pairs with a gap
//! below `alert`, each computed by the same expression as a grid query
//! (`Bed::pair_gap`), so the contacts are the ones a full query would find,
//! to the last bit.

use crate::bed::{Bed, Other};
use glam::DVec2;

#[derive(Default)]
pub(super) struct Neighbours {
    /// Candidate pairs `(a, b, shift)`: `a` a disk, `b` a body of lower
    /// index or the floor, `shift` the periodic image of `b` as seen from
    /// `a`.
    pairs: Vec<(u32, Other, f64)>,
    /// Per body: its position at its last query.
    at: Vec<DVec2>,
    requery: Vec<bool>,
}

impl Neighbours {
    /// Brings the list up to date for the bed's positions, listing pairs
    /// within `alert + skin`.
    pub(super) fn update(&mut self, bed: &Bed, alert: f64, skin: f64) {
        let n = bed.len();
        if self.at.len() > n {
            // Bodies were removed: start again.
            self.pairs.clear();
            self.at.clear();
        }
        let limit = skin / 3.0;
        self.requery.clear();
        self.requery.resize(n, false);
        let mut any = false;
        for i in bed.n_fixed..n {
            let moved = i >= self.at.len() || (bed.pos[i] - self.at[i]).length() > limit;
            self.requery[i] = moved;
            any |= moved;
        }
        if !any {
            return;
        }
        let requery = &self.requery;
        self.pairs.retain(|&(a, b, _)| {
            !requery[a as usize] && !matches!(b, Other::Body(j) if requery[j])
        });
        self.at.resize(n, DVec2::ZERO);
        for a in bed.n_fixed..n {
            if !requery[a] {
                continue;
            }
            self.at[a] = bed.pos[a];
            let pairs = &mut self.pairs;
            bed.touching(
                bed.pos[a],
                bed.radius[a],
                alert + skin,
                Some(a),
                |b, _, _, shift| {
                    match b {
                        // Each pair once: from the higher index, or from this
                        // query if the higher one is not queried in this pass.
                        Other::Body(j) if j < a => pairs.push((a as u32, b, shift)),
                        Other::Body(j) if j > a && !requery[j] => {
                            pairs.push((j as u32, Other::Body(a), -shift))
                        }
                        Other::Body(_) => {}
                        Other::Floor => pairs.push((a as u32, b, 0.0)),
                    }
                },
            );
        }
        for i in 0..bed.n_fixed.min(n) {
            self.at[i] = bed.pos[i];
        }
    }

    /// Calls `f(a, b, normal, gap, shift)` for every listed pair with a gap
    /// below `alert`.
    pub(super) fn for_each_contact(
        &self,
        bed: &Bed,
        alert: f64,
        mut f: impl FnMut(usize, Other, DVec2, f64, f64),
    ) {
        for &(a, b, shift) in &self.pairs {
            let a = a as usize;
            let (n, gap) = bed.pair_gap(bed.pos[a], bed.radius[a], b, shift);
            if gap < alert {
                f(a, b, n, gap, shift);
            }
        }
    }
}
