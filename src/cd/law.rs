//! The local contact problem of contact dynamics, solved exactly by status.
//!
//! Per contact the unknowns are the impulses `R = (Rn, Rt, M)` (normal,
//! tangential, rolling torque) and the local velocities `U = (un, ut, ωr)`,
//! related by `U = Uf + W R` where `Uf` is the local velocity without this
//! contact's impulse and `W` the 3×3 Delassus block of the two bodies. For
//! disks the normal row is decoupled (`W_nt = W_nr = 0`: a normal impulse
//! passes through both centres), so
//! 1. Signorini with zero restitution: `Rn = max(0, (un* − Uf_n)/W_nn)`, where
//!    `un* = −g/dt` makes the gap at the end of the step `g + dt·un ≥ 0`
//!    (an open gap closes exactly; an overlap is removed within the step); `Rn = 0` is the *open* status (`Rt = M = 0`);
//! 2. given `Rn`, the tangential and rolling rows form a strictly convex
//!    quadratic programme in `(Rt, M)` with the box `|Rt| ≤ μs Rn`,
//!    `|M| ≤ μr r Rn` (either bound may be infinite, `μr = 0` fixes `M = 0`).
//!    Its KKT conditions are exactly the laws: `ut = 0` unless `Rt` is at its
//!    bound with `ut` opposing it (sliding), `ωr = 0` unless `M` is at its
//!    bound with `ωr` opposing it (rolling: `M = −μr r Rn sign ωr`). We try the
//!    statuses stick, rolling, sliding, sliding-and-rolling in turn and return
//!    the one whose KKT conditions hold: an exact solution, not an iterative
//!    projection.

use crate::observe::ContactStatus;

/// The Delassus block `W` (symmetric; `W_nt = W_nr = 0` for disks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Delassus {
    pub nn: f64,
    pub tt: f64,
    pub tr: f64,
    pub rr: f64,
}

impl Delassus {
    /// Block of bodies a and b with inverse masses `ima`, `imb`, inverse
    /// moments `iia`, `iib` and lever arms `ra`, `rb` (centre to contact point).
    pub fn new(ima: f64, iia: f64, ra: f64, imb: f64, iib: f64, rb: f64) -> Self {
        Delassus {
            nn: ima + imb,
            tt: ima + imb + ra * ra * iia + rb * rb * iib,
            tr: ra * iia - rb * iib,
            rr: iia + iib,
        }
    }
}

/// Which laws a run simulates (chosen once per run from the scene's effects).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Law {
    /// Sliding friction coefficient; infinite means no sliding (the paper).
    pub mu_s: f64,
    /// Rolling friction coefficient `tan θc`; 0 means free rolling, infinite
    /// means no rolling at all (θc = 90°).
    pub mu_r: f64,
    /// Normal restitution (0 in the paper).
    pub restitution: f64,
}

impl Law {
    pub fn has_rolling_row(&self) -> bool {
        self.mu_r > 0.0
    }

    /// The same law without friction (no tangential, no rolling row): the
    /// law of a contact in the step in which it closes (`Solver::frictions`).
    pub fn frictionless(&self) -> Law {
        Law {
            mu_s: 0.0,
            mu_r: 0.0,
            restitution: self.restitution,
        }
    }
}

/// Solution of one local problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Local {
    pub rn: f64,
    pub rt: f64,
    pub m: f64,
    pub status: ContactStatus,
}

const KKT_TOL: f64 = 1e-12;

