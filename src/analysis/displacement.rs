//! Where a rearrangement moved the disks (paper §III): the displacement of
//! each deposited disk between two beds of the same disks, against its
//! depth below the surface of the first bed.

use crate::world::bed::Bed;

/// One depth band of a displacement profile.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DepthBin {
    /// Depth below the surface of the first bed at the disk's abscissa, from
    /// `depth_d` to `depth_d + width` diameters (centre depth).
    pub depth_d: f64,
    /// Deposited disks whose centre lies in the band.
    pub disks: usize,
    /// Mean and largest displacement of those disks, in diameters.
    pub mean_d: f64,
    pub max_d: f64,
    /// Fraction of those disks that moved more than 0.01 d.
    pub moved_fraction: f64,
}

/// Displacement of every deposited disk from `before` to `after` (minimum
/// image in x), in diameters `d`, with its centre's depth below the upper
/// envelope of `before` at its abscissa: `(depth_d, displacement_d)`.
pub fn displacements(before: &Bed, after: &Bed, d: f64) -> Vec<(f64, f64)> {
    assert_eq!(before.len(), after.len(), "two beds of the same disks");
    (before.n_fixed..before.len())
        .map(|i| {
            let depth = (before.surface_at(before.pos[i].x) - before.pos[i].y) / d;
            (depth, before.delta_to(after, i) / d)
        })
        .collect()
}

/// The displacement profile: `displacements` in bands of `width` diameters
/// of depth, from the surface down; bands without a disk are left out.
pub fn profile(before: &Bed, after: &Bed, d: f64, width: f64) -> Vec<DepthBin> {
    let mut bins: Vec<Vec<f64>> = Vec::new();
    for (depth, disp) in displacements(before, after, d) {
        let k = (depth.max(0.0) / width).floor() as usize;
        if bins.len() <= k {
            bins.resize(k + 1, Vec::new());
        }
        bins[k].push(disp);
    }
    bins.iter()
        .enumerate()
        .filter(|(_, v)| !v.is_empty())
        .map(|(k, v)| DepthBin {
            depth_d: k as f64 * width,
            disks: v.len(),
            mean_d: super::stats::mean(v),
            max_d: v.iter().cloned().fold(0.0, f64::max),
            moved_fraction: v.iter().filter(|&&x| x > 0.01).count() as f64 / v.len() as f64,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Scene, SubstrateKind};
    use glam::DVec2;

    /// A column of three disks on the floor; the top one moved 0.5 d
    /// sideways, the middle one 0.02 d, the bottom one not at all.
    #[test]
    fn a_column_whose_top_moved_has_its_displacement_at_the_surface() {
        let mut s = Scene::default();
        s.substrate.kind = SubstrateKind::Floor;
        s.box_.width_d = 8.0;
        let d = s.diameter();
        let mut before = Bed::new(&s);
        for k in 0..3 {
            before.push(DVec2::new(4.0 * d, (0.5 + k as f64) * d), s.radius());
        }
        let mut after = before.clone();
        after.pos[2].x += 0.5 * d;
        after.pos[1].x -= 0.02 * d;
        // Depths of the centres below the column's top (3 d): 0.5, 1.5, 2.5 d.
        let disp = displacements(&before, &after, d);
        let want = [(2.5, 0.0), (1.5, 0.02), (0.5, 0.5)];
        for ((got_depth, got), (depth, moved)) in disp.iter().zip(want) {
            assert!((got_depth - depth).abs() < 1e-12, "{disp:?}");
            assert!((got - moved).abs() < 1e-12, "{disp:?}");
        }
        let p = profile(&before, &after, d, 1.0);
        assert_eq!(p.len(), 3);
        assert_eq!((p[0].depth_d, p[0].disks), (0.0, 1));
        assert!((p[0].max_d - 0.5).abs() < 1e-12 && p[0].moved_fraction == 1.0);
        assert_eq!(p[2].max_d, 0.0);
        assert_eq!(p[2].moved_fraction, 0.0);
        // Bands of 2 d pool the two upper disks.
        let p2 = profile(&before, &after, d, 2.0);
        assert_eq!((p2[0].disks, p2[1].disks), (2, 1));
        assert!((p2[0].mean_d - 0.26).abs() < 1e-12);
    }
}
