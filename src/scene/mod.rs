//! A scene: everything that defines one run, as read from a TOML file and
//! overridden by command-line flags, then validated once before any work.
//!
//! Unknown keys are errors (a misspelt key must never be silently ignored),
//! and every value is checked against its documented range with a one-line
//! message naming the field. Lengths are SI metres unless the key ends in
//! `_d` (diameters).

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the packing is built.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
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
    pub fn name(self) -> &'static str {
        match self {
            Method::Ca => "ca",
            Method::Cd => "cd",
            Method::CaRelax => "ca-relax",
        }
    }
}

/// What the deposited disks rest on at the bottom of the box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SubstrateKind {
    /// A row of fixed contiguous disks with centres at y = r (the paper's).
    Row,
    /// A flat floor line at y = 0.
    Floor,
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
    /// a pair of sweeps, in units of g·dt (see docs/physics.md for why 1e-5).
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
    /// (docs/physics.md, "Conjugate-gradient steps").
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
    /// Newton: linear solves per round before Gauss–Seidel corrects the
    /// statuses (three rounds, then the fallback).
    #[serde(skip_serializing_if = "is_default_newton_max_iterations")]
    pub newton_max_iterations: i64,
    /// Newton: solve a step on its moving part with the bed at rest held
    /// fixed, and correct the bed's impulses to carry it, before the whole
    /// step is solved (docs/physics.md, "The split at the bed at rest").
    /// Exact either way: the split's result is kept only when every law of
    /// the whole step holds. `false` solves every step whole.
    #[serde(skip_serializing_if = "is_true")]
    pub split: bool,
    /// Newton: where the gap projection's position Gauss–Seidel stalls, a
    /// direct (Gauss–Newton) phase on the gaps it is closing
    /// (docs/physics.md, "The projection's direct phase"). Unset (the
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

fn check(ok: bool, field: &str, range: &str, value: impl std::fmt::Display) -> Result<()> {
    if ok {
        Ok(())
    } else {
        bail!("{field} = {value} is out of range: must be {range}")
    }
}