/// Solves the local problem for free local velocity `uf = (un, ut, ωr)`,
/// normal target velocity `un_min` and rolling radius `r_roll`.
#[inline]
pub fn solve(law: &Law, w: &Delassus, uf: [f64; 3], un_min: f64, r_roll: f64) -> Local {
    let rn = ((un_min - uf[0]) / w.nn).max(0.0);
    if rn <= 0.0 {
        return Local {
            rn: 0.0,
            rt: 0.0,
            m: 0.0,
            status: ContactStatus::Open,
        };
    }
    let bt = if law.mu_s.is_finite() {
        law.mu_s * rn
    } else {
        f64::INFINITY
    };
    if !law.has_rolling_row() {
        // One row: Rt alone, clamped (exact in 1D).
        let rt0 = -uf[1] / w.tt;
        let rt = rt0.clamp(-bt, bt);
        let status = if rt == rt0 {
            ContactStatus::Rolling
        } else {
            ContactStatus::Sliding
        };
        return Local {
            rn,
            rt,
            m: 0.0,
            status,
        };
    }
    let bm = if law.mu_r.is_finite() {
        law.mu_r * r_roll * rn
    } else {
        f64::INFINITY
    };
    let (rt, m, status) = box_qp(w, uf[1], uf[2], bt, bm);
    Local { rn, rt, m, status }
}

/// Minimises ½ xᵀAx + bᵀx over |x0| ≤ bt, |x1| ≤ bm, with A = [[tt, tr], [tr, rr]]
/// and b = (ut, ωr): the gradient is the post-impulse velocity (ut, ωr).
fn box_qp(w: &Delassus, ut: f64, wr: f64, bt: f64, bm: f64) -> (f64, f64, ContactStatus) {
    let det = w.tt * w.rr - w.tr * w.tr;
    // Stick: both velocities zero.
    let x0 = (-ut * w.rr + wr * w.tr) / det;
    let x1 = (-wr * w.tt + ut * w.tr) / det;
    if x0.abs() <= bt && x1.abs() <= bm {
        return (x0, x1, ContactStatus::Stick);
    }
    let grad = |x0: f64, x1: f64| (ut + w.tt * x0 + w.tr * x1, wr + w.tr * x0 + w.rr * x1);
    // A clamped variable at +bound needs its velocity ≤ 0, at −bound ≥ 0.
    let kkt = |x: f64, bound: f64, g: f64| {
        let s = bound.max(1.0) * KKT_TOL;
        if x >= bound - s {
            g <= s
        } else if x <= -bound + s {
            g >= -s
        } else {
            false
        }
    };
    // Rolling: M at its bound, Rt free with ut = 0.
    if bm.is_finite() {
        for m in [bm, -bm] {
            let rt = -(ut + w.tr * m) / w.tt;
            if rt.abs() <= bt && kkt(m, bm, grad(rt, m).1) {
                return (rt, m, ContactStatus::Rolling);
            }
        }
    }
    // Sliding: Rt at its bound, M free with ωr = 0.
    if bt.is_finite() {
        for rt in [bt, -bt] {
            let m = if bm > 0.0 {
                -(wr + w.tr * rt) / w.rr
            } else {
                0.0
            };
            if m.abs() <= bm && kkt(rt, bt, grad(rt, m).0) {
                return (rt, m, ContactStatus::Sliding);
            }
        }
        // Sliding and rolling: both at their bounds.
        if bm.is_finite() {
            for rt in [bt, -bt] {
                for m in [bm, -bm] {
                    let (g0, g1) = grad(rt, m);
                    if kkt(rt, bt, g0) && kkt(m, bm, g1) {
                        return (rt, m, ContactStatus::Sliding);
                    }
                }
            }
        }
    }
    // Unreachable for a strictly convex problem; project as a safe fallback.
    (x0.clamp(-bt, bt), x1.clamp(-bm, bm), ContactStatus::Sliding)
}

#[cfg(test)]
mod tests {
    use super::*;

    // A unit-mass disk of radius 1 (I = 1/2) on a fixed body.
    fn on_fixed() -> Delassus {
        Delassus::new(1.0, 2.0, 1.0, 0.0, 0.0, 0.0)
    }

    fn law(mu_r: f64) -> Law {
        Law {
            mu_s: f64::INFINITY,
            mu_r,
            restitution: 0.0,
        }
    }

    #[test]
    fn delassus_of_two_equal_disks_decouples_rolling() {
        let w = Delassus::new(1.0, 2.0, 1.0, 1.0, 2.0, 1.0);
        assert_eq!(
            w,
            Delassus {
                nn: 2.0,
                tt: 6.0,
                tr: 0.0,
                rr: 4.0
            }
        );
        let f = on_fixed();
        assert_eq!(
            f,
            Delassus {
                nn: 1.0,
                tt: 3.0,
                tr: 2.0,
                rr: 2.0
            }
        );
    }

