//! A scene: everything that defines one run, as read from a TOML file and
//! overridden by command-line flags, then validated once before any work.
//!
//! Unknown keys are errors (a misspelt key must never be silently ignored),
//! and every value is checked against its documented range with a one-line
//! message naming the field. Lengths are SI metres unless the key ends in
//! `_d` (diameters).

mod validate;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the packing is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Geometric critical-angle deposition (paper §II A, Fig. 5a).
    Ca,
    /// Contact-dynamics deposition of the same release sequence (Fig. 5c).
    Cd,
    /// CA packing relaxed by contact dynamics until static (Fig. 5b).
    CaRelax,
}

impl Method {
    /// Every method, in the order the command line lists them.
    pub const ALL: [Method; 3] = [Method::Ca, Method::Cd, Method::CaRelax];

    /// The method's name in scene files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ca => "ca",
            Method::Cd => "cd",
            Method::CaRelax => "ca-relax",
        }
    }
}

/// What the deposited disks rest on at the bottom of the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SubstrateKind {
    /// A row of fixed contiguous disks with centres at y = r (the paper's).
    Row,
    /// A flat floor line at y = 0.
    Floor,
}

impl SubstrateKind {
    /// Every substrate, in the order the command line lists them.
    pub const ALL: [SubstrateKind; 2] = [SubstrateKind::Row, SubstrateKind::Floor];

