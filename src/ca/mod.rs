//! The critical-angle (CA) model: one disk falls straight down, then relaxes
//! by the local rules of SPEC (paper §II A) until it freezes. The bed itself
//! never moves.
//!
//! At every resting position the rules are examined in order:
//! 0. a contact with the flat floor freezes the disk (nothing is lower);
//! 1. a contact with `|θ| < θc` freezes it (sticking);
//! 2. supports on both sides of its centre freeze it (local minimum): there
//!    are contacts with `θa > 0 > θb` and `θa − θb < π`, i.e. the upward
//!    vertical lies strictly inside the cone of contact normals, so the weight
//!    is balanced by compressive normal forces alone. For contacts below the
//!    equator this is exactly "supports on both sides"; it also covers a disk
//!    wedged under an overhang;
//! 3. otherwise it rotates downhill around the support (`|θ| < 90°`) with the
//!    smallest `|θ|` — the one pivot whose rotation separates from every other
//!    contact (the separation rate from contact k is `s·sin(θk − θp)`) — until
//!    it touches a new body or reaches the horizontal;
//! 4. with no support left (its pivot at exactly 90°, or only contacts above
//!    its equator) it falls vertically again, leaving those contacts.
//!
//! Degeneracies, each handled on purpose:
//! - several bodies touched at once: contacts are every body within
//!   `contact_tol` of the new position, found by an exact circle–circle
//!   intersection, so a lattice pocket yields both supports;
//! - exactly on top (`θ = 0`): the direction is the one that separates from
//!   the other contacts; when both do (a lone contact), the seeded tie-break
//!   coin decides, so the run stays deterministic;
//! - the periodic seam: positions are wrapped and neighbours carry their
//!   image shift (see `grid`);
//! - a new contact exactly at the horizontal (e.g. the floor reached while
//!   pivoting on a floor disk): entries up to and including `θ = ±90°` count.

use crate::observe::{CaRule, Observer};
use crate::scene::Scene;
use crate::world::bed::{Bed, Other};
use crate::world::fall::{fall, release_point};
use crate::world::geometry::{angle_from_vertical, arc_entry, unit_at, wrap_x};
use crate::world::release::TieBreak;
use anyhow::{Result, bail};
use glam::DVec2;
use std::f64::consts::FRAC_PI_2;

/// Parameters of the CA model.
#[derive(Clone, Copy, Debug)]
pub struct CaParams {
    /// Critical angle θc in radians.
    pub theta_c: f64,
    /// Two bodies touch when their gap is below this (m). Default 1e-9 d:
    /// far above the rounding of f64 positions (≈1e-13 d in a 10⁶-disk bed),
    /// far below any physical gap.
    pub contact_tol: f64,
    /// Safety cap on relaxation steps for one disk; reaching it is an error.
    pub max_steps: usize,
}

impl CaParams {
    pub fn from_scene(scene: &Scene) -> Self {
        CaParams {
            theta_c: scene.theta_c(),
            contact_tol: 1e-9 * scene.diameter(),
            max_steps: 100_000,
        }
    }
}

/// A body touching the moving disk, seen from its centre.
#[derive(Clone, Copy, Debug)]
struct Touch {
    other: Other,
    /// Image shift of the body relative to the disk's current position.
    shift: f64,
    /// Contact angle of the disk on it.
    theta: f64,
}

fn touches(bed: &Bed, p: DVec2, r: f64, tol: f64, out: &mut Vec<Touch>) {
    out.clear();
    bed.touching(p, r, tol, None, |other, normal, _gap, shift| {
        out.push(Touch {
            other,
            shift,
            theta: angle_from_vertical(normal),
        });
    });
}

/// What the rules decide at a resting position.
#[derive(Debug, PartialEq)]
enum Decision {
    Freeze(CaRule),
    /// Rule 2, with the indices of the two supports.
    Pocket {
        left: usize,
        right: usize,
    },
    Rotate {
        pivot: usize,
        dir: f64,
    },
    Fall,
}

