//! Contact dynamics against hand-solved cases: one disk on a slope of one
//! fixed disk, a disk in a pocket, a rigid column, steepest descent.

mod common;

use glam::DVec2;
use granrec::cd::{CdStats, Solver, settle};
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::Bed;

fn scene(theta_c_deg: f64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = theta_c_deg;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 16.0;
    s
}

fn on_slope(theta_deg: f64) -> (f64, f64) {
    let t = theta_deg.to_radians();
    (8.0 + t.sin(), 3.0 + t.cos())
}

fn run_for(s: &Scene, bed: &mut Bed, seconds: f64) -> (Solver, CdStats) {
    let mut solver = Solver::new(s, bed);
    let mut stats = CdStats::default();
    // A cap of `seconds` with an unreachable rest speed runs the full time.
    settle(&mut solver, bed, &mut stats, -1.0, seconds, &mut ()).unwrap();
    (solver, stats)
}

#[test]
fn a_disk_sticks_one_degree_below_the_critical_angle_and_rolls_one_above() {
    for tc in [10.0, 30.0, 45.0, 70.0] {
        let s = scene(tc);
        let d = s.diameter();
        // Below: stays put for a full second of simulated time (333 steps).
        let start = on_slope(tc - 1.0);
        let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[start]);
        let p0 = bed.pos[1];
        let (solver, _) = run_for(&s, &mut bed, 1.0);
        let moved = (bed.pos[1] - p0).length() / d;
        assert!(
            moved < 1e-6,
            "θc = {tc}: the disk at θc − 1° moved {moved} d"
        );
        let (f, t) = solver.imbalance(&bed);
        assert!(
            f < 1e-6 && t < 1e-6,
            "static balance: force {f}, torque {t}"
        );
        // Above: rolls off its support within the second.
        let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[on_slope(tc + 1.0)]);
        let p0 = bed.pos[1];
        run_for(&s, &mut bed, 1.0);
        let moved = (bed.pos[1] - p0).length() / d;
        assert!(
            moved > 0.5,
            "θc = {tc}: the disk at θc + 1° moved only {moved} d"
        );
    }
}

#[test]
fn a_disk_in_a_pocket_carries_the_statics_solution() {
    // Pocket of two fixed disks one diameter apart: supports at ±30°. Without
    // tangential friction the statics is determinate: each normal force is
    // m g / (2 cos 30°), so each normal impulse over one step is that times dt.
    // With the paper's no-sliding law the tangential impulses make it
    // indeterminate; then the resultant must still balance the weight.
    let h = 3f64.sqrt() / 2.0;
    for frictionless in [true, false] {
        let mut s = scene(0.0);
        if frictionless {
            s.effects.sliding_friction = Some(0.0);
        }
        let mut bed = common::bed_with(&s, &[(7.5, 3.0), (8.5, 3.0)], &[(8.0, 3.0 + h)]);
        let p0 = bed.pos[2];
        let (mut solver, st) = run_for(&s, &mut bed, 0.3);
        assert_eq!(st.unconverged_steps, 0);
        // The first step starts cold (no warm start) and converges to the
        // tolerance (1e-5 g dt in the velocities): the disk may sink by about tol·g·dt²
        // before the gap term restores it.
        let moved = (bed.pos[2] - p0).length() / s.diameter();
        assert!(moved < 1e-4, "moved {moved} d");
        let mg_dt = solver.mass(2) * s.cd.gravity * s.cd.dt;
        let want = mg_dt / (2.0 * 30f64.to_radians().cos());
        let views = solver.contact_views(&bed).to_vec();
        assert_eq!(views.len(), 2);
        let mut net = DVec2::ZERO;
        for c in &views {
            let t = DVec2::new(c.normal.y, -c.normal.x);
            net += c.normal * c.rn + t * c.rt;
            if frictionless {
                assert!(
                    (c.rn - want).abs() < 1e-4 * mg_dt,
                    "Rn = {} want {want}",
                    c.rn
                );
                assert!(c.rt.abs() < 1e-12 * mg_dt && c.m == 0.0);
            }
        }
        assert!(
            (net - DVec2::new(0.0, mg_dt)).length() < 1e-4 * mg_dt,
            "resultant {net:?} vs weight {mg_dt}"
        );
    }
}

