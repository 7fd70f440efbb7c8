//! Plane geometry of disks in a box periodic in x: minimum-image wrapping,
//! contact angles, circle–circle intersections on a pivot arc, and the exact
//! area of a disk inside a horizontal strip.
//!
//! Angles follow the paper (Fig. 1): the contact angle `θ` of disk i on disk j
//! is the angle of the vector from the centre of j to the centre of i measured
//! from the vertical, positive when i lies to the right of j. A centre on the
//! circle of radius `R` around `c` at angle `θ` is `c + R (sin θ, cos θ)`.

use glam::DVec2;
use std::f64::consts::{FRAC_PI_2, PI};

/// Wraps `x` into `[0, width)`. `rem_euclid` alone can return `width` itself for
/// a tiny negative `x` (rounding), which would put a disk outside the box.
#[inline]
pub fn wrap_x(x: f64, width: f64) -> f64 {
    let w = x.rem_euclid(width);
    if w >= width { 0.0 } else { w }
}

/// Minimum-image difference `a − b` in a periodic coordinate of period `width`,
/// in `[-width/2, width/2)`.
#[inline]
pub fn min_image(dx: f64, width: f64) -> f64 {
    dx - width * (dx / width + 0.5).floor()
}

/// Contact angle from the vertical of the direction `v` (from support to disk).
#[inline]
pub fn angle_from_vertical(v: DVec2) -> f64 {
    v.x.atan2(v.y)
}

/// Unit vector at angle `theta` from the vertical: `(sin θ, cos θ)`.
#[inline]
pub fn unit_at(theta: f64) -> DVec2 {
    let (s, c) = theta.sin_cos();
    DVec2::new(s, c)
}

/// Folds an angle in `(-π, π]` onto the upper half `(-π/2, π/2]`: a contact
/// normal and its opposite describe the same contact direction.
#[inline]
pub fn fold_upper(theta: f64) -> f64 {
    let mut t = theta;
    if t > FRAC_PI_2 {
        t -= PI;
    } else if t <= -FRAC_PI_2 {
        t += PI;
    }
    t
}

/// Normalises an angle into `(-π, π]`.
#[inline]
pub fn normalize_angle(theta: f64) -> f64 {
    let mut t = theta.rem_euclid(2.0 * PI);
    if t > PI {
        t -= 2.0 * PI;
    }
    t
}

/// Where a disk rotating on the circle of radius `r1` around the origin, in
/// the direction `dir` (+1: θ increasing, clockwise seen with y up; −1: θ
/// decreasing), first comes within `r2` of the point `d` (relative to the
/// pivot). Returns the signed angular advance `φ = dir·(θ − θ0)` at which the
/// entry happens, if the overlap arc `|c − d| < r2` is entered at or after the
/// start `theta0` (up to `-slack`). `None` when the circles do not intersect
/// or only graze (`|d| > r1 + r2 − graze`): a grazing body is passed at its
/// point of closest approach with an overlap below `graze`, and is picked up
/// as a contact by the proximity test if the motion ends there. Without this,
/// the near-tangent entry angle `β ≈ √(2ε)` would turn a rounding error ε of
/// 1e-16 into a position error of 1e-8, and that into 1e-4 one layer later
/// (a lattice at θc = 0 would not survive three layers).
///
/// The overlap arc is `(α − β, α + β)` with `α` the angle of `d` and
/// `cos β = (r1² + |d|² − r2²) / (2 r1 |d|)` (law of cosines); moving with
/// `dir = +1` it is entered at `α − β`, with `dir = −1` at `α + β`.
pub fn arc_entry(
    theta0: f64,
    dir: f64,
    r1: f64,
    d: DVec2,
    r2: f64,
    slack: f64,
    graze: f64,
) -> Option<f64> {
    let l = d.length();
    if l > r1 + r2 - graze || l <= (r1 - r2).abs() || l == 0.0 {
        return None;
    }
    let cos_b = ((r1 * r1 + l * l - r2 * r2) / (2.0 * r1 * l)).clamp(-1.0, 1.0);
    let beta = cos_b.acos();
    let alpha = angle_from_vertical(d);
    let entry = alpha - dir * beta;
    // Advance from theta0 to the entry, measured in the direction of motion.
    let mut adv = normalize_angle(dir * (entry - theta0));
    if adv < -slack {
        // The entry lies behind: moving forward we next meet it a full turn on.
        adv += 2.0 * PI;
    }
    Some(adv.max(0.0))
}

