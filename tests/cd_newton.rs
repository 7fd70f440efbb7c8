//! The Newton step solver (`cd.solver = "newton"`, the default) against
//! hand-solved cases and against Gauss–Seidel where both converge.
//!
//! What it is pinned to do: solve a step's laws to the law tolerance
//! (1e-7 g·dt) where the laws have a solution without bound rows (θc = 90°:
//! no rolling, no sliding), accept a step whose warm start already solves it
//! without iterating (exact quiescence), and hold rigid structures that
//! Gauss–Seidel alone lets topple.

mod common;

use glam::DVec2;
use granrec::cd::{CdStats, Solver, SolverKind, settle};
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::Bed;

fn scene(theta_c_deg: f64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = theta_c_deg;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 32.0;
    s.cd.solver = SolverKind::Newton;
    s
}

/// Counts the Newton iterations of each step.
#[derive(Default)]
struct PerStep {
    current: (u64, u32),
    most: u32,
}

impl granrec::observe::Observer for PerStep {
    fn cd_newton_iteration(&mut self, step: u64, _: &granrec::observe::NewtonIteration) {
        if self.current.0 != step {
            self.current = (step, 0);
        }
        self.current.1 += 1;
        self.most = self.most.max(self.current.1);
    }
}

fn run_for(s: &Scene, bed: &mut Bed, seconds: f64) -> (Solver, CdStats) {
    let (solver, stats, _) = run_counting(s, bed, seconds);
    (solver, stats)
}

/// Runs `seconds` of CD; also returns the most Newton iterations of a step.
fn run_counting(s: &Scene, bed: &mut Bed, seconds: f64) -> (Solver, CdStats, u32) {
    let mut solver = Solver::new(s, bed);
    let mut stats = CdStats::default();
    let mut count = PerStep::default();
    settle(&mut solver, bed, &mut stats, -1.0, seconds, &mut count).unwrap();
    stats.finish();
    (solver, stats, count.most)
}

fn largest_move(before: &[DVec2], bed: &Bed) -> f64 {
    before
        .iter()
        .zip(&bed.pos)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max)
}

#[test]
fn the_solver_is_a_scene_choice_and_newton_is_the_default() {
    let s = Scene::from_toml("method = \"cd\"\n[cd]\nsolver = \"nlgs\"\n").unwrap();
    assert_eq!(s.cd.solver, SolverKind::Nlgs);
    let d = Scene::default();
    assert_eq!(d.cd.solver, SolverKind::Newton);
    let e = Scene::from_toml("[cd]\nsolver = \"fast\"\n").unwrap_err();
    let e = format!("{e:#}");
    assert!(
        e.contains("line 2") && e.contains("newton") && e.contains("nlgs"),
        "{e}"
    );
    // The projection's direct phase, unset: on below θc = 12.5° (and with
    // free rolling), off above; Gauss–Seidel never takes it.
    assert_eq!(d.cd.projection_direct, None);
    let stall = |tc: f64, f: &dyn Fn(&mut Scene)| {
        let mut s = d.clone();
        s.method = Method::Cd;
        s.theta_c_deg = tc;
        f(&mut s);
        granrec::cd::CdParams::from_scene(&s).projection_stall
    };
    assert!(stall(0.0, &|_| {}) > 0 && stall(12.0, &|_| {}) > 0);
    assert_eq!(stall(13.0, &|_| {}), 0);
    assert_eq!(stall(40.0, &|_| {}), 0);
    assert!(stall(40.0, &|s| s.effects.rolling_friction = false) > 0);
    assert!(stall(40.0, &|s| s.cd.projection_direct = Some(true)) > 0);
    assert_eq!(stall(0.0, &|s| s.cd.projection_direct = Some(false)), 0);
    assert_eq!(stall(0.0, &|s| s.cd.solver = SolverKind::Nlgs), 0);
    // Defaults are not written out (a results key names the scene as this
    // version runs it); the paper's solver and a set projection key are,
    // and read back as themselves.
    let toml = d.to_toml();
    assert!(!toml.contains("solver") && !toml.contains("projection_direct"));
    let mut g = d.clone();
    g.cd.solver = SolverKind::Nlgs;
    g.cd.projection_direct = Some(false);
    let toml = g.to_toml();
    assert!(toml.contains("solver = \"nlgs\"") && toml.contains("projection_direct = false"));
    assert_eq!(Scene::from_toml(&toml).unwrap(), g);
}

