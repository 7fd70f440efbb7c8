//! Static admissibility (`granrec::analysis::statics`) against hand-solved cases, and
//! what it says of CA packings: where the CD–CA gap at high θc is demanded by
//! the contact laws and where it could only be a solver's error.

mod common;

use glam::DVec2;
use granrec::analysis::statics::{Solver, Statics, check, check_with};
use granrec::cd::CdParams;
use granrec::deposition::{deposit_ca, run};
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::Bed;

fn scene(theta_c_deg: f64) -> Scene {
    let mut s = Scene::default();
    s.theta_c_deg = theta_c_deg;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 16.0;
    s
}

/// One fixed disk at (8, 3) d and free disks at the given centres (d).
fn bed_with(s: &Scene, free: &[(f64, f64)]) -> Bed {
    common::bed_with(s, &[(8.0, 3.0)], free)
}

/// `k` disks in a straight line from the fixed disk at `theta` from the
/// vertical (each touching the one before).
fn branch(s: &Scene, k: usize, theta_deg: f64) -> Bed {
    let (sn, cs) = theta_deg.to_radians().sin_cos();
    let free: Vec<(f64, f64)> = (1..=k)
        .map(|i| (8.0 + i as f64 * sn, 3.0 + i as f64 * cs))
        .collect();
    bed_with(s, &free)
}

/// The verdict of [`check`], after asserting that both methods, the
/// simplex and the interior-point method, reach it on their own.
fn verdict(s: &Scene, bed: &Bed) -> Statics {
    let law = CdParams::from_scene(s).law;
    let tol = 1e-9 * s.diameter();
    let v = check(bed, &law, tol).unwrap();
    for solver in [Solver::Simplex, Solver::InteriorPoint] {
        assert_eq!(check_with(bed, &law, tol, solver).unwrap(), v, "{solver:?}");
    }
    v
}

/// Asserts that a line of `k` disks on the fixed disk is static at
/// `limit − margin` degrees from the vertical and not at `limit + margin`.
fn assert_holds_up_to(s: &Scene, k: usize, limit: f64, margin: f64) {
    let tc = s.theta_c_deg;
    let below = verdict(s, &branch(s, k, limit - margin));
    assert_eq!(
        below,
        Statics::Admissible,
        "θc {tc}: {k} disks at {limit}° − {margin}°"
    );
    let above = verdict(s, &branch(s, k, limit + margin));
    assert_eq!(
        above,
        Statics::Inadmissible,
        "θc {tc}: {k} disks at {limit}° + {margin}°"
    );
}

#[test]
fn one_disk_on_one_is_static_exactly_up_to_the_critical_angle() {
    // Torque balance about the contact point: m g r sin θ = |M| ≤ μr r Rn
    // with Rn = m g cos θ, i.e. tan θ ≤ tan θc: the CA rule.
    for tc in [10.0, 30.0, 45.0, 70.0, 85.0] {
        assert_holds_up_to(&scene(tc), 1, tc, 1.0);
    }
    // θc = 0: no rolling torque; only the exact top is static. θc = 90°:
    // any contact above the equator holds.
    let s = scene(0.0);
    assert_eq!(verdict(&s, &branch(&s, 1, 0.0)), Statics::Admissible);
    assert_eq!(verdict(&s, &branch(&s, 1, 0.5)), Statics::Inadmissible);
    let s = scene(90.0);
    assert_eq!(verdict(&s, &branch(&s, 1, 89.0)), Statics::Admissible);
}

