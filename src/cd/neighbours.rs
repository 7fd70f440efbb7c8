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

use crate::world::bed::{Bed, Other};
use glam::DVec2;

#[derive(Default)]
pub(super) struct Neighbours {
    /// Candidate pairs `(a, b, shift)`: `a` a disk, `b` a body of lower
    /// index or the floor, `shift` the periodic image of `b` as seen from
    /// `a`.
    pairs: Vec<(u32, Other, f64)>,
    /// Per disk: its position at its last query (fixed bodies never move
    /// and are never queried).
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
                            // The image of `a` seen from `j` (0, not −0).
                            let back = if shift == 0.0 { 0.0 } else { -shift };
                            pairs.push((j as u32, Other::Body(a), back))
                        }
                        Other::Body(_) => {}
                        Other::Floor => pairs.push((a as u32, b, 0.0)),
                    }
                },
            );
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    type Found = Vec<(usize, String, u64, u64, u64, u64)>;

    fn key(
        a: usize,
        b: Other,
        n: DVec2,
        gap: f64,
        shift: f64,
    ) -> (usize, String, u64, u64, u64, u64) {
        (
            a,
            format!("{b:?}"),
            shift.to_bits(),
            gap.to_bits(),
            n.x.to_bits(),
            n.y.to_bits(),
        )
    }

    /// Every pair within `alert` by a grid query of every disk, as
    /// detection made them before the list.
    fn by_grid(bed: &Bed, alert: f64) -> Found {
        let mut out = Vec::new();
        for a in bed.n_fixed..bed.len() {
            bed.touching(
                bed.pos[a],
                bed.radius[a],
                alert,
                Some(a),
                |b, n, gap, shift| {
                    if !matches!(b, Other::Body(j) if j >= a) {
                        out.push(key(a, b, n, gap, shift));
                    }
                },
            );
        }
        out.sort();
        out
    }

    fn by_list(list: &mut Neighbours, bed: &Bed, alert: f64, skin: f64) -> Found {
        list.update(bed, alert, skin);
        let mut out = Vec::new();
        list.for_each_contact(bed, alert, |a, b, n, gap, shift| {
            out.push(key(a, b, n, gap, shift))
        });
        out.sort();
        out
    }

    fn uniform(rng: &mut Pcg64) -> f64 {
        (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Disks that jiggle, creep, jump, fall through the periodic boundary
    /// and are added: after every move the list finds exactly the contacts
    /// (the same bits) a grid query of every disk finds, on a row substrate
    /// and on a floor.
    #[test]
    fn the_list_finds_the_contacts_a_full_query_finds() {
        for floor in [false, true] {
            let mut scene = Scene::default();
            scene.box_.width_d = 6.0;
            if floor {
                scene.substrate.kind = crate::scene::SubstrateKind::Floor;
            }
            let mut bed = Bed::new(&scene);
            let d = 2.0 * scene.radius();
            let (alert, skin) = (0.1 * d, 0.1 * d);
            let mut rng = Pcg64::seed_from_u64(3);
            let mut list = Neighbours::default();
            let (mut contacts, mut across) = (0, 0);
            for step in 0..400 {
                if step % 10 == 0 && bed.n_deposited() < 40 {
                    let x = uniform(&mut rng) * bed.width;
                    let y = d * (0.5 + 4.0 * uniform(&mut rng));
                    bed.push(DVec2::new(x, y), scene.radius());
                }
                for i in bed.n_fixed..bed.len() {
                    let size = match (rng.next_u64() % 20, step % 7) {
                        (0, _) => 0.5 * d,
                        (1..=3, _) => 0.05 * d,
                        (_, 0) => 0.0,
                        _ => 1e-3 * d,
                    };
                    let dx = (2.0 * uniform(&mut rng) - 1.0) * size;
                    let dy = (2.0 * uniform(&mut rng) - 1.0) * size;
                    let p = bed.pos[i] + DVec2::new(dx, dy);
                    bed.pos[i] = DVec2::new(p.x, p.y.clamp(0.5 * d, 6.0 * d));
                }
                bed.reindex();
                let want = by_grid(&bed, alert);
                contacts += want.len();
                across += want.iter().filter(|c| f64::from_bits(c.2) != 0.0).count();
                let got = by_list(&mut list, &bed, alert, skin);
                let only_got: Vec<_> = got.iter().filter(|c| !want.contains(c)).collect();
                let only_want: Vec<_> = want.iter().filter(|c| !got.contains(c)).collect();
                assert!(
                    only_got.is_empty() && only_want.is_empty(),
                    "step {step}: list only {only_got:?}, grid only {only_want:?}"
                );
            }
            // The test saw contacts, across the boundary too.
            assert!(contacts > 1000 && across > 50, "{contacts} {across}");
        }
    }
}