#[test]
fn a_disk_on_a_slope_sticks_with_the_exact_impulses_and_then_costs_nothing() {
    // θc = 30°, the disk at 29° on one fixed disk: statics gives Rn = m g cos θ,
    // Rt = −m g sin θ, M = m g r sin θ per unit time (law.rs tests); the
    // solved step meets them to rounding, and every later step is accepted
    // by the quiescence check without a Newton iteration.
    let s = scene(30.0);
    let t = 29f64.to_radians();
    let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[(8.0 + t.sin(), 3.0 + t.cos())]);
    let before = bed.pos.clone();
    let (solver, st) = run_for(&s, &mut bed, 0.3);
    assert_eq!(st.fallbacks, 0);
    // At rest to the law tolerance: no step leaves a velocity above
    // `law_tolerance · g dt`, so in 0.3 s nothing drifts further than that
    // times 0.3 s (measured: 9e-10 d, a thousandth of the bound).
    let drift = s.cd.law_tolerance * s.cd.gravity * s.cd.dt * 0.3;
    assert!(
        largest_move(&before, &bed) < drift,
        "moved {} m",
        largest_move(&before, &bed)
    );
    let (f, tq) = solver.imbalance(&bed);
    assert!(f < 1e-9 && tq < 1e-9, "imbalance {f} m g, {tq} m g r");
    assert!(
        st.max_law_residual <= s.cd.law_tolerance,
        "{}",
        st.max_law_residual
    );
    assert!(
        st.quiescent_steps >= st.steps - 2,
        "{} of {} steps quiescent",
        st.quiescent_steps,
        st.steps
    );
    // One degree above θc it rolls off.
    let t = 31f64.to_radians();
    let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[(8.0 + t.sin(), 3.0 + t.cos())]);
    let before = bed.pos.clone();
    run_for(&s, &mut bed, 0.3);
    assert!(
        largest_move(&before, &bed) > 0.05 * s.diameter(),
        "the disk at 31° did not roll"
    );
}

#[test]
fn a_cold_column_and_a_leaning_chain_stand_exactly_in_a_handful_of_iterations() {
    // θc = 90°: a 200-disk column on one fixed disk, and a 30-disk chain
    // leaning at 20°, each one rigid body. Gauss–Seidel alone lets the chain
    // topple (hard_cases.rs).
    let s = scene(90.0);
    let col: Vec<(f64, f64)> = (1..=200).map(|k| (8.0, 3.0 + k as f64)).collect();
    let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &col);
    let before = bed.pos.clone();
    let (solver, st, most) = run_counting(&s, &mut bed, 0.1);
    assert_eq!(st.fallbacks, 0);
    // Measured: 3 (one solve and two proximal refinements), then nothing.
    assert!(most <= 5, "{most} Newton iterations in a step");
    assert!(
        st.quiescent_steps + 1 >= st.steps,
        "{} of {}",
        st.quiescent_steps,
        st.steps
    );
    assert!(largest_move(&before, &bed) < 1e-9 * s.diameter());
    let (f, _) = solver.imbalance(&bed);
    assert!(f < 1e-9, "imbalance {f} m g");

    let (sn, cs) = 20f64.to_radians().sin_cos();
    let chain: Vec<(f64, f64)> = (1..=30)
        .map(|k| (4.0 + k as f64 * sn, 0.5 + k as f64 * cs))
        .collect();
    let mut bed = common::bed_with(&s, &[(4.0, 0.5)], &chain);
    let before = bed.pos.clone();
    let (_, st, most) = run_counting(&s, &mut bed, 0.3);
    assert_eq!(st.fallbacks, 0);
    // The tip, 30 d up, drifts by rounding; the exact check catches it every
    // few steps and one iteration restores the solution (measured: at most
    // 3 iterations in a step).
    assert!(most <= 5, "{most} Newton iterations in a step");
    assert!(st.max_law_residual <= s.cd.law_tolerance);
    // Each of the 30 contacts may leave a relative velocity up to the law
    // tolerance, so the tip may drift by 30 times that over 0.3 s
    // (measured: 1e-8 d, a 2700th of the bound; 6e-8 d while the gap
    // projection still moved resting disks).
    let drift = 30.0 * s.cd.law_tolerance * s.cd.gravity * s.cd.dt * 0.3;
    assert!(
        largest_move(&before, &bed) < drift,
        "the chain moved {} d",
        largest_move(&before, &bed) / s.diameter()
    );
}

