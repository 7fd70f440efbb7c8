//! Helpers shared by the integration tests.
#![allow(dead_code)]

use granrec::scene::{Method, Scene};
use granrec::world::bed::{Bed, Other};
use std::path::PathBuf;
use std::process::{Command, Output};

/// The scene's substrate plus fixed disks at the given centres (in d) and
/// free disks on top.
pub fn bed_with(s: &Scene, fixed: &[(f64, f64)], free: &[(f64, f64)]) -> Bed {
    let d = s.diameter();
    let mut bed = Bed::new(s);
    for &(x, y) in fixed {
        bed.push(glam::DVec2::new(x * d, y * d), s.radius());
    }
    bed.n_fixed += fixed.len();
    for &(x, y) in free {
        bed.push(glam::DVec2::new(x * d, y * d), s.radius());
    }
    bed
}

pub fn ca_scene(theta_c_deg: f64, count: i64, seed: i64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Ca;
    s.theta_c_deg = theta_c_deg;
    s.disks.count = count;
    s.release.seed = seed;
    s
}

/// Contact angle of body `a` on `b` (vector from b's image to a, from vertical).
pub fn angle_on(bed: &Bed, a: usize, b: Other, shift: f64) -> f64 {
    match b {
        Other::Floor => 0.0,
        Other::Body(b) => {
            let d = bed.pos[a] - (bed.pos[b] + glam::DVec2::new(shift, 0.0));
            d.x.atan2(d.y)
        }
    }
}

/// The end state every CD run must reach (SPEC; docs/physics.md). The force
/// and torque residuals are those of the last step's impulses against the
/// weight: at rest the velocity change per step is below the solver tolerance
/// (1e-5 g dt) plus the rest speed's share, so 1e-2 m g is a loose bound that
/// a wrong law (a missing rolling torque, a lost impulse) exceeds by far.
/// `force_tol` bounds the force imbalance (m g); the torque bound is 1e-2.
pub fn assert_cd_end_state(
    what: &str,
    out: &granrec::deposition::RunOutput,
    s: &Scene,
    force_tol: f64,
) {
    let cd = out.cd.as_ref().expect("a CD run");
    assert!(
        out.bed.pos.iter().all(|p| p.is_finite()),
        "{what}: NaN position"
    );
    // `settled` (10 quiet steps in a row) can miss by a noisy step; what must
    // hold is the end state itself.
    assert!(
        cd.final_force_imbalance < force_tol,
        "{what}: force imbalance {} m g",
        cd.final_force_imbalance
    );
    assert!(
        cd.final_torque_imbalance < 1e-2,
        "{what}: torque imbalance {} m g r",
        cd.final_torque_imbalance
    );
    assert!(
        cd.final_max_overlap_d < 1e-3,
        "{what}: overlap {} d",
        cd.final_max_overlap_d
    );
    assert!(
        cd.final_max_speed < s.release.rest_speed,
        "{what}: still moving at {}",
        cd.final_max_speed
    );
    let m = s.disks.density * std::f64::consts::PI * s.radius().powi(2);
    let ke_rest = 0.5 * m * s.release.rest_speed.powi(2) * out.bed.n_deposited() as f64;
    assert!(
        cd.final_kinetic_energy < ke_rest,
        "{what}: kinetic energy {}",
        cd.final_kinetic_energy
    );
}

/// The granrec binary run with `args`.
pub fn granrec(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// A fresh temporary directory for one test.
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granrec-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Asserts a one-line error mentioning `needle`, a non-zero exit and no panic.
pub fn fails_with(args: &[&str], needle: &str) {
    let out = granrec(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert_ne!(out.status.code(), Some(101), "{args:?} panicked: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(
        err.contains(needle),
        "{args:?}: {err:?} does not mention {needle:?}"
    );
    assert!(err.starts_with("granrec: error: "), "{err}");
}
