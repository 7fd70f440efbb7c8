//! Structure of a packing (SPEC, Metrics): solid fraction in a bulk band,
//! coordination, fabric tensor and its anisotropy and directions, the
//! contact-angle distribution and the connectivity `P_q`.
//!
//! Choices the paper leaves open (see docs/physics.md, "Metrics", and
//! docs/choices.md):
//! - the band for `ρ` runs from 2 d above the substrate top to 2 d below the
//!   mean surface height; the surface is the upper envelope of the disks,
//!   averaged over 64 evenly spaced abscissae per diameter; areas are exact
//!   circle–strip areas; `ρ` is `None` when the band is empty;
//! - `z`, the fabric and `P_q` count every deposited disk and every contact
//!   (substrate contacts included, substrate disks not counted as particles);
//! - contact directions are folded into (−90°, 90°] (a normal and its
//!   opposite are one direction); `θ1`, the major direction on the half
//!   interval [0, 90°], uses `|θ|`, i.e. both halves mirrored into one, which
//!   is the paper's quantity with twice the statistics (the bed is symmetric
//!   under x → −x).

use crate::world::bed::{Bed, Contact};
use crate::world::geometry::{angle_from_vertical, disk_strip_area, fold_upper};
use serde::{Deserialize, Serialize};

/// Width of a bin of the contact-angle histogram, degrees.
pub const P_THETA_BIN_DEG: f64 = 5.0;
/// Number of bins over [−90°, 90°).
pub const P_THETA_BINS: usize = 36;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    pub particles: usize,
    pub contacts: usize,
    /// Solid fraction in the bulk band; `None` when the bed is too thin.
    pub rho: Option<f64>,
    /// The band used for `rho`, heights above y = 0 in diameters.
    pub band_d: [f64; 2],
    /// Mean surface height in diameters.
    pub surface_d: f64,
    /// Mean contacts per deposited disk.
    pub z: f64,
    /// `a = 2(φ1 − φ2)` of the fabric over all contacts.
    pub anisotropy: f64,
    /// Major direction of the full fabric, degrees from vertical.
    pub fabric_major_deg: f64,
    /// Major direction of the fabric of normals in [0°, 90°], degrees.
    pub theta1_deg: f64,
    /// Fraction of deposited disks with exactly q contacts, q = 0…6.
    pub p_q: [f64; 7],
    /// Density of folded contact angles per radian, 36 bins of 5° centred on
    /// −85°, −80°, …, 90°.
    pub p_theta: Vec<f64>,
}

/// Symmetric 2×2 tensor `⟨n ⊗ n⟩` stored as (xx, yy, xy).
#[derive(Clone, Copy, Debug, Default)]
pub struct Fabric {
    pub xx: f64,
    pub yy: f64,
    pub xy: f64,
    pub n: usize,
}

impl Fabric {
    pub fn add(&mut self, theta: f64) {
        let (s, c) = theta.sin_cos();
        self.xx += s * s;
        self.yy += c * c;
        self.xy += s * c;
        self.n += 1;
    }

    fn mean(&self) -> (f64, f64, f64) {
        let k = 1.0 / self.n.max(1) as f64;
        (self.xx * k, self.yy * k, self.xy * k)
    }

    /// Eigenvalues (φ1 ≥ φ2).
    pub fn eigen(&self) -> (f64, f64) {
        let (xx, yy, xy) = self.mean();
        let m = 0.5 * (xx + yy);
        let d = (0.25 * (xx - yy).powi(2) + xy * xy).sqrt();
        (m + d, m - d)
    }

    pub fn anisotropy(&self) -> f64 {
        let (a, b) = self.eigen();
        2.0 * (a - b)
    }

    /// Angle of the major eigenvector from the vertical, radians in (−π/2, π/2].
    pub fn major_angle(&self) -> f64 {
        let (xx, yy, xy) = self.mean();
        0.5 * (2.0 * xy).atan2(yy - xx)
    }
}

/// Contact tolerance of the metrics for a method, the one every measurement
/// of a run uses, running (the recorder's) and final alike
/// (docs/choices.md#contact-tolerances-of-the-metrics).
pub fn metric_contact_tol(scene: &crate::scene::Scene) -> f64 {
    match scene.method {
        crate::scene::Method::Ca => crate::ca::CaParams::from_scene(scene).contact_tol,
        crate::scene::Method::Cd | crate::scene::Method::CaRelax => 1e-3 * scene.diameter(),
    }
}

/// Contact direction of a contact, folded into (−π/2, π/2].
pub fn contact_angle(c: &Contact) -> f64 {
    fold_upper(angle_from_vertical(c.normal))
}