    #[test]
    fn gravity_on_a_slope_sticks_below_the_critical_angle_and_rolls_above() {
        // Disk resting on a fixed disk at angle θ, gravity impulse m g dt = 1
        // per step. With n = (sin θ, cos θ) and t = (cos θ, −sin θ) the free
        // local velocity of (0, −1) is un = −cos θ, ut = sin θ, ωr = 0.
        for (theta_deg, tc_deg) in [(29.0, 30.0), (31.0, 30.0), (10.0, 45.0), (60.0, 45.0)] {
            let th = f64::to_radians(theta_deg);
            let uf = [-th.cos(), th.sin(), 0.0];
            let sol = solve(
                &law(f64::to_radians(tc_deg).tan()),
                &on_fixed(),
                uf,
                0.0,
                1.0,
            );
            // Normal: Rn = m g dt cos θ exactly.
            assert!((sol.rn - th.cos()).abs() < 1e-14);
            if theta_deg < tc_deg {
                // Statics: Rt = −m g sin θ, M = −r Rt, both velocities zero.
                assert_eq!(sol.status, ContactStatus::Stick);
                assert!((sol.rt + th.sin()).abs() < 1e-14, "{sol:?}");
                assert!((sol.m - th.sin()).abs() < 1e-14, "{sol:?}");
            } else {
                assert_eq!(sol.status, ContactStatus::Rolling);
                let mr = f64::to_radians(tc_deg).tan() * sol.rn;
                assert!(
                    (sol.m.abs() - mr).abs() < 1e-14,
                    "M at the rolling bound: {sol:?}"
                );
                // No slip after the impulse, and rolling against the torque.
                let w = on_fixed();
                let ut = uf[1] + w.tt * sol.rt + w.tr * sol.m;
                let wr = uf[2] + w.tr * sol.rt + w.rr * sol.m;
                assert!(ut.abs() < 1e-14);
                assert!(wr * sol.m < 0.0);
            }
        }
    }

    #[test]
    fn separating_contact_is_open_and_closing_gap_is_exact() {
        let w = on_fixed();
        let s = solve(&law(1.0), &w, [0.5, 0.3, 0.0], 0.0, 1.0);
        assert_eq!(s.status, ContactStatus::Open);
        assert_eq!((s.rn, s.rt, s.m), (0.0, 0.0, 0.0));
        // Approaching at −2 with a gap allowing −1.5 within the step: Rn = 0.5.
        let s = solve(&law(1.0), &w, [-2.0, 0.0, 0.0], -1.5, 1.0);
        assert!((s.rn - 0.5).abs() < 1e-15);
    }

    #[test]
    fn coulomb_sliding_caps_the_tangential_impulse() {
        let l = Law {
            mu_s: 0.2,
            mu_r: 0.0,
            restitution: 0.0,
        };
        let s = solve(&l, &on_fixed(), [-1.0, 2.0, 0.0], 0.0, 1.0);
        assert_eq!(s.status, ContactStatus::Sliding);
        assert!((s.rt + 0.2).abs() < 1e-15);
        let both = Law {
            mu_s: 0.2,
            mu_r: 0.1,
            restitution: 0.0,
        };
        let s = solve(&both, &on_fixed(), [-1.0, 2.0, 1.0], 0.0, 1.0);
        assert!(s.rt.abs() <= 0.2 + 1e-15 && s.m.abs() <= 0.1 + 1e-15);
        let w = on_fixed();
        let ut = 2.0 + w.tt * s.rt + w.tr * s.m;
        assert!(ut * s.rt <= 1e-12, "sliding opposes the impulse");
    }

    #[test]
    fn rigid_rolling_never_rolls() {
        let s = solve(
            &law(f64::INFINITY),
            &on_fixed(),
            [-0.1, 0.99, 0.0],
            0.0,
            1.0,
        );
        assert_eq!(s.status, ContactStatus::Stick);
    }
}