#[test]
fn finite_sliding_friction_and_unequal_radii_bound_the_static_angle() {
    // One disk on one: force balance gives Rn = w cos θ, Rt = −w sin θ,
    // torque balance about its centre M = ra w sin θ. With Coulomb μs the
    // disk holds iff tan θ ≤ μs as well as the rolling bound.
    let mut s = scene(45.0);
    s.effects.sliding_friction = Some(0.5);
    let limit = 0.5f64.atan().to_degrees(); // 26.57°
    assert_holds_up_to(&s, 1, limit, 0.5);
    // A disk of half the radius on a fixed one: the rolling radius
    // 2 ra rb/(ra + rb) = 2r/3 against the lever ra = r/2 gives
    // tan θ ≤ (4/3) tan θc; at θc = 30°, θ ≤ 37.59°.
    let s = scene(30.0);
    let limit = (4.0 / 3.0 * 30f64.to_radians().tan()).atan().to_degrees();
    let d = s.diameter();
    for (theta, want) in [
        (limit - 0.5, Statics::Admissible),
        (limit + 0.5, Statics::Inadmissible),
    ] {
        let (sn, cs) = theta.to_radians().sin_cos();
        let mut bed = Bed::new(&s);
        bed.push(DVec2::new(8.0 * d, 3.0 * d), s.radius());
        bed.n_fixed = 1;
        let reach = 0.75 * d; // r + r/2
        bed.push(
            DVec2::new(8.0 * d + reach * sn, 3.0 * d + reach * cs),
            0.5 * s.radius(),
        );
        assert_eq!(verdict(&s, &bed), want, "θ = {theta}");
    }
}

#[test]
fn a_disk_in_a_pocket_is_static_without_rolling_friction() {
    let s = scene(0.0);
    let bed = common::bed_with(
        &s,
        &[(8.0, 3.0), (9.0, 3.0)],
        &[(8.5, 3.0 + 0.75f64.sqrt())],
    );
    assert_eq!(verdict(&s, &bed), Statics::Admissible);
}

#[test]
fn two_disks_in_a_line_hold_only_to_half_the_rolling_friction() {
    // Two disks in a line at θ on a fixed disk: each contact alone passes the
    // CA rule (θ < θc), but the root contact carries Rn = 2 m g cos θ and,
    // about its point, the torque m g r sin θ (1 + 3): it holds iff
    // tan θ ≤ tan θc / 2. At θc = 60°: θ ≤ 40.89°.
    let s = scene(60.0);
    let limit = (60f64.to_radians().tan() / 2.0).atan().to_degrees();
    assert!((limit - 40.893).abs() < 1e-3);
    assert_holds_up_to(&s, 2, limit, 0.5);
    // At θc = 90° any such branch holds.
    let s = scene(90.0);
    assert_eq!(verdict(&s, &branch(&s, 6, 80.0)), Statics::Admissible);
}

fn ca_packing(theta_c: f64, n: i64, width_d: f64, seed: i64) -> (Scene, Bed) {
    let mut s = Scene::default();
    s.theta_c_deg = theta_c;
    s.disks.count = n;
    s.box_.width_d = width_d;
    s.release.seed = seed;
    let (bed, _) = deposit_ca(&s, &mut ()).unwrap();
    (s, bed)
}

#[test]
fn ca_packings_are_static_at_ninety_degrees_and_not_a_few_degrees_below() {
    // At θc = 90° a CA packing is a forest of trees on positive normal
    // forces: admissible. A few degrees below, branches with lever arms
    // beyond μr r make some 1000-disk packing of every seed inadmissible:
    // CD must rearrange it there, whatever its solver (measured: 80°, 85°,
    // 88° inadmissible and 89°, 89.9° admissible for seeds 0–3).
    for seed in 0..3 {
        let (s, bed) = ca_packing(90.0, 1000, 32.0, seed);
        assert_eq!(verdict(&s, &bed), Statics::Admissible, "90°, seed {seed}");
        let (s, bed) = ca_packing(85.0, 1000, 32.0, seed);
        assert_eq!(verdict(&s, &bed), Statics::Inadmissible, "85°, seed {seed}");
    }
}

#[test]
fn the_two_methods_agree_on_ca_packings_of_every_kind() {
    // Small CA packings over the range of θc, admissible and not: wherever
    // the simplex decides, the interior-point method decides the same
    // (`verdict` asserts it). Both verdicts must occur, or the comparison
    // would say nothing about one of them.
    let mut seen = [0; 2];
    for tc in [2.0, 10.0, 30.0, 60.0, 88.0, 90.0] {
        for seed in 0..3 {
            let (s, bed) = ca_packing(tc, 150, 8.0, seed);
            seen[(verdict(&s, &bed) == Statics::Admissible) as usize] += 1;
        }
    }
    assert!(
        seen[0] > 0 && seen[1] > 0,
        "inadmissible, admissible: {seen:?}"
    );
}