#[test]
fn at_ninety_degrees_newton_and_gauss_seidel_agree_and_meet_ca() {
    // At θc = 90° nothing may move once landed, so CD deposition must give
    // CA's packing; both solvers solve the same step problem. Newton solves
    // every step there (no fallback), each to the law tolerance.
    let mut gaps = Vec::new();
    for seed in 1..=4 {
        let mut s = common::ca_scene(90.0, 150, seed);
        s.box_.width_d = 16.0;
        let ca = granrec::deposition::run(&s, &mut ()).unwrap();
        s.method = Method::Cd;
        s.cd.solver = SolverKind::Newton;
        let newton = granrec::deposition::run(&s, &mut ()).unwrap();
        s.cd.solver = SolverKind::Nlgs;
        let nlgs = granrec::deposition::run(&s, &mut ()).unwrap();
        let st = newton.cd.as_ref().unwrap();
        common::assert_cd_end_state("newton at 90°", &newton, &s, 1e-6);
        assert_eq!(st.fallbacks, 0, "seed {seed}");
        assert_eq!(st.unconverged_steps, 0, "seed {seed}");
        assert!(
            st.max_law_residual <= 1e-6,
            "seed {seed}: law residual {}",
            st.max_law_residual
        );
        assert!(
            st.quiescent_steps * 3 > st.steps,
            "seed {seed}: few quiescent steps"
        );
        let (rc, rn, rg) = (
            ca.metrics.rho.unwrap(),
            newton.metrics.rho.unwrap(),
            nlgs.metrics.rho.unwrap(),
        );
        // Same step problem, same packing (measured: within 0.0011,
        // docs/bench/solvers.md's 150-disk rows at 90°).
        assert!(
            (rn - rg).abs() < 0.005,
            "seed {seed}: newton {rn} nlgs {rg}"
        );
        gaps.push(rn - rc);
    }
    // The paper: CD meets CA at 90°. On average over the seeds (seed 4
    // topples a branch in both solvers, +0.022: an overhang whose support
    // would need tension before later disks prop it).
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    assert!(mean.abs() < 0.01, "newton − CA {mean} on average, {gaps:?}");
}

/// A deposition by the Newton solver with and without the split at the bed
/// at rest (`cd.split`).
fn split_pair(theta_c: f64, particles: i64, seed: i64) -> [granrec::deposition::RunOutput; 2] {
    let mut s = common::ca_scene(theta_c, particles, seed);
    s.box_.width_d = 16.0;
    s.method = Method::Cd;
    s.cd.solver = SolverKind::Newton;
    [true, false].map(|split| {
        s.cd.split = split;
        granrec::deposition::run(&s, &mut ()).unwrap()
    })
}