/// Number of contacts of each deposited disk (index 0 = first deposited).
pub fn contact_counts(bed: &Bed, contacts: &[Contact]) -> Vec<u32> {
    let mut q = vec![0u32; bed.n_deposited()];
    for c in contacts {
        q[c.a - bed.n_fixed] += 1;
        if let crate::world::bed::Other::Body(b) = c.b
            && b >= bed.n_fixed
        {
            q[b - bed.n_fixed] += 1;
        }
    }
    q
}

/// Mean height of the upper envelope of the bed.
pub fn mean_surface(bed: &Bed, diameter: f64) -> f64 {
    let m = ((64.0 * bed.width / diameter).ceil() as usize).max(1);
    let dx = bed.width / m as f64;
    (0..m)
        .map(|k| bed.surface_at((k as f64 + 0.5) * dx))
        .sum::<f64>()
        / m as f64
}

/// Solid fraction of the band `[lo, hi]` (exact strip areas, all bodies).
pub fn solid_fraction(bed: &Bed, lo: f64, hi: f64) -> f64 {
    let area: f64 = (0..bed.len())
        .map(|i| disk_strip_area(bed.pos[i].y, bed.radius[i], lo, hi))
        .sum();
    area / (bed.width * (hi - lo))
}

/// All metrics of a bed, with contacts defined by a gap below `tol`.
pub fn measure(bed: &Bed, diameter: f64, tol: f64) -> Metrics {
    let contacts = bed.contacts(tol);
    let n = bed.n_deposited();
    let counts = contact_counts(bed, &contacts);
    let mut p_q = [0.0; 7];
    for &q in &counts {
        p_q[(q as usize).min(6)] += 1.0;
    }
    for v in &mut p_q {
        *v /= n.max(1) as f64;
    }
    let z = counts.iter().map(|&q| q as f64).sum::<f64>() / n.max(1) as f64;

    let mut full = Fabric::default();
    let mut half = Fabric::default();
    let mut hist = vec![0.0; P_THETA_BINS];
    for c in &contacts {
        let t = contact_angle(c);
        full.add(t);
        half.add(t.abs());
        // Bins centred on multiples of 5° (−85°, …, 90°), so the lattice
        // directions ±30°, ±90° fall at bin centres, not on edges; the bin
        // at 90° also takes (−90°, −87.5°], the same directions.
        let mut deg = t.to_degrees();
        if deg <= -90.0 + 0.5 * P_THETA_BIN_DEG {
            deg += 180.0;
        }
        let k = (((deg + 90.0 - 0.5 * P_THETA_BIN_DEG) / P_THETA_BIN_DEG).floor() as i64)
            .clamp(0, P_THETA_BINS as i64 - 1);
        hist[k as usize] += 1.0;
    }
    let bin = P_THETA_BIN_DEG.to_radians();
    for h in &mut hist {
        *h /= contacts.len().max(1) as f64 * bin;
    }

    let surface = mean_surface(bed, diameter);
    let lo = bed.substrate_top() + 2.0 * diameter;
    let hi = surface - 2.0 * diameter;
    let rho = (hi > lo).then(|| solid_fraction(bed, lo, hi));
    Metrics {
        particles: n,
        contacts: contacts.len(),
        rho,
        band_d: [lo / diameter, hi / diameter],
        surface_d: surface / diameter,
        z,
        anisotropy: full.anisotropy(),
        fabric_major_deg: full.major_angle().to_degrees(),
        theta1_deg: half.major_angle().to_degrees(),
        p_q,
        p_theta: hist,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn fabric_of_the_sticking_limit_matches_the_exact_values() {
        // p(θ) = ½ cos θ on [−π/2, π/2]: a = 2/3 exactly (paper §III B), and
        // on [0, π/2] with p = cos θ the major direction is ½ atan 2 = 31.72°.
        let m = 200_000;
        let mut full = Fabric::default();
        let mut half = Fabric::default();
        // Inverse-CDF samples of p(θ) = ½ cos θ: sin θ = 2u − 1.
        for k in 0..m {
            let u = (k as f64 + 0.5) / m as f64;
            let t = (2.0 * u - 1.0).asin();
            full.add(t);
            half.add(t.abs());
        }
        assert!(
            (full.anisotropy() - 2.0 / 3.0).abs() < 1e-6,
            "{}",
            full.anisotropy()
        );
        assert!(full.major_angle().abs() < 1e-6);
        let want = 0.5 * 2f64.atan();
        assert!(
            (half.major_angle() - want).abs() < 1e-6,
            "{}",
            half.major_angle().to_degrees()
        );
        assert!((want.to_degrees() - 31.717).abs() < 1e-3);
    }

    #[test]
    fn six_contacts_at_sixty_degrees_are_isotropic() {
        // Paper §III B: the anisotropy of a set of six contacts around a disk is zero.
        let mut f = Fabric::default();
        for k in 0..6 {
            f.add(fold_upper(k as f64 * PI / 3.0 + 0.3));
        }
        assert!(f.anisotropy().abs() < 1e-12);
    }
}