fn decide(t: &[Touch], theta_c: f64, tie: &mut TieBreak) -> Decision {
    if t.iter().any(|c| c.other == Other::Floor) {
        return Decision::Freeze(CaRule::Floor);
    }
    // Rule 1: sticking on the most vertical contact below θc.
    if let Some(c) = t
        .iter()
        .filter(|c| c.theta.abs() < theta_c)
        .min_by(|a, b| a.theta.abs().total_cmp(&b.theta.abs()))
    {
        return Decision::Freeze(CaRule::Stick {
            on: c.other,
            theta: c.theta,
        });
    }
    // Rule 2: supports on both sides, upward vertical strictly inside the
    // cone. The most vertical contact on each side gives the smallest
    // θa − θb: if that pair fails, every pair does.
    let a = t
        .iter()
        .enumerate()
        .filter(|(_, c)| c.theta > 0.0)
        .min_by(|x, y| x.1.theta.total_cmp(&y.1.theta));
    let b = t
        .iter()
        .enumerate()
        .filter(|(_, c)| c.theta < 0.0)
        .max_by(|x, y| x.1.theta.total_cmp(&y.1.theta));
    if let (Some((ia, ta)), Some((ib, tb))) = (a, b)
        && ta.theta - tb.theta < std::f64::consts::PI
    {
        return Decision::Pocket {
            left: ia,
            right: ib,
        };
    }
    // Rule 3: pivot on the most vertical support.
    let Some((k, p)) = t
        .iter()
        .enumerate()
        .filter(|(_, c)| c.theta.abs() < FRAC_PI_2)
        .min_by(|a, b| a.1.theta.abs().total_cmp(&b.1.theta.abs()))
    else {
        return Decision::Fall; // rule 4
    };
    // A direction is open when it separates from every other contact.
    let open = |s: f64| {
        t.iter()
            .enumerate()
            .all(|(j, c)| j == k || s * (c.theta - p.theta).sin() >= -1e-12)
    };
    let dir = if p.theta > 0.0 {
        1.0
    } else if p.theta < 0.0 {
        -1.0
    } else {
        match (open(1.0), open(-1.0)) {
            (true, true) => tie.sign(),
            (true, false) => 1.0,
            (false, true) => -1.0,
            (false, false) => 0.0,
        }
    };
    if dir == 0.0 || !open(dir) {
        // Blocked both ways: wedged, hence a local minimum.
        let other = t
            .iter()
            .enumerate()
            .find(|(j, _)| *j != k)
            .map_or(p.other, |(_, c)| c.other);
        return Decision::Freeze(CaRule::LocalMinimum {
            left: p.other,
            right: other,
        });
    }
    match p.other {
        Other::Body(_) => Decision::Rotate { pivot: k, dir },
        Other::Floor => unreachable!("floor contacts freeze first"),
    }
}

/// The position touching both `a` and `b` exactly that is nearest to `p`.
fn pocket(bed: &Bed, p: DVec2, r: f64, a: Touch, b: Touch) -> Option<DVec2> {
    let (Other::Body(ia), Other::Body(ib)) = (a.other, b.other) else {
        return None;
    };
    let ca = bed.pos[ia] + DVec2::new(a.shift, 0.0);
    let cb = bed.pos[ib] + DVec2::new(b.shift, 0.0);
    let (ra, rb) = (r + bed.radius[ia], r + bed.radius[ib]);
    let d = cb - ca;
    let l = d.length();
    if l >= ra + rb || l <= (ra - rb).abs() {
        return None;
    }
    // Foot of the chord at distance `m` from ca along d, half-chord `h`.
    let m = (ra * ra - rb * rb + l * l) / (2.0 * l);
    let h = (ra * ra - m * m).max(0.0).sqrt();
    let u = d / l;
    let foot = ca + m * u;
    let perp = DVec2::new(-u.y, u.x);
    let (q1, q2) = (foot + h * perp, foot - h * perp);
    Some(if (q1 - p).length_squared() <= (q2 - p).length_squared() {
        q1
    } else {
        q2
    })
}

/// Whether `other` at image `shift` is one of the contacts `t` a disk
/// leaves when it falls again (the same body within half a period).
fn leaves(t: &[Touch], other: Other, shift: f64, width: f64) -> bool {
    t.iter()
        .any(|e| e.other == other && (e.shift - shift).abs() < 0.5 * width)
}

/// Statistics of one deposited disk.
#[derive(Clone, Copy, Debug, Default)]
pub struct DiskStats {
    pub steps: usize,
}