#[test]
fn the_split_solves_the_steps_the_whole_step_solver_solves_at_ninety_degrees() {
    // At θc = 90° every step problem has one solution in velocities (no
    // bound rows), so the split and the whole-step solver must move every
    // disk alike; the split must do the work (most solved steps) without
    // one step handed back to the whole-step solver. Measured (60 disks,
    // seed 3): positions equal to 4e-9 d, 184 of 184 solved steps split.
    let [split, whole] = split_pair(90.0, 60, 3);
    let d = common::ca_scene(90.0, 60, 3).diameter();
    let moved = split
        .bed
        .pos
        .iter()
        .zip(&whole.bed.pos)
        .map(|(a, b)| (*a - *b).length() / d)
        .fold(0.0, f64::max);
    assert!(
        moved < 1e-7,
        "split and whole-step beds differ by {moved} d"
    );
    let st = split.cd.as_ref().unwrap();
    let solved = st.steps - st.quiescent_steps;
    assert!(
        st.split_steps * 10 >= solved * 9,
        "{} of {solved} split",
        st.split_steps
    );
    assert_eq!(st.split_failures, 0);
    assert_eq!(st.unconverged_steps, 0);
    assert!(st.max_law_residual <= 1e-7, "{}", st.max_law_residual);
    assert_eq!(whole.cd.as_ref().unwrap().split_steps, 0);
}

#[test]
fn the_split_keeps_every_law_and_the_packing_at_forty_degrees() {
    // At θc = 40° rolling rows sit at their bounds and a hyperstatic bed's
    // impulses are not unique, so the two solvers may pick different
    // solutions and the beds may drift apart (measured, 60 disks, seed 3:
    // 5e-7 d at most, ρ within 1e-9; 0.009 d and 1e-4 while the gap
    // projection still moved resting disks); every step is still solved
    // to the law tolerance and the packings agree.
    let [split, whole] = split_pair(40.0, 60, 3);
    let (a, b) = (split.cd.as_ref().unwrap(), whole.cd.as_ref().unwrap());
    for (name, st) in [("split", a), ("whole", b)] {
        assert_eq!(st.unconverged_steps, 0, "{name}");
        assert!(
            st.max_law_residual <= 1e-7,
            "{name}: {}",
            st.max_law_residual
        );
    }
    let solved = a.steps - a.quiescent_steps;
    assert!(
        a.split_steps * 10 >= solved * 9,
        "{} of {solved} split",
        a.split_steps
    );
    let (ra, rb) = (split.metrics.rho.unwrap(), whole.metrics.rho.unwrap());
    assert!((ra - rb).abs() < 0.005, "ρ split {ra}, whole {rb}");
    let (za, zb) = (split.metrics.z, whole.metrics.z);
    assert!((za - zb).abs() < 0.1, "z split {za}, whole {zb}");
}

/// The contacts of every step (impulses, normals), and whether the step
/// was one the split solved.
#[derive(Default)]
struct Steps {
    contacts: Vec<Vec<granrec::observe::CdContactView>>,
}

impl granrec::observe::Observer for Steps {
    fn cd_step(&mut self, view: &granrec::observe::CdStepView) {
        self.contacts.push(view.contacts.to_vec());
    }
    fn wants_cd_contacts(&self) -> bool {
        true
    }
}