#[test]
fn a_twenty_disk_column_stands_when_rolling_is_rigid() {
    // θc = 90°: μr infinite, no sliding: a vertical column on one fixed disk
    // is a rigid chain and stands: it neither tilts nor buckles. It does
    // shorten by what the solver's tolerance leaves as overlap (each step
    // ends with approach velocities of order tol·g dt, which the gap term
    // turns back into overlaps of order tol·g dt²). With Gauss–Seidel the
    // shortening must shrink with its tolerance: that separates numerics
    // from physics. The Newton solver (the default) solves every step to
    // its law tolerance, so its shortening is at most 20 such overlaps.
    let col: Vec<(f64, f64)> = (1..=20).map(|k| (8.0, 3.0 + k as f64)).collect();
    let stands = |s: &Scene| {
        let mut bed = common::bed_with(s, &[(8.0, 3.0)], &col);
        let before = bed.pos.clone();
        let (solver, _) = run_for(s, &mut bed, 1.0);
        let sideways = (1..bed.len())
            .map(|i| (bed.pos[i].x - before[i].x).abs())
            .fold(0.0, f64::max);
        assert!(
            sideways < 1e-12 * s.diameter(),
            "column tilted by {} d",
            sideways / s.diameter()
        );
        let drop = (before[20].y - bed.pos[20].y) / s.diameter();
        assert!(drop.abs() < 2e-3, "the top sank {drop} d");
        let (f, t) = solver.imbalance(&bed);
        assert!(f < 1e-3 && t < 1e-9, "imbalance force {f}, torque {t}");
        drop
    };
    let mut shortening = Vec::new();
    for tol in [1e-4, 1e-6] {
        let mut s = scene(90.0);
        s.cd.solver = granrec::cd::SolverKind::Nlgs;
        s.cd.tolerance = tol;
        s.cd.max_sweeps = 5000;
        shortening.push(stands(&s));
    }
    assert!(
        shortening[1] < 0.1 * shortening[0].abs().max(1e-9),
        "Gauss–Seidel: shortening {shortening:?} must follow the tolerance"
    );
    let s = scene(90.0);
    let bound = 20.0 * s.cd.law_tolerance * s.cd.gravity * s.cd.dt.powi(2) / s.diameter();
    let drop = stands(&s);
    assert!(
        drop.abs() <= bound,
        "Newton: the top sank {drop} d, more than {bound} d"
    );
    // Tilted slightly (each disk touching the one below, δ = 0.02/√20 d to
    // its side), the column is a stuck chain whose contact k carries the torque
    // of the n disks above it about its contact point, M = m g δ n²/2, on
    // Rn = n m g: it stands while M ≤ μr r Rn at every contact, that is
    // while μr ≥ δ n / (2 r) at the bottom one (n = 20): μr ≥ 0.089,
    // θc ≥ 5.1°. So at 60° it must stand (Gauss–Seidel lets it fall, as it
    // lets the leaning chain of tests/hard_cases.rs topple: measured, its
    // top moved 21.5 d in these 2 s) and at 2° it must buckle and fall.
    let delta = 0.02 / 20f64.sqrt();
    let tilted: Vec<(f64, f64)> = (1..=20)
        .map(|k| {
            (
                8.0 + delta * k as f64,
                3.0 + (1.0 - delta * delta).sqrt() * k as f64,
            )
        })
        .collect();
    let top_move = |tc: f64| {
        let s = scene(tc);
        let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &tilted);
        let top0 = bed.pos[20];
        run_for(&s, &mut bed, 2.0);
        (bed.pos[20] - top0).length() / s.diameter()
    };
    let critical = (delta * 20.0).atan().to_degrees();
    assert!((5.0..5.2).contains(&critical), "{critical}");
    let stands = top_move(60.0);
    assert!(stands < 1e-6, "at 60° the tilted column moved {stands} d");
    let falls = top_move(2.0);
    assert!(falls > 1.0, "at 2° the tilted column moved only {falls} d");
}

#[test]
fn steepest_descent_rolls_off_a_disk_placed_slightly_off_centre() {
    let s = scene(0.0);
    let mut bed = common::bed_with(
        &s,
        &[(8.0, 3.0)],
        &[(8.0 + 0.01, 3.0 + (1.0f64 - 0.0001).sqrt())],
    );
    let p0 = bed.pos[1];
    run_for(&s, &mut bed, 1.5);
    assert!(
        bed.pos[1].x > p0.x + 0.9 * s.diameter(),
        "rolled to the right and off"
    );
    assert!(bed.pos[1].y < p0.y - 0.5 * s.diameter());
}