    /// The substrate's name in scene files, on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            SubstrateKind::Row => "row",
            SubstrateKind::Floor => "floor",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoxSpec {
    /// Width of the periodic box, in diameters (≥ 2).
    pub width_d: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SubstrateSpec {
    pub kind: SubstrateKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiskSpec {
    /// Number of disks deposited (≥ 1).
    pub count: i64,
    /// Disk diameter in metres. The paper does not state it; 1 cm keeps the
    /// CD step displacement `vmax·dt` at 0.09 d.
    pub diameter_m: f64,
    /// Disk density in kg/m² (2D): only scales masses, so forces can be
    /// compared with the weight `m g`.
    pub density: f64,
}

/// CD: what must be at rest before the next disk is released.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NextRelease {
    /// Every disk of the bed slower than `rest_speed`.
    BedAtRest,
    /// The last released disk slower than `rest_speed` (slow collective
    /// motions elsewhere in the bed go on meanwhile).
    DiskAtRest,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReleaseSpec {
    /// Seed of the release-position sequence (x uniform in [0, W)). The same
    /// seed gives the same sequence for every method.
    pub seed: i64,
    /// CD: gap between the released disk's bottom and the highest disk top
    /// under it, in diameters.
    pub height_d: f64,
    /// CD: what must be at rest before the next release.
    pub next_when: NextRelease,
    /// CD: "at rest" means slower than this (m/s, |v| + r|ω|) for 10 steps...
    pub rest_speed: f64,
    /// ...or when this much simulated time has passed since the last release (s).
    pub max_wait_s: f64,
    /// CD: after the last disk, the bed counts as static when every disk is
    /// slower than `rest_speed`; the run stops at this simulated time cap (s).
    pub settle_cap_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Effects {
    /// Rolling friction `μr = tan θc` (the paper). Off means free rolling.
    pub rolling_friction: bool,
    /// Coulomb sliding friction coefficient; absent means no sliding at all
    /// (the paper's `μs = ∞`).
    pub sliding_friction: Option<f64>,
    /// Normal restitution coefficient (the paper: 0).
    pub restitution: f64,
}

/// Contact-dynamics solver parameters (paper §II C); see `docs/physics.md`.
/// Which normalised change between sweeps ends the Gauss–Seidel loop.
///
/// The change measured is that of the body velocities over one sweep
/// (`|Δv| + r|Δω|`, in units of `g dt`), not of the impulses: in a
/// hyperstatic packing without sliding the impulses are not unique, and
/// Gauss–Seidel drifts slowly along the indeterminate (self-stress)
/// directions, which move no body. An impulse criterion then never converges
/// (measured: a 40-disk bed stalling at 1e-3 for 200 sweeps) although the
/// motion, and the static balance, already are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Norm {
    /// Largest change over the bodies.
    Max,
    /// Quadratic mean of the changes over the bodies that have contacts.
    Quad,
}

/// Which algorithm solves the step problem (`cd.solver`). Both solve the same
/// Moreau–Jean step: the same laws, time step, barrier and targets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Exact quiescence check, then the active-set Newton method on the
    /// whole step (`cd/newton/`), with Gauss–Seidel as its counted fallback.
    Newton,
    /// Nonlinear Gauss–Seidel with its conjugate-gradient steps: the
    /// paper's method, kept to compare against.
    Nlgs,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CdSpec {
    /// Time step (s). Paper: 0.003.
    pub dt: f64,
    /// Gravity (m/s²). Paper: 100.
    pub gravity: f64,
    /// Velocity barrier (m/s): every disk's speed is capped. Paper: 0.3.
    pub vmax: f64,
    /// Gauss–Seidel convergence tolerance: largest body-velocity change over
    /// a pair of sweeps, in units of g·dt (see docs/choices.md, "Gauss–Seidel (`bench.md`)", for why 1e-5).
    pub tolerance: f64,
    /// Which norm of the impulse change the tolerance applies to.
    pub norm: Norm,
    /// Largest number of Gauss–Seidel sweeps in one time step.
    pub max_sweeps: i64,
    /// Gauss–Seidel relaxation ω in (0, 1]: each local solve moves the
    /// impulse by ω of the way to its solution (< 1 damps the cycles a
    /// non-associated rolling law allows).
    pub relaxation: f64,
    /// Visit the contacts in a freshly shuffled order every sweep.
    pub shuffle: bool,
    /// Alert distance of contact detection, in diameters.
    pub alert_d: f64,
    /// Conjugate-gradient steps: every 50 sweeps of a step Gauss–Seidel has
    /// not solved, a CG solve of the rows its statuses hold as equalities,
    /// applied up to the first bound it meets (no more in that step once
    /// less than a tenth of one could be applied). Unset (the default):
    /// on where the rolling law is stiff, `μr ≥ tan 70°`, where it holds
    /// rigid chains and CA packings that Gauss–Seidel alone lets topple and
    /// costs less; off below, where it costs up to 1.8× more
    /// (docs/choices.md, "Conjugate-gradient steps from 70 degrees").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub krylov: Option<bool>,
    /// The step solver: `newton` (the default: exact quiescence check, then
    /// an active-set method with a sparse Cholesky factorization, Gauss–Seidel
    /// as its counted fallback; docs/physics.md, "The Newton step solver") or
    /// `nlgs` (the paper's nonlinear Gauss–Seidel with the CG steps, kept to
    /// compare against). Keys at their defaults are not written out, so a
    /// results key names the scene as this version runs it; granrec 0.1 had
    /// `nlgs` as the default, and its CD records are refused
    /// (`sweep::read_results`).
    #[serde(skip_serializing_if = "is_newton")]
    pub solver: SolverKind,
    /// Newton: largest law residual of a solved step, in g·dt.
    #[serde(skip_serializing_if = "is_default_law_tolerance")]
    pub law_tolerance: f64,
    /// Newton: proximal regularisation ε of the factorized Delassus matrix
    /// (in units of a disk's `1/m`).
    #[serde(skip_serializing_if = "is_default_regularization")]
    pub regularization: f64,
    /// Newton: linear solves in each of the three rounds that follow the
    /// first, each after Gauss–Seidel sweeps that correct the statuses
    /// (then the fallback).
    #[serde(skip_serializing_if = "is_default_newton_max_iterations")]
    pub newton_max_iterations: i64,
    /// Newton: linear solves of the first round (docs/physics.md, "What
    /// limits it now", *A longer first round*): a whole step whose statuses
    /// change one at a time needs more than 40 in a tall bed, and the
    /// rounds after the first start again from Gauss–Seidel's statuses.
    /// The default, 40, is every round's cap, as before the key existed.
    #[serde(skip_serializing_if = "is_default_newton_first_round")]
    pub newton_first_round: i64,
    /// Newton: solve a step on its moving part with the bed at rest held
    /// fixed, and correct the bed's impulses to carry it, before the whole
    /// step is solved (docs/physics.md, "The split at the bed at rest").
    /// Exact either way: the split's result is kept only when every law of
    /// the whole step holds. `false` solves every step whole.
    #[serde(skip_serializing_if = "is_true")]
    pub split: bool,
    /// Newton: where the gap projection's position Gauss–Seidel stalls, a
    /// direct (Gauss–Newton) phase on the gaps it is closing
    /// (docs/physics.md, "The projection's direct phase"; the default
    /// from docs/choices.md, "The projection's direct phase: on below 12.5
    /// degrees"). Unset (the
    /// default): on where the rolling law is weak, `μr < tan 12.5°`, where
    /// it removes nearly all unconverged steps; off above, where the sweeps
    /// alone do as well at half the cost (`cd::projection_direct_by_default`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub projection_direct: Option<bool>,
}
fn is_true(b: &bool) -> bool {
    *b
}

const DEFAULT_LAW_TOLERANCE: f64 = 1e-7;
const DEFAULT_REGULARIZATION: f64 = 1e-8;
const DEFAULT_NEWTON_MAX_ITERATIONS: i64 = 40;
const DEFAULT_NEWTON_FIRST_ROUND: i64 = 40;
fn is_newton(s: &SolverKind) -> bool {
    *s == SolverKind::Newton
}
fn is_default_law_tolerance(x: &f64) -> bool {
    *x == DEFAULT_LAW_TOLERANCE
}
fn is_default_regularization(x: &f64) -> bool {
    *x == DEFAULT_REGULARIZATION
}
fn is_default_newton_max_iterations(x: &i64) -> bool {
    *x == DEFAULT_NEWTON_MAX_ITERATIONS
}
fn is_default_newton_first_round(x: &i64) -> bool {
    *x == DEFAULT_NEWTON_FIRST_ROUND
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scene {
    pub method: Method,
    /// Critical angle θc in degrees, in [0, 90].
    pub theta_c_deg: f64,
    #[serde(rename = "box")]
    pub box_: BoxSpec,
    pub substrate: SubstrateSpec,
    pub disks: DiskSpec,
    pub release: ReleaseSpec,
    pub effects: Effects,
    pub cd: CdSpec,
}

impl Default for BoxSpec {
    fn default() -> Self {
        BoxSpec { width_d: 32.0 }
    }
}
impl Default for SubstrateSpec {
    fn default() -> Self {
        SubstrateSpec {
            kind: SubstrateKind::Row,
        }
    }
}
impl Default for DiskSpec {
    fn default() -> Self {
        DiskSpec {
            count: 1000,
            diameter_m: 0.01,
            density: 1.0,
        }
    }
}
impl Default for ReleaseSpec {
    fn default() -> Self {
        ReleaseSpec {
            seed: 1,
            height_d: 0.1,
            next_when: NextRelease::BedAtRest,
            rest_speed: 0.003,
            max_wait_s: 1.0,
            settle_cap_s: 20.0,
        }
    }
}
impl Default for Effects {
    fn default() -> Self {
        Effects {
            rolling_friction: true,
            sliding_friction: None,
            restitution: 0.0,
        }
    }
}
impl Default for CdSpec {
    fn default() -> Self {
        CdSpec {
            dt: 0.003,
            gravity: 100.0,
            vmax: 0.3,
            tolerance: 1e-5,
            norm: Norm::Max,
            max_sweeps: 1000,
            relaxation: 0.8,
            shuffle: false,
            alert_d: 0.1,
            krylov: None,
            solver: SolverKind::Newton,
            law_tolerance: DEFAULT_LAW_TOLERANCE,
            regularization: DEFAULT_REGULARIZATION,
            newton_max_iterations: DEFAULT_NEWTON_MAX_ITERATIONS,
            newton_first_round: DEFAULT_NEWTON_FIRST_ROUND,
            split: true,
            projection_direct: None,
        }
    }
}
impl Default for Scene {
    fn default() -> Self {
        Scene {
            method: Method::Ca,
            theta_c_deg: 40.0,
            box_: BoxSpec::default(),
            substrate: SubstrateSpec::default(),
            disks: DiskSpec::default(),
            release: ReleaseSpec::default(),
            effects: Effects::default(),
            cd: CdSpec::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scene_is_valid_and_round_trips() {
        let s = Scene::default();
        s.validate().unwrap();
        let back = Scene::from_toml(&s.to_toml()).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn documented_defaults() {
        // The paper's CD parameters (§II C) and SPEC's defaults.
        let s = Scene::default();
        assert_eq!(s.cd.dt, 0.003);
        assert_eq!(s.cd.gravity, 100.0);
        assert_eq!(s.cd.vmax, 0.3);
        assert_eq!(s.box_.width_d, 32.0);
        assert_eq!(s.disks.count, 1000);
        assert_eq!(s.substrate.kind, SubstrateKind::Row);
        assert_eq!(s.effects.restitution, 0.0);
        assert_eq!(s.effects.sliding_friction, None);
        // Inertia number α = vmax / (g dt) = 1.
        assert!((s.cd.vmax / (s.cd.gravity * s.cd.dt) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn unknown_key_is_an_error_with_its_line() {
        let e = Scene::from_toml("theta_c_deg = 10\n[disks]\ncuont = 5\n").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("line 3") && m.contains("cuont"), "{m}");
    }

    #[test]
    fn a_time_step_that_lets_the_barrier_cut_gravity_is_refused() {
        // Pins a rule found by the hard cases: with g·dt > vmax the barrier
        // takes part of every resting disk's weight away (force imbalance
        // 0.82 m g at dt = 0.0167 s, vmax = 0.3 m/s). The paper's α = 1 is the limit.
        let mut s = Scene::default();
        assert!(s.validate().is_ok(), "the paper's α = 1 is allowed");
        s.cd.dt = 0.006;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("cd.dt") && e.contains("vmax / g"), "{e}");
        s.cd.vmax = 0.6;
        assert!(s.validate().is_ok(), "α = 1 again at dt = 0.006");
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        let cases: [(&str, &str); 5] = [
            ("theta_c_deg = 91", "theta_c_deg"),
            ("theta_c_deg = nan", "theta_c_deg"),
            ("[disks]\ncount = 0", "disks.count"),
            ("[box]\nwidth_d = 1.5", "box.width_d"),
            ("[release]\nseed = -1", "release.seed"),
        ];
        for (text, field) in cases {
            let e = Scene::from_toml(text)
                .unwrap()
                .validate()
                .unwrap_err()
                .to_string();
            assert!(e.starts_with(field), "{text}: {e}");
            assert!(!e.contains('\n'));
        }
    }
}