#[test]
fn a_disk_landing_on_a_held_disk_is_carried_by_the_least_norm_correction() {
    // Hand-solved: disk 1 rests in the pocket of two fixed disks (contacts
    // at ±30° from the vertical); disk 2 falls onto its top, exactly above
    // its centre, and comes to rest there. Disk 1 is held, so with the split
    // it never moves, and its pocket contacts take disk 2's weight by the
    // least-norm correction: each carries half of it, straight up (the
    // norm of (ΔRn, ΔRt) is smallest for the same vertical force on both),
    // with no change of torque. Disk 2 rests on disk 1 with Rn = m g dt.
    let s = scene(40.0);
    let h = 3f64.sqrt() / 2.0;
    let mut bed = common::bed_with(
        &s,
        &[(8.0, 0.5), (9.0, 0.5)],
        &[(8.5, 0.5 + h), (8.5, 0.5 + h + 2.0)],
    );
    let d = s.diameter();
    let start = bed.pos[2];
    let mut solver = Solver::new(&s, &bed);
    let mut stats = CdStats::default();
    let mut obs = Steps::default();
    settle(&mut solver, &mut bed, &mut stats, -1.0, 0.3, &mut obs).unwrap();
    stats.finish();
    assert_eq!(stats.unconverged_steps, 0);
    assert!(
        stats.split_steps > 0 && stats.split_failures == 0,
        "{stats:?}"
    );
    assert!(
        (bed.pos[2] - start).length() < 1e-12 * d,
        "disk 1 moved {} d",
        (bed.pos[2] - start).length() / d
    );
    // The pocket's impulses just before disk 2 touched, and at the end.
    let pocket = |cs: &[granrec::observe::CdContactView]| -> Vec<(glam::DVec2, f64)> {
        let mut p: Vec<_> = cs
            .iter()
            .filter(|c| c.a == 2 && c.rn > 0.0)
            .map(|c| {
                let t = glam::DVec2::new(c.normal.y, -c.normal.x);
                (c.normal * c.rn + t * c.rt, c.m)
            })
            .collect();
        p.sort_by(|a, b| a.0.x.total_cmp(&b.0.x));
        p
    };
    let before = obs
        .contacts
        .iter()
        .take_while(|cs| !cs.iter().any(|c| c.a == 3 && c.rn > 0.0))
        .last()
        .expect("steps before the landing");
    let (p0, p1) = (pocket(before), pocket(obs.contacts.last().unwrap()));
    assert_eq!((p0.len(), p1.len()), (2, 2));
    let mgdt = solver.mass(3) * s.cd.gravity * s.cd.dt;
    for ((f0, m0), (f1, m1)) in p0.iter().zip(&p1) {
        let df = (*f1 - *f0) / mgdt;
        assert!(
            (df - glam::DVec2::new(0.0, 0.5)).length() < 1e-9,
            "pocket force change {df:?} m g dt"
        );
        assert!(
            (m1 - m0).abs() < 1e-9 * mgdt * d,
            "torque change {}",
            m1 - m0
        );
    }
    let top = obs
        .contacts
        .last()
        .unwrap()
        .iter()
        .find(|c| c.a == 3)
        .unwrap();
    assert!(
        (top.rn / mgdt - 1.0).abs() < 1e-9,
        "Rn on disk 1 {} m g dt",
        top.rn / mgdt
    );
}

#[test]
fn newton_and_gauss_seidel_agree_within_the_seed_scatter_from_ten_to_ninety_degrees() {
    // Same step problem, so the same packings up to the randomness of the
    // release sequence: on 150-disk, 16 d beds over four paired seeds, the
    // mean Newton − Gauss–Seidel difference of ρ, z and a at each angle is
    // within the seed scatter (the standard deviation over the eight runs).
    // (Until the gap projection kept resting bodies in place with the
    // Newton solver, z at 10° was the exception: Gauss–Seidel's beds had
    // 0.14 more contacts a disk, the scatter 0.10; now the difference is
    // -0.02, the scatter 0.08.)
    let scatter = |runs: &[Vec<[f64; 3]>], a: usize, b: usize, q: usize| {
        let diff: f64 = (0..4).map(|i| runs[a][i][q] - runs[b][i][q]).sum::<f64>() / 4.0;
        let all: Vec<f64> = [a, b]
            .iter()
            .flat_map(|&k| runs[k].iter().map(move |r| r[q]))
            .collect();
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (all.len() - 1) as f64;
        (diff, var.sqrt())
    };
    for theta_c in [10.0, 30.0, 50.0, 70.0, 90.0] {
        // Newton (with the split), Gauss–Seidel.
        let mut runs: Vec<Vec<[f64; 3]>> = vec![Vec::new(); 2];
        for seed in 1..=4 {
            let mut s = common::ca_scene(theta_c, 150, seed);
            s.box_.width_d = 16.0;
            s.method = Method::Cd;
            for (k, solver) in [SolverKind::Newton, SolverKind::Nlgs]
                .into_iter()
                .enumerate()
            {
                s.cd.solver = solver;
                let m = granrec::deposition::run(&s, &mut ()).unwrap().metrics;
                runs[k].push([m.rho.unwrap(), m.z, m.anisotropy]);
            }
        }
        for (q, name) in ["ρ", "z", "a"].iter().enumerate() {
            let (diff, sd) = scatter(&runs, 0, 1, q);
            assert!(
                diff.abs() <= sd,
                "θc {theta_c}: {name} Newton − Gauss–Seidel {diff:+.4} against the seed scatter {sd:.4}: {runs:?}"
            );
        }
    }
}