#[test]
fn coulomb_sliding_is_an_effect_a_scene_can_add() {
    // No rolling (θc = 90°): a disk at 30° on a fixed disk can only slide.
    // With μs = 1 > tan 30° it holds; with μs = 0.3 < tan 30° it slides off.
    for (mu, holds) in [(1.0, true), (0.3, false)] {
        let mut s = scene(90.0);
        s.effects.sliding_friction = Some(mu);
        let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[on_slope(30.0)]);
        let p0 = bed.pos[1];
        run_for(&s, &mut bed, 0.5);
        let moved = (bed.pos[1] - p0).length() / s.diameter();
        if holds {
            assert!(moved < 1e-4, "μs = {mu}: moved {moved} d");
        } else {
            assert!(moved > 0.3, "μs = {mu}: moved only {moved} d");
        }
    }
}

#[test]
fn restitution_uses_the_impact_velocity_so_a_bouncing_disk_comes_to_rest() {
    // Pins a fix: the Newton target was taken from the free velocity, which
    // includes gravity's g·dt, so a disk resting on the floor "impacted" at
    // g·dt every step and jittered at e·g·dt (0.15 m/s) for ever; a bed with
    // restitution never came to rest (granrec bench: 15 disks, 11 677 steps).
    // With the velocity at the start of the step, the bounces decay as e^k.
    let mut s = scene(0.0);
    s.effects.restitution = 0.5;
    let mut bed = common::bed_with(&s, &[], &[(8.0, 2.5)]);
    let mut solver = Solver::new(&s, &bed);
    let mut stats = CdStats::default();
    let rested = settle(
        &mut solver,
        &mut bed,
        &mut stats,
        s.release.rest_speed,
        2.0,
        &mut (),
    )
    .unwrap();
    assert!(
        rested,
        "still bouncing after 2 s: speed {}",
        stats.final_max_speed
    );
    assert!((bed.pos[0].y - s.radius()).abs() < 1e-4 * s.diameter());
    // Rest within the geometric decay of the bounces: from 0.3 m/s to the
    // rest speed 0.003 m/s takes log(100)/log(2) ≈ 7 bounces, each shorter.
    assert!(stats.sim_time_s < 0.5, "took {} s", stats.sim_time_s);
}

#[test]
fn restitution_is_an_effect_a_scene_can_add() {
    // A disk falling at the velocity barrier onto the floor rebounds at e
    // times its impact speed with Newton's law, and not at all with e = 0.
    for e in [0.0, 0.5] {
        let mut s = scene(0.0);
        s.effects.restitution = e;
        let mut bed = common::bed_with(&s, &[], &[(8.0, 2.5)]);
        let mut solver = Solver::new(&s, &bed);
        let mut up: f64 = 0.0;
        for _ in 0..60 {
            solver.step(&mut bed, &mut ());
            up = up.max(solver.v[0].y);
        }
        let want = e * s.cd.vmax;
        assert!(
            (up - want).abs() < 0.05 * s.cd.vmax,
            "e = {e}: rebound {up} m/s, want {want}"
        );
    }
}

/// Largest overlap and steps at the sweep cap of a run.
#[derive(Default)]
struct Worst {
    overlap: f64,
    capped: u64,
}

impl granrec::observe::Observer for Worst {
    fn wants_cd_contacts(&self) -> bool {
        true
    }
    fn cd_step(&mut self, v: &granrec::observe::CdStepView) {
        self.capped += u64::from(!v.converged);
        for c in v.contacts {
            self.overlap = self.overlap.max(-c.gap);
        }
    }
}

#[test]
fn a_disk_rolling_into_a_pocket_meets_its_second_support_without_friction_at_a_distance() {
    // Pins a fix. At θc = 0 the first disk of seed 1 on an 8-disk row lands
    // on row disk 6 and rolls without slipping into the pocket of disks 6
    // and 7, arriving spinning at 50 rad/s. In the step in which it reaches
    // disk 7, sticking friction at that still open contact together with
    // stick on disk 6 asked for four conditions on three velocities:
    // Gauss–Seidel ran 1000 sweeps to a residual of 0.34 g·dt and the disk
    // overlapped its supports by 3e-3 d. The closing contact is now
    // frictionless for that one step (docs/physics.md).
    let mut s = scene(0.0);
    s.substrate.kind = granrec::scene::SubstrateKind::Row;
    s.box_.width_d = 8.0;
    s.disks.count = 1;
    let mut w = Worst::default();
    let out = granrec::deposition::run(&s, &mut w).unwrap();
    let d = s.diameter();
    assert!(w.overlap / d < 1e-4, "overlap {} d", w.overlap / d);
    assert_eq!(w.capped, 0, "steps at the sweep cap");
    let p = out.bed.pos[8] / d;
    assert!(
        (p.x - 7.0).abs() < 1e-4 && (p.y - (0.5 + 0.75f64.sqrt())).abs() < 1e-4,
        "{p:?}"
    );
}