impl Scene {
    /// Reads a scene file. Errors name the file, the line and the key.
    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        Self::from_toml(&text).with_context(|| format!("scene file {}", path.display()))
    }

    pub fn from_toml(text: &str) -> Result<Scene> {
        toml::from_str::<Scene>(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e.message().replace('\n', " ");
            match line {
                Some(l) => anyhow::anyhow!("line {l}: {msg}"),
                None => anyhow::anyhow!("{msg}"),
            }
        })
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    /// Checks every value against its documented range.
    pub fn validate(&self) -> Result<()> {
        let t = self.theta_c_deg;
        check(
            t.is_finite() && (0.0..=90.0).contains(&t),
            "theta_c_deg (--theta-c)",
            "in [0, 90] degrees",
            t,
        )?;
        let w = self.box_.width_d;
        check(
            w.is_finite() && (2.0..=1e7).contains(&w),
            "box.width_d (--width)",
            "in [2, 1e7] diameters",
            w,
        )?;
        let n = self.disks.count;
        check(
            (1..=100_000_000).contains(&n),
            "disks.count (--particles)",
            "in [1, 1e8]",
            n,
        )?;
        let d = self.disks.diameter_m;
        check(
            d.is_finite() && d > 0.0 && d <= 1e3,
            "disks.diameter_m",
            "in (0, 1000] m",
            d,
        )?;
        let rho = self.disks.density;
        check(
            rho.is_finite() && rho > 0.0,
            "disks.density",
            "positive and finite",
            rho,
        )?;
        let s = self.release.seed;
        check(s >= 0, "release.seed (--seed)", "a non-negative integer", s)?;
        let h = self.release.height_d;
        check(
            h.is_finite() && (0.0..=1e3).contains(&h),
            "release.height_d",
            "in [0, 1000] diameters",
            h,
        )?;
        let v = self.release.rest_speed;
        check(
            v.is_finite() && v > 0.0,
            "release.rest_speed",
            "positive and finite (m/s)",
            v,
        )?;
        let mw = self.release.max_wait_s;
        check(
            mw.is_finite() && mw > 0.0,
            "release.max_wait_s",
            "positive and finite (s)",
            mw,
        )?;
        let sc = self.release.settle_cap_s;
        check(
            sc.is_finite() && sc >= 0.0,
            "release.settle_cap_s",
            "non-negative and finite (s)",
            sc,
        )?;
        if let Some(mu) = self.effects.sliding_friction {
            check(
                mu.is_finite() && mu >= 0.0,
                "effects.sliding_friction",
                "non-negative and finite (omit it for no sliding)",
                mu,
            )?;
        }
        let e = self.effects.restitution;
        check(
            e.is_finite() && (0.0..=1.0).contains(&e),
            "effects.restitution",
            "in [0, 1]",
            e,
        )?;
        let c = &self.cd;
        check(
            c.dt.is_finite() && c.dt > 0.0 && c.dt <= 1.0,
            "cd.dt",
            "in (0, 1] s",
            c.dt,
        )?;
        check(
            c.gravity.is_finite() && c.gravity > 0.0,
            "cd.gravity",
            "positive and finite (m/s²)",
            c.gravity,
        )?;
        check(
            c.vmax.is_finite() && c.vmax > 0.0,
            "cd.vmax",
            "positive and finite (m/s)",
            c.vmax,
        )?;
        // One step may move a disk by at most half a diameter, or contacts
        // would be missed (the alert distance must cover a step).
        check(
            c.vmax * c.dt <= 0.5 * d,
            "cd.vmax",
            &format!("at most 0.5 d / dt = {} m/s", 0.5 * d / c.dt),
            c.vmax,
        )?;
        // The barrier caps the free velocity, gravity's increment included: a
        // disk at rest must receive its whole weight g·dt from its contacts,
        // so the barrier must not cut it (α = vmax/(g dt) ≥ 1, the paper's
        // α = 1 is the limit). With g·dt > vmax every disk at rest is short
        // of 1 − α of its weight and no static balance exists (measured: a
        // force imbalance of 0.82 m g at dt = 0.0167 s).
        check(
            c.gravity * c.dt <= c.vmax * (1.0 + 1e-9),
            "cd.dt",
            &format!(
                "at most vmax / g = {} s (the velocity barrier would cut gravity)",
                c.vmax / c.gravity
            ),
            c.dt,
        )?;
        check(
            c.tolerance.is_finite() && c.tolerance > 0.0 && c.tolerance < 1.0,
            "cd.tolerance",
            "in (0, 1)",
            c.tolerance,
        )?;
        check(
            c.relaxation.is_finite() && c.relaxation > 0.0 && c.relaxation <= 1.0,
            "cd.relaxation",
            "in (0, 1]",
            c.relaxation,
        )?;
        check(
            (1..=1_000_000).contains(&c.max_sweeps),
            "cd.max_sweeps",
            "in [1, 1e6]",
            c.max_sweeps,
        )?;
        check(
            c.alert_d.is_finite() && c.alert_d > 0.0 && c.alert_d <= 1.0,
            "cd.alert_d",
            "in (0, 1] diameters",
            c.alert_d,
        )?;
        check(
            c.law_tolerance.is_finite() && c.law_tolerance >= 1e-13 && c.law_tolerance < 1.0,
            "cd.law_tolerance",
            "in [1e-13, 1) g·dt",
            c.law_tolerance,
        )?;
        check(
            c.regularization.is_finite() && c.regularization >= 1e-14 && c.regularization <= 1e-3,
            "cd.regularization",
            "in [1e-14, 1e-3]",
            c.regularization,
        )?;
        check(
            (1..=10_000).contains(&c.newton_max_iterations),
            "cd.newton_max_iterations",
            "in [1, 1e4]",
            c.newton_max_iterations,
        )?;
        Ok(())
    }

    /// A rough upper estimate of the memory one run of this scene takes,
    /// in bytes: per body (deposited and substrate disks) 250 B for CA and
    /// 2 kB with the CD solver's velocities, contacts and rows (measured
    /// peaks: 160 MB for 10⁶ CA disks, 6.6 MB for a 3000-disk CA-relax),
    /// and 32 B per grid cell of a bed at least 0.3 dense.
    pub fn memory_estimate(&self) -> f64 {
        let n = self.disks.count as f64;
        let w = self.box_.width_d;
        let fixed = match self.substrate.kind {
            SubstrateKind::Row => w.floor(),
            SubstrateKind::Floor => 0.0,
        };
        let per_body = match self.method {
            Method::Ca => 250.0,
            Method::Cd | Method::CaRelax => 2000.0,
        };
        let height_d = n * std::f64::consts::FRAC_PI_4 / (0.3 * w) + 2.0;
        per_body * (n + fixed) + 32.0 * w * (height_d + 1.0)
    }

    /// Refuses, before any allocation, a scene whose runs (`parallel` of
    /// them at once) would need more memory than the machine has available
    /// (`MemAvailable` of /proc/meminfo; no check where it cannot be read).
    pub fn check_memory(&self, parallel: usize) -> Result<()> {
        let need = self.memory_estimate() * parallel.max(1) as f64;
        let Some(avail) = available_memory() else {
            return Ok(());
        };
        if need > avail {
            bail!(
                "disks.count (--particles) = {} with box.width_d (--width) = {}: {}{} need \
                 about {:.1} GB of memory, more than the {:.1} GB available",
                self.disks.count,
                self.box_.width_d,
                if parallel > 1 {
                    format!("{parallel} {} runs at once", self.method.name())
                } else {
                    format!("a {} run would", self.method.name())
                },
                if parallel > 1 { " would" } else { "" },
                need / 1e9,
                avail / 1e9
            );
        }
        Ok(())
    }

    pub fn diameter(&self) -> f64 {
        self.disks.diameter_m
    }
    pub fn radius(&self) -> f64 {
        0.5 * self.disks.diameter_m
    }
    pub fn width(&self) -> f64 {
        self.box_.width_d * self.disks.diameter_m
    }
    pub fn theta_c(&self) -> f64 {
        self.theta_c_deg.to_radians()
    }
    pub fn count(&self) -> usize {
        self.disks.count as usize
    }
    pub fn seed(&self) -> u64 {
        self.release.seed as u64
    }
}

/// Memory this process may still take, in bytes, if known: the machine's
/// available memory (`MemAvailable`, Linux), or the process's address-space
/// limit (`ulimit -v`) when that is lower.
fn available_memory() -> Option<f64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024.0)
        });
    let limit = address_space_limit();
    match (meminfo, limit) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

#[cfg(unix)]
fn address_space_limit() -> Option<f64> {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit through a valid pointer.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut r) } == 0;
    (ok && r.rlim_cur != libc::RLIM_INFINITY).then_some(r.rlim_cur as f64)
}

#[cfg(not(unix))]
fn address_space_limit() -> Option<f64> {
    None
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