#[test]
fn the_gap_projection_leaves_a_disk_at_rest_where_it_is() {
    // A disk at rest on the floor (θc = 60°: it holds), another rolling
    // over it and down to the floor. `x += dt v` leaves the rolling contact
    // a gap of (v dt)²/2d each step, which the projection closes. The disk
    // at rest did not move in those steps, so its position is exact: the
    // rolling disk takes the whole correction. (Shared by inverse mass, as
    // it was, the correction moved the resting disk by 3e-3 d in this test,
    // and in a bed pushed disk after disk down to the substrate.)
    let s = scene(60.0);
    let t = 70f64.to_radians();
    let mut bed = common::bed_with(&s, &[], &[(8.0, 0.5), (8.0 + t.sin(), 0.5 + t.cos())]);
    let (mut solver, mut st) = (Solver::new(&s, &bed), CdStats::default());
    settle(&mut solver, &mut bed, &mut st, -1.0, 0.01, &mut ()).unwrap();
    let at_rest = bed.pos[0];
    settle(&mut solver, &mut bed, &mut st, -1.0, 0.3, &mut ()).unwrap();
    st.finish();
    assert_eq!(st.fallbacks, 0);
    assert!(
        st.max_projection_d > 1e-6,
        "nothing was projected: {}",
        st.max_projection_d
    );
    // The rolling disk went over and down.
    assert!(bed.pos[1].y < 0.6 * s.diameter(), "{:?}", bed.pos[1]);
    // The resting disk: at most the drift its exact rest allows
    // (`law_tolerance · g dt` for 0.3 s).
    let drift = s.cd.law_tolerance * s.cd.gravity * s.cd.dt * 0.3;
    let moved = (bed.pos[0] - at_rest).length();
    assert!(
        moved < drift,
        "the resting disk moved {} d",
        moved / s.diameter()
    );
}

#[test]
fn the_gap_projection_reports_its_sweeps_and_its_cap() {
    // A row of five disks on the floor, each overlapping the next by
    // 1e-3 d, and nothing moving: the step has nothing to solve but the
    // projection has to push the row apart, disk after disk. Without a cap
    // it converges in a few sweeps; capped at one sweep (and then the one
    // sweep allowed after a cap) it stops with a gap still off by more than
    // its tolerance, and says so.
    let s = scene(60.0);
    let spacing = 1.0 - 1e-3;
    let disks: Vec<(f64, f64)> = (0..5).map(|i| (8.0 + spacing * i as f64, 0.5)).collect();
    let run = |cap: u32| {
        let mut bed = common::bed_with(&s, &[], &disks);
        let mut solver = Solver::new(&s, &bed);
        solver.params.projection_sweeps = cap;
        let st = solver.step(&mut bed, &mut ());
        let d = s.diameter();
        let worst = (1..bed.len())
            .map(|i| d - (bed.pos[i] - bed.pos[i - 1]).length())
            .fold(0.0f64, f64::max)
            / d;
        (st, worst)
    };
    let (free, worst) = run(1000);
    assert!(!free.projection_capped);
    assert!(
        (2..1000).contains(&free.projection_sweeps),
        "{} sweeps",
        free.projection_sweeps
    );
    assert!(worst <= 1e-8, "overlap {worst} d left");
    let (capped, worst) = run(1);
    assert_eq!(capped.projection_sweeps, 2);
    assert!(capped.projection_capped);
    assert!(worst > 1e-8, "overlap {worst} d left");
}