/// Deposits disk `particle` of radius `r` released above abscissa `x`, lets
/// it relax by the CA rules and adds it to the bed. Returns its body index.
pub fn deposit<O: Observer>(
    bed: &mut Bed,
    particle: usize,
    x: f64,
    r: f64,
    params: &CaParams,
    tie: &mut TieBreak,
    obs: &mut O,
) -> Result<(usize, DiskStats)> {
    let tol = params.contact_tol;
    let start = release_point(bed, x, r);
    obs.disk_released(particle, start);
    let mut p = DVec2::new(start.x, fall(bed, start, r, |_, _| false, tol)?);
    obs.disk_landed(particle, p);

    let mut t = Vec::with_capacity(8);
    let mut stats = DiskStats::default();
    loop {
        stats.steps += 1;
        if stats.steps > params.max_steps {
            bail!(
                "CA relaxation of disk {particle} did not end within {} steps",
                params.max_steps
            );
        }
        touches(bed, p, r, tol, &mut t);
        match decide(&t, params.theta_c, tie) {
            Decision::Pocket { left, right } => {
                // Seat the disk exactly in the pocket of its two supports
                // (within the contact tolerance of where it is). The pocket
                // position then depends only on the two supports below and
                // errors average out layer by layer; otherwise a disk placed
                // against a lateral neighbour carries that neighbour's error
                // and a θc = 0 lattice drifts by ×1.2 per layer (1e-9 d after
                // 84 layers).
                let (ta, tb) = (t[left], t[right]);
                if let Some(q) = pocket(bed, p, r, ta, tb)
                    && (q - p).length() < 10.0 * tol
                {
                    p = DVec2::new(wrap_x(q.x, bed.width), q.y);
                }
                let rule = CaRule::LocalMinimum {
                    left: ta.other,
                    right: tb.other,
                };
                obs.ca_step(particle, &rule, p);
                let i = bed.push(p, r);
                obs.disk_deposited(particle, bed);
                return Ok((i, stats));
            }
            Decision::Freeze(rule) => {
                obs.ca_step(particle, &rule, p);
                let i = bed.push(p, r);
                obs.disk_deposited(particle, bed);
                return Ok((i, stats));
            }
            Decision::Fall => {
                let width = bed.width;
                let y = fall(bed, p, r, |o, shift| leaves(&t, o, shift, width), tol)?;
                let to = DVec2::new(p.x, y);
                obs.ca_step(particle, &CaRule::FallAgain { from: p, to }, to);
                p = to;
            }
            Decision::Rotate { pivot, dir } => {
                let pv = t[pivot];
                let Other::Body(pb) = pv.other else {
                    unreachable!()
                };
                let c = bed.pos[pb] + DVec2::new(pv.shift, 0.0);
                let big_r = r + bed.radius[pb];
                let theta0 = pv.theta;
                let (adv, hit) = first_hit(bed, c, big_r, theta0, dir, r, &t, pv, tol);
                // At the horizontal, place the disk exactly beside its pivot.
                let theta = if hit.is_none() {
                    dir * FRAC_PI_2
                } else {
                    theta0 + dir * adv
                };
                let q = c + big_r * unit_at(theta);
                let q = DVec2::new(wrap_x(q.x, bed.width), q.y);
                obs.ca_step(
                    particle,
                    &CaRule::Rotate {
                        pivot: pb,
                        from: theta0,
                        to: theta,
                        hit,
                    },
                    q,
                );
                p = q;
            }
        }
    }
}