/// Area of the disk of radius `r` centred at height `yc` that lies in the
/// horizontal strip `a ≤ y ≤ b`. Exact: the segment area below a chord at
/// height `t` from the centre is `t √(r² − t²) + r² asin(t/r) + π r²/2`.
pub fn disk_strip_area(yc: f64, r: f64, a: f64, b: f64) -> f64 {
    let below = |y: f64| {
        let t = (y - yc).clamp(-r, r);
        t * (r * r - t * t).max(0.0).sqrt() + r * r * (t / r).asin() + 0.5 * PI * r * r
    };
    (below(b) - below(a)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_never_returns_width() {
        assert_eq!(wrap_x(-1e-18, 32.0), 0.0);
        assert_eq!(wrap_x(32.0, 32.0), 0.0);
        assert!((wrap_x(-0.5, 32.0) - 31.5).abs() < 1e-15);
    }

    #[test]
    fn min_image_is_in_half_open_range() {
        for &dx in &[-40.0, -16.0, -15.9, 0.0, 15.9, 16.0, 47.0] {
            let m = min_image(dx, 32.0);
            assert!((-16.0..16.0).contains(&m), "{dx} -> {m}");
            assert!(((dx - m) / 32.0 - ((dx - m) / 32.0).round()).abs() < 1e-12);
        }
    }

    #[test]
    fn strip_area_whole_half_and_empty() {
        let r = 0.5;
        let full = PI * r * r;
        assert!((disk_strip_area(0.0, r, -1.0, 1.0) - full).abs() < 1e-15);
        assert!((disk_strip_area(0.0, r, 0.0, 1.0) - full / 2.0).abs() < 1e-15);
        assert_eq!(disk_strip_area(0.0, r, 0.6, 1.0), 0.0);
        // Additivity over adjacent strips.
        let s = disk_strip_area(0.1, r, -0.3, 0.05) + disk_strip_area(0.1, r, 0.05, 0.4);
        assert!((s - disk_strip_area(0.1, r, -0.3, 0.4)).abs() < 1e-15);
    }

    #[test]
    fn arc_entry_hand_solved() {
        // Pivot at origin, rotating disk on r1 = 1 starting at θ = 0 moving
        // right. A disk at (1, 0) with contact distance 1 is met where the two
        // unit circles around (0,0) and (1,0) cross: θ = 30°.
        let a = arc_entry(0.0, 1.0, 1.0, DVec2::new(1.0, 0.0), 1.0, 1e-12, 1e-12).unwrap();
        assert!((a - PI / 6.0).abs() < 1e-14, "{a}");
        // Moving left it is met only after going round (never, within π/2).
        let b = arc_entry(0.0, -1.0, 1.0, DVec2::new(1.0, 0.0), 1.0, 1e-12, 1e-12).unwrap();
        assert!(b > FRAC_PI_2);
        // Mirror image moving left.
        let c = arc_entry(0.0, -1.0, 1.0, DVec2::new(-1.0, 0.0), 1.0, 1e-12, 1e-12).unwrap();
        assert!((c - PI / 6.0).abs() < 1e-14);
        // Too far: no intersection.
        assert!(arc_entry(0.0, 1.0, 1.0, DVec2::new(3.0, 0.0), 1.0, 1e-12, 1e-12).is_none());
    }

    #[test]
    fn fold_upper_maps_opposites_together() {
        for k in -17..=17 {
            let t = k as f64 * 0.1;
            let f1 = fold_upper(t);
            let f2 = fold_upper(normalize_angle(t + PI));
            assert!((f1 - f2).abs() < 1e-12, "{t}: {f1} {f2}");
            assert!(f1 > -FRAC_PI_2 - 1e-15 && f1 <= FRAC_PI_2 + 1e-15);
        }
    }
}
