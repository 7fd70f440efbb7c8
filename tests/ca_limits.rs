//! The CA model against exact limits and the paper's values (SPEC table).

mod common;
use common::*;
use glam::DVec2;
use granrec::analysis::metrics::Fabric;
use granrec::analysis::stats::mean;
use granrec::ca::{self, CaParams};
use granrec::deposition::{deposit_ca, run};
use granrec::scene::{Scene, SubstrateKind};
use granrec::world::release::{ReleaseSequence, TieBreak};

#[test]
fn steepest_descent_on_the_contiguous_row_builds_the_triangular_lattice() {
    // θc = 0 on 32 contiguous disks: every disk in a lattice site, so ρ → π/(2√3)
    // and almost every disk below the surface has six neighbours.
    let s = ca_scene(0.0, 2000, 5);
    let out = run(&s, &mut ()).unwrap();
    let exact = std::f64::consts::PI / (2.0 * 3f64.sqrt());
    let rho = out.metrics.rho.unwrap();
    assert!((rho - exact).abs() < 0.005, "ρ = {rho}, lattice {exact}");
    assert!(out.metrics.p_q[6] > 0.9, "P_6 = {}", out.metrics.p_q[6]);
    // Contact directions: the three lattice directions −30°, 30°, 90° only,
    // each a third of the contacts, each in the bin centred on it.
    let bin = 5f64.to_radians();
    let centre = |k: usize| -85.0 + 5.0 * k as f64;
    for (k, &p) in out.metrics.p_theta.iter().enumerate() {
        if [-30.0, 30.0, 90.0].contains(&centre(k)) {
            assert!(
                (p * bin - 1.0 / 3.0).abs() < 0.01,
                "bin {}°: {}",
                centre(k),
                p * bin
            );
        } else {
            assert_eq!(p, 0.0, "bin {}°", centre(k));
        }
    }
    // And every centre sits on a lattice site to 1e-9 d.
    let d = s.diameter();
    let h = 3f64.sqrt() / 2.0;
    for p in &out.bed.pos[out.bed.n_fixed..] {
        let (x, y) = (p.x / d, p.y / d);
        let layer = ((y - 0.5) / h).round();
        let fx = x - 0.5 - 0.5 * layer;
        assert!(
            (y - 0.5 - layer * h).abs() < 1e-9 && (fx - fx.round()).abs() < 1e-9,
            "off-lattice disk at ({x}, {y})"
        );
    }
}

#[test]
fn steepest_descent_without_an_ordered_bottom_stays_below_the_lattice() {
    // Paper §II A: without a contiguous bottom row the lattice breaks into
    // defects (random close packing, ρ ≈ 0.82). On a flat floor the first
    // layer is random, so ρ must stay clearly below 0.906.
    let mut rhos = Vec::new();
    for seed in 0..6 {
        let mut s = ca_scene(0.0, 2000, seed);
        s.substrate.kind = SubstrateKind::Floor;
        rhos.push(run(&s, &mut ()).unwrap().metrics.rho.unwrap());
    }
    let m = mean(&rhos);
    assert!(m < 0.89 && m > 0.75, "floor, θc = 0: ρ = {m}");
}

#[test]
fn sticking_limit_coordination_anisotropy_and_direction() {
    // θc = 90°: every disk sticks on its first contact, so it brings exactly
    // one contact and z = 2 less the substrate contacts' share (< 0.05 for a
    // bed of 1000 on 32 row disks). For an isolated target p(θ) = ½ cos θ gives
    // a = 2/3 and θ1 = ½ atan 2 = 31.7°. In a bed, neighbours shadow the
    // grazing contacts (large |θ|), which can only make contacts more vertical:
    // a above 2/3 and θ1 below 31.7°. We accept a ∈ [2/3, 2/3 + 0.15] and
    // θ1 ∈ [31.7° − 3°, 31.7°]; the measured values are about 0.76 and 30.0°.
    let (mut z, mut a, mut t1) = (vec![], vec![], vec![]);
    for seed in 0..20 {
        let out = run(&ca_scene(90.0, 1000, seed), &mut ()).unwrap();
        z.push(out.metrics.z);
        a.push(out.metrics.anisotropy);
        t1.push(out.metrics.theta1_deg);
        assert_eq!(out.metrics.contacts, 1000, "one contact per stuck disk");
    }
    let exact_t1 = 0.5 * 2f64.atan().to_degrees();
    let (z, a, t1) = (mean(&z), mean(&a), mean(&t1));
    assert!((z - 2.0).abs() < 0.05, "z = {z}");
    assert!((2.0 / 3.0..=2.0 / 3.0 + 0.15).contains(&a), "a = {a}");
    assert!(t1 <= exact_t1 && t1 >= exact_t1 - 3.0, "θ1 = {t1}");
}

