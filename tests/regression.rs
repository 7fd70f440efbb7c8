//! Regression hashes, as Box2D's determinism test does: the exact end state
//! of a small CA run and a small CD run — every position and velocity, bit
//! for bit (`f64::to_bits`) — hashed with SHA-256 and compared with the
//! values committed below. Any change of the physics, intended or not, is a
//! visible change of a hash; the same values must come out with and without
//! the `rerun` feature (`.ci/run` runs this file both ways).
//!
//! The scenes spell out every setting, so that a change of a default does
//! not move them: when a new scene key is added, add it to the scenes here
//! with the value that reproduces the old behaviour.
//!
//! To regenerate after a deliberate change of the physics:
//! `GRANREC_PRINT_HASHES=1 cargo test --release --test regression -- --nocapture`
//! prints the new values; paste them into `HASHES` and say why in the commit.

use granrec::deposition::run;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::Scene;
use sha2::{Digest, Sha256};

/// The committed hashes: (test, SHA-256 of the end state).
const HASHES: [(&str, &str); 3] = [
    // 208 bodies (8 substrate disks).
    (
        "ca",
        "9db799e5df4986b06c618a41f724227737702836c23f428b03c90a73b0947e7f",
    ),
    // 28 bodies, 348 CD steps.
    (
        "cd",
        "e1ae8eed6f7ad1ee8257a47aca3c6b0ca7f58d1c34044cc27bb959a9324fd2ce",
    ),
    // 48 bodies, 783 CD steps.
    (
        "cd-newton",
        "79a00a210839530c90df28a438df5b7ca770d217201ed68c8bb4470e30446630",
    ),
];

/// Every setting of both scenes; only the method and size differ.
const SCENE: &str = r#"
theta_c_deg = 40.0
[box]
width_d = 8.0
[substrate]
kind = "row"
[disks]
diameter_m = 0.01
density = 1.0
[release]
seed = 1
height_d = 0.1
next_when = "bed-at-rest"
rest_speed = 0.003
max_wait_s = 1.0
settle_cap_s = 20.0
[effects]
rolling_friction = true
# sliding_friction absent: no sliding
restitution = 0.0
[cd]
dt = 0.003
gravity = 100.0
vmax = 0.3
tolerance = 1e-5
norm = "max"
max_sweeps = 1000
relaxation = 0.8
shuffle = false
alert_d = 0.1
krylov = false
solver = "nlgs"
"#;

/// The Newton solver's keys, every one explicit, in place of `solver = "nlgs"`.
const NEWTON: &str = r#"solver = "newton"
law_tolerance = 1e-7
regularization = 1e-8
newton_max_iterations = 40
newton_first_round = 40
split = true
projection_direct = false
"#;

fn scene(method: &str, count: usize) -> Scene {
    let text = format!("method = \"{method}\"\n{SCENE}");
    let text = text.replace("[disks]\n", &format!("[disks]\ncount = {count}\n"));
    let s = Scene::from_toml(&text).unwrap();
    s.validate().unwrap();
    s
}

/// Keeps the velocities of the last CD step: the end state's.
#[derive(Default)]
struct LastStep {
    steps: u64,
    velocities: Vec<[f64; 2]>,
    omegas: Vec<f64>,
}

impl Observer for LastStep {
    fn cd_step(&mut self, v: &CdStepView) {
        self.steps += 1;
        self.velocities = v.velocities.iter().map(|u| [u.x, u.y]).collect();
        self.omegas = v.omegas.to_vec();
    }
}

/// SHA-256 of the end state: body count, then every position, radius,
/// velocity and angular velocity as the bits of its f64, little-endian.
fn end_state_hash(s: &Scene) -> (String, usize, u64) {
    let mut last = LastStep::default();
    let out = run(s, &mut last).unwrap();
    let bed = &out.bed;
    let mut h = Sha256::new();
    h.update((bed.len() as u64).to_le_bytes());
    for (p, r) in bed.pos.iter().zip(&bed.radius) {
        for x in [p.x, p.y, *r] {
            h.update(x.to_bits().to_le_bytes());
        }
    }
    h.update((last.velocities.len() as u64).to_le_bytes());
    for (v, w) in last.velocities.iter().zip(&last.omegas) {
        for x in [v[0], v[1], *w] {
            h.update(x.to_bits().to_le_bytes());
        }
    }
    let hex = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    (hex, bed.len(), last.steps)
}

fn check(name: &str, s: &Scene) {
    let (got, bodies, steps) = end_state_hash(s);
    let want = HASHES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, h)| *h)
        .unwrap();
    if std::env::var_os("GRANREC_PRINT_HASHES").is_some() {
        println!("    (\"{name}\", \"{got}\"),  // {bodies} bodies, {steps} CD steps");
    }
    assert_eq!(
        got, want,
        "{name}: the end state changed ({bodies} bodies, {steps} CD steps); if the physics was \
         changed on purpose, regenerate HASHES (see the top of tests/regression.rs)"
    );
}

#[test]
fn a_small_ca_run_ends_in_the_committed_state() {
    // 200 disks at θc = 40° on 8 contiguous substrate disks, seed 1. CA is
    // geometric: no velocities, the positions are the state.
    let s = scene("ca", 200);
    check("ca", &s);
}

#[test]
fn a_small_cd_run_ends_in_the_committed_state() {
    // 20 disks at θc = 40° on 8 contiguous substrate disks, seed 1,
    // Gauss–Seidel alone (krylov = false), every CD setting explicit.
    let s = scene("cd", 20);
    assert!(s.cd.krylov == Some(false) && s.effects.sliding_friction.is_none());
    check("cd", &s);
}

#[test]
fn a_small_newton_cd_run_ends_in_the_committed_state() {
    // 40 disks at θc = 40° on 8 contiguous substrate disks, seed 1, with the
    // default step solver (Newton, the split, the projection's sweeps alone
    // as at every θc from 12.5° up), every setting explicit.
    let s = scene("cd", 40);
    let text = s.to_toml().replace("solver = \"nlgs\"\n", NEWTON);
    let s = Scene::from_toml(&text).unwrap();
    assert_eq!(s.cd.solver, granrec::cd::SolverKind::Newton);
    check("cd-newton", &s);
}

#[test]
fn the_hash_sees_a_change_in_the_last_bits() {
    // The hash is of the state, not of something that stays put: a run
    // twice gives the same hash, gravity nudged by 1e-12 relative or
    // one disk more gives another, and the CD velocities are in it.
    let s = scene("cd", 20);
    let (a, _, steps) = end_state_hash(&s);
    assert!(steps > 0);
    assert_eq!(end_state_hash(&s).0, a, "not deterministic");
    let mut t = s.clone();
    t.cd.gravity *= 1.0 + 1e-12;
    assert_ne!(end_state_hash(&t).0, a, "a nudged gravity left the hash");
    let c = scene("ca", 200);
    assert_ne!(end_state_hash(&scene("ca", 201)).0, end_state_hash(&c).0);
}