/// First new body met by a disk of radius `r` rotating on the circle of
/// radius `big_r` around `c` from angle `theta0` in direction `dir`, up to
/// the horizontal. Returns the angular advance and the body (None: none met).
#[allow(clippy::too_many_arguments)]
fn first_hit(
    bed: &Bed,
    c: DVec2,
    big_r: f64,
    theta0: f64,
    dir: f64,
    r: f64,
    current: &[Touch],
    pivot: Touch,
    tol: f64,
) -> (f64, Option<Other>) {
    let max_adv = FRAC_PI_2 - dir * theta0;
    // Angular slack equivalent to the contact tolerance on the arc.
    let slack = tol / big_r;
    let mut best = max_adv + slack;
    let mut hit = None;
    // The disk centre stays on the arc: neighbours of c within big_r + r + rmax.
    let reach = big_r + r + bed.max_radius + tol;
    // Shifts in `current` are relative to the disk centre, which is within
    // big_r of c: compare image positions, not raw shifts.
    let is_current = |b: usize, shift: f64| {
        current
            .iter()
            .any(|e| e.other == Other::Body(b) && (e.shift - shift).abs() < 0.5 * bed.width)
    };
    bed.grid.for_each_near(c, reach, |b, shift| {
        let b = b as usize;
        if (Other::Body(b) == pivot.other && (shift - pivot.shift).abs() < 0.5 * bed.width)
            || is_current(b, shift)
        {
            return;
        }
        let d = bed.pos[b] + DVec2::new(shift, 0.0) - c;
        if let Some(adv) = arc_entry(theta0, dir, big_r, d, r + bed.radius[b], slack, tol)
            && adv < best
        {
            best = adv;
            hit = Some(Other::Body(b));
        }
    });
    if bed.floor {
        // The centre reaches y = r where c.y + big_r cos θ = r.
        let cosv = (r - c.y) / big_r;
        if (-1.0..=1.0).contains(&cosv) {
            let adv = cosv.acos() - dir * theta0;
            if adv >= -slack && adv < best {
                best = adv.max(0.0);
                hit = Some(Other::Floor);
            }
        }
    }
    match hit {
        Some(h) => (best.min(max_adv), Some(h)),
        None => (max_adv, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(theta_deg: f64, b: usize) -> Touch {
        Touch {
            other: Other::Body(b),
            shift: 0.0,
            theta: theta_deg.to_radians(),
        }
    }

    #[test]
    fn decide_follows_the_rules_in_order() {
        let mut tie = TieBreak::new(1);
        let tc = 30f64.to_radians();
        // Rule 1: a contact below θc sticks even when another would roll.
        assert!(matches!(
            decide(&[touch(20.0, 0), touch(60.0, 1)], tc, &mut tie),
            Decision::Freeze(CaRule::Stick { .. })
        ));
        // Rule 2: supports on both sides.
        assert_eq!(
            decide(&[touch(50.0, 0), touch(-40.0, 1)], tc, &mut tie),
            Decision::Pocket { left: 0, right: 1 }
        );
        // Rule 3: both on one side: pivot on the smaller |θ|, rolling towards +θ.
        assert_eq!(
            decide(&[touch(70.0, 0), touch(40.0, 1)], tc, &mut tie),
            Decision::Rotate { pivot: 1, dir: 1.0 }
        );
        assert_eq!(
            decide(&[touch(-45.0, 0)], tc, &mut tie),
            Decision::Rotate {
                pivot: 0,
                dir: -1.0
            }
        );
        // Rule 4: only a side contact left.
        assert_eq!(decide(&[touch(90.0, 0)], tc, &mut tie), Decision::Fall);
        // Wedged under an overhang: a support at 40° and a contact above-right at −120°.
        assert_eq!(
            decide(&[touch(40.0, 0), touch(-120.0, 1)], tc, &mut tie),
            Decision::Pocket { left: 0, right: 1 }
        );
        // Contact above-right at −160° does not balance: 40 + 160 > 180.
        assert_eq!(
            decide(&[touch(40.0, 0), touch(-160.0, 1)], tc, &mut tie),
            Decision::Rotate { pivot: 0, dir: 1.0 }
        );
    }

    #[test]
    fn exactly_on_top_direction_is_forced_or_tossed() {
        let mut tie = TieBreak::new(3);
        // Another contact at 40° forces rolling towards +θ (away from it).
        assert_eq!(
            decide(&[touch(0.0, 0), touch(40.0, 1)], 0.0, &mut tie),
            Decision::Rotate { pivot: 0, dir: 1.0 }
        );
        assert_eq!(
            decide(&[touch(0.0, 0), touch(-40.0, 1)], 0.0, &mut tie),
            Decision::Rotate {
                pivot: 0,
                dir: -1.0
            }
        );
        // Alone on top: the coin decides, both sides occur, deterministically.
        let dirs: Vec<f64> = (0..64)
            .map(|_| match decide(&[touch(0.0, 0)], 0.0, &mut tie) {
                Decision::Rotate { dir, .. } => dir,
                d => panic!("{d:?}"),
            })
            .collect();
        assert!(dirs.contains(&1.0) && dirs.contains(&-1.0));
        let mut tie2 = TieBreak::new(3);
        let again: Vec<f64> = (0..64)
            .map(|_| match decide(&[touch(0.0, 0)], 0.0, &mut tie2) {
                Decision::Rotate { dir, .. } => dir,
                d => panic!("{d:?}"),
            })
            .collect();
        assert_eq!(dirs, again);
    }
}