#[test]
fn sticking_on_isolated_disks_gives_the_exact_cosine_law() {
    // Without shadowing the exact result holds: disks released uniformly over
    // isolated fixed disks 4 d apart, each landing on one target and removed
    // again, stick with p(θ) = ½ cos θ. Then a = 2/3 and θ1 = 31.7° to within
    // the sampling error of 100 000 contacts: a = 2 − 4⟨sin²θ⟩ and sin θ is
    // uniform, so σ(a) = 4·√(1/5 − 1/9)/√n ≈ 0.0038; we allow 4σ.
    let mut s = Scene::default();
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 64.0;
    s.theta_c_deg = 90.0;
    let d = s.diameter();
    let r = s.radius();
    let params = CaParams::from_scene(&s);
    let mut tie = TieBreak::new(1);
    let mut release = ReleaseSequence::new(3, s.width());
    let mut full = Fabric::default();
    let mut half = Fabric::default();
    let mut n = 0;
    while n < 100_000 {
        let isolated: Vec<(f64, f64)> = (0..16).map(|k| (4.0 * k as f64 + 2.0, 5.0)).collect();
        let mut bed = bed_with(&s, &isolated, &[]);
        let x = release.next_x();
        let (i, _) = ca::deposit(&mut bed, 0, x, r, &params, &mut tie, &mut ()).unwrap();
        if bed.pos[i].y > 5.0 * d {
            let target = ((x / d - 2.0) / 4.0).round() as usize % 16;
            let t = angle_on(&bed, i, granrec::world::bed::Other::Body(target), 0.0);
            full.add(t);
            half.add(t.abs());
            n += 1;
        }
    }
    assert!(
        (full.anisotropy() - 2.0 / 3.0).abs() < 0.015,
        "a = {}",
        full.anisotropy()
    );
    let t1 = half.major_angle().to_degrees();
    assert!((t1 - 31.72).abs() < 0.8, "θ1 = {t1}");
}

#[test]
fn solid_fraction_decreases_monotonically_with_the_critical_angle() {
    // Paper Fig. 2. The same 60 seeds at every angle (paired), so each 10°
    // step is resolved: the smallest, 80° → 90°, is 0.0023 ± 0.0003 per run
    // pair measured over 100 seeds, i.e. about 6 standard errors here.
    let seeds = 60;
    let mut prev = f64::INFINITY;
    let mut curve = Vec::new();
    for k in 0..=9 {
        let tc = 10.0 * k as f64;
        let rhos: Vec<f64> = (0..seeds)
            .map(|seed| {
                run(&ca_scene(tc, 1000, seed), &mut ())
                    .unwrap()
                    .metrics
                    .rho
                    .unwrap()
            })
            .collect();
        let m = mean(&rhos);
        curve.push((tc, m));
        assert!(
            m < prev,
            "ρ({tc}°) = {m} not below ρ({}°) = {prev}; curve {curve:?}",
            tc - 10.0
        );
        prev = m;
    }
    // Paper §III A: ρ(50°) = 0.45 for CA.
    let rho50 = curve[5].1;
    assert!((rho50 - 0.45).abs() < 0.03, "ρ(50°) = {rho50}");
}

#[test]
fn one_release_sequence_per_seed_whatever_the_angle() {
    // The paper's Fig. 5 protocol: CA and CD of one seed see the same sequence.
    // The release abscissae must not depend on θc (tie-breaks use their own stream).
    struct Xs(Vec<f64>);
    impl granrec::observe::Observer for Xs {
        fn disk_released(&mut self, _i: usize, at: DVec2) {
            self.0.push(at.x);
        }
    }
    let mut a = Xs(vec![]);
    let mut b = Xs(vec![]);
    deposit_ca(&ca_scene(0.0, 300, 9), &mut a).unwrap();
    deposit_ca(&ca_scene(60.0, 300, 9), &mut b).unwrap();
    assert_eq!(a.0, b.0);
    let mut seq = ReleaseSequence::new(9, ca_scene(0.0, 1, 9).width());
    assert!(a.0.iter().all(|&x| x == seq.next_x()));
}