#[test]
fn a_packing_the_simplex_cannot_decide_is_decided_and_its_verdict_is_invariant() {
    // A CA packing (θc = 30°, 100 disks, 6 d, seed 38) on which the
    // simplex fails numerically ("no var can repair row …"), and which the
    // simplex alone, before the interior-point method, left without a
    // verdict. `check` must decide it, the interior-point method's way, and
    // the verdict must not change under a translation of the periodic bed,
    // which changes every rounding residue but not the physics.
    let (s, bed) = ca_packing(30.0, 100, 6.0, 38);
    let law = CdParams::from_scene(&s).law;
    let tol = 1e-9 * s.diameter();
    let v = check(&bed, &law, tol).expect("a verdict");
    let ip = check_with(&bed, &law, tol, Solver::InteriorPoint).unwrap();
    assert_eq!(v, ip);
    for shift in [0.123, 0.37, 2.5] {
        let mut moved = bed.clone();
        for p in &mut moved.pos {
            p.x = (p.x + shift * s.diameter()).rem_euclid(moved.width);
        }
        moved.reindex();
        assert_eq!(
            bed.contacts(tol).len(),
            moved.contacts(tol).len(),
            "shift {shift} d"
        );
        assert_eq!(check(&moved, &law, tol).unwrap(), v, "shift {shift} d");
    }
}

#[test]
fn cd_deposition_at_ninety_degrees_reproduces_ca() {
    // Where CA packings are static, an exact CD solver changes nothing but
    // the landing dynamics: the paper's "negligible gap above 80°" in the
    // limit. Gauss–Seidel alone left CD 0.063 denser (seeds 0–2); with the
    // conjugate-gradient steps (on by default at this θc) the paired gap is
    // −0.002 (measured seeds 0–3: −0.0008, −0.0059, −0.0012, −0.0014; the
    // test prints them). The per-seed bound is 0.02, over 3× the largest of
    // the seeds run here. (It had been loosened to 0.03 for seed 4 of
    // `granrec bench`, +0.022, a seed this test does not run.)
    let mut gap = 0.0;
    for seed in 0..4 {
        let mut s = Scene::default();
        s.theta_c_deg = 90.0;
        s.disks.count = 150;
        s.box_.width_d = 16.0;
        s.release.seed = seed;
        s.method = Method::Ca;
        let ca = run(&s, &mut ()).unwrap().metrics.rho.unwrap();
        s.method = Method::Cd;
        let cd = run(&s, &mut ()).unwrap().metrics.rho.unwrap();
        eprintln!("θc = 90°, seed {seed}: CD − CA = {:+.4}", cd - ca);
        assert!(
            (cd - ca).abs() < 0.02,
            "seed {seed}: CA {ca:.4}, CD {cd:.4}"
        );
        gap += (cd - ca) / 4.0;
    }
    assert!(gap.abs() < 0.01, "mean gap {gap:.4}");
}

#[test]
fn cd_beds_that_end_at_rest_are_statically_admissible() {
    // The solver's static end state and the LP agree: forces exist that
    // balance every disk of a finished CD bed under the same laws (at 60°
    // and 85°, where CA packings of 1000 disks are inadmissible:
    // `cargo run --release --example statics`).
    for (tc, seed) in [(30.0, 0), (60.0, 1), (85.0, 2)] {
        let mut s = Scene::default();
        s.method = Method::Cd;
        s.theta_c_deg = tc;
        s.disks.count = 100;
        s.box_.width_d = 12.0;
        s.release.seed = seed;
        let out = run(&s, &mut ()).unwrap();
        assert!(out.cd.as_ref().unwrap().settled, "θc {tc}: not at rest");
        // Contacts: gaps below 1e-4 d (CD leaves gaps of ~1e-6 d; the same
        // verdict at 1e-5 and 1e-3 d, measured).
        let law = CdParams::from_scene(&s).law;
        let v = check(&out.bed, &law, 1e-4 * s.diameter()).unwrap();
        assert_eq!(v, Statics::Admissible, "θc {tc}, seed {seed}");
    }
}
