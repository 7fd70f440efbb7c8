//! The gap projection after `x += dt·v` against hand-solved cases: overlaps
//! pushed out to exact touching, with the position Gauss–Seidel sweeps alone
//! and with the direct (Gauss–Newton) phase that takes over where they stall.
//!
//! Each case starts at rest with the disks overlapping: the step's solve
//! leaves every velocity zero (the contacts hold them, `un* = 0` on an
//! overlapping contact), so what moves the disks is the projection alone,
//! and where every overlapping contact must end touching the end state is
//! unique and known.

mod common;

use glam::DVec2;
use granrec::cd::{Solver, SolverKind, StepStats};
use granrec::deposition::run;
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::Bed;

fn scene(width_d: f64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = 90.0;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = width_d;
    s.cd.solver = SolverKind::Newton;
    s
}

/// A bed of `fixed` and `free` disks (centres in d) after one step from
/// rest, with the direct phase (after `stall` stalled sweeps, 10 when on)
/// or without it (`stall = 0`). The step must solve its laws and the
/// projection must end within its tolerance.
fn stepped(s: &Scene, fixed: &[(f64, f64)], free: &[(f64, f64)], stall: u32) -> (Bed, StepStats) {
    let mut bed = common::bed_with(s, fixed, free);
    let mut solver = Solver::new(s, &bed);
    solver.params.projection_stall = stall;
    let st = solver.step(&mut bed, &mut ());
    assert!(
        st.converged && !st.projection_capped,
        "stall {stall}: {st:?}"
    );
    (bed, st)
}

/// The largest distance of a free disk from where it should end, in d
/// (x periodic).
fn off(s: &Scene, bed: &Bed, want: &[(f64, f64)]) -> f64 {
    let d = s.diameter();
    want.iter()
        .enumerate()
        .map(|(i, &(x, y))| {
            let mut e = bed.pos[bed.n_fixed + i] - DVec2::new(x * d, y * d);
            e.x -= (e.x / bed.width).round() * bed.width;
            e.length() / d
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_column_of_overlapping_disks_is_pushed_up_to_touching() {
    // Five disks stacked on the floor, each 1e-3 d into the next and the
    // lowest 1e-3 d into the floor: they must end at heights 0.5, 1.5, …
    // 4.5 d exactly, whichever way the projection gets there.
    let s = scene(16.0);
    let start: Vec<(f64, f64)> = (0..5)
        .map(|i| (8.0, 0.5 - 1e-3 + i as f64 * (1.0 - 1e-3)))
        .collect();
    let want: Vec<(f64, f64)> = (0..5).map(|i| (8.0, 0.5 + i as f64)).collect();
    for stall in [0, 10] {
        let (bed, _) = stepped(&s, &[], &start, stall);
        let e = off(&s, &bed, &want);
        assert!(e <= 1e-8, "stall {stall}: {e:e} d from the touching column");
    }
}

#[test]
fn a_disk_pressed_into_a_pocket_ends_at_its_apex() {
    // Two fixed disks side by side on the floor and a free disk pressed
    // into the pocket between them, into both, centred or not: the only
    // position touching both is the apex (10.5, 0.5 + √3/2) d.
    let s = scene(16.0);
    let fixed = [(10.0, 0.5), (11.0, 0.5)];
    let h = 3f64.sqrt() / 2.0;
    let want = [(10.5, 0.5 + h)];
    for start in [(10.5, 0.5 + h - 0.01), (10.51, 0.5 + h - 0.02)] {
        for stall in [0, 10] {
            let (bed, _) = stepped(&s, &fixed, &[start], stall);
            let e = off(&s, &bed, &want);
            assert!(e <= 1e-8, "{start:?}, stall {stall}: {e:e} d from the apex");
        }
    }
}

#[test]
fn an_overlapping_triangle_is_pushed_apart_about_its_centroid() {
    // Three disks in free fall, each 1e-2 d into the other two: they fall
    // together (no relative velocity, nothing to solve, no contact loaded),
    // and the projection must leave no overlap, with the centroid where the
    // fall took it (each correction moves two equal masses by equal and
    // opposite amounts). An unloaded contact is not pulled: the sweeps may
    // leave a pair apart that a later correction moved off (the triangle
    // is not unique), the direct phase holds all three at zero.
    let s = scene(16.0);
    let side = 1.0 - 1e-2;
    let h = side * 3f64.sqrt() / 2.0;
    let start = [(8.0, 5.0), (8.0 + side, 5.0), (8.0 + side / 2.0, 5.0 + h)];
    let d = s.diameter();
    for stall in [0, 10] {
        let (bed, st) = stepped(&s, &[], &start, stall);
        let fall = s.cd.gravity * s.cd.dt * s.cd.dt;
        let want = DVec2::new(8.0 + side / 2.0, 5.0 + h / 3.0) * d - DVec2::new(0.0, fall);
        let centroid = (bed.pos[0] + bed.pos[1] + bed.pos[2]) / 3.0;
        assert!(
            (centroid - want).length() <= 1e-12 * d,
            "stall {stall}: centroid moved {:e} d",
            (centroid - want).length() / d
        );
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            let gap = (bed.pos[i] - bed.pos[j]).length() / d - 1.0;
            assert!(gap >= -1e-8, "stall {stall}: overlap {i}-{j} {gap:e} d");
            if st.projection_direct > 0 {
                assert!(gap.abs() <= 1e-8, "stall {stall}: gap {i}-{j} {gap:e} d");
            }
        }
    }
}

#[test]
fn a_squeezed_lattice_is_restored_and_the_direct_phase_ends_the_sweeps() {
    // Ten layers of a triangular lattice on a fixed row (periodic, 8 d
    // wide), squeezed vertically by 1e-3, so that every contact between
    // layers overlaps by 7.5e-4 d: every one must end touching, which
    // leaves the unsqueezed lattice. Position Gauss–Seidel spreads the
    // corrections through the layers like a diffusion, many sweeps; the
    // direct phase closes them in a few Gauss–Newton steps.
    let s = scene(8.0);
    let h = 3f64.sqrt() / 2.0;
    let fixed: Vec<(f64, f64)> = (0..8).map(|i| (i as f64 + 0.5, 0.5)).collect();
    let site = |k: usize, i: usize, squeeze: f64| {
        let shift = if k % 2 == 1 { 0.5 } else { 0.0 };
        (i as f64 + 0.5 + shift, 0.5 + k as f64 * h * (1.0 - squeeze))
    };
    let start: Vec<(f64, f64)> = (1..=10)
        .flat_map(|k| (0..8).map(move |i| (k, i)))
        .map(|(k, i)| site(k, i, 1e-3))
        .collect();
    let want: Vec<(f64, f64)> = (1..=10)
        .flat_map(|k| (0..8).map(move |i| (k, i)))
        .map(|(k, i)| site(k, i, 0.0))
        .collect();
    let mut sweeps = [0u32; 2];
    for (n, stall) in [0, 10].into_iter().enumerate() {
        let (bed, st) = stepped(&s, &fixed, &start, stall);
        assert_eq!(st.projection_direct > 0, stall > 0, "stall {stall}: {st:?}");
        // The sweeps stop once a sweep's corrections are all within the
        // tolerance (1e-9 d), which leaves the heights of ten layers off by
        // up to about 10 × 1e-9 d / cos 30° (1.2e-8 d measured); the
        // Gauss–Newton steps converge to the lattice (1.4e-10 d measured).
        let bound = if stall == 0 { 2e-8 } else { 1e-9 };
        let e = off(&s, &bed, &want);
        eprintln!(
            "squeezed lattice, projection_stall {stall}: {} sweeps, {} direct phases, {e:.1e} d from the lattice",
            st.projection_sweeps, st.projection_direct
        );
        assert!(e <= bound, "stall {stall}: {e:e} d from the lattice");
        sweeps[n] = st.projection_sweeps;
    }
    // 856 and 12 sweeps when this was written.
    assert!(
        sweeps[1] * 20 < sweeps[0],
        "sweeps without / with the direct phase: {sweeps:?}"
    );
}

#[test]
fn the_direct_phase_is_a_newton_scene_choice() {
    // The squeezed lattice above, one step: at θc = 90° by default the
    // projection sweeps alone; with `cd.projection_direct = true` the
    // Newton solver's projection takes a direct phase there, and so it does
    // by default at θc = 0; Gauss–Seidel (the paper's method) keeps the
    // sweeps alone either way.
    let s0 = scene(8.0);
    let h = 3f64.sqrt() / 2.0;
    let fixed: Vec<(f64, f64)> = (0..8).map(|i| (i as f64 + 0.5, 0.5)).collect();
    let start: Vec<(f64, f64)> = (1..=10)
        .flat_map(|k| (0..8).map(move |i| (k, i)))
        .map(|(k, i)| {
            let shift = if k % 2 == 1 { 0.5 } else { 0.0 };
            (i as f64 + 0.5 + shift, 0.5 + k as f64 * h * (1.0 - 1e-3))
        })
        .collect();
    let direct_phases = |s: &Scene| {
        let mut bed = common::bed_with(s, &fixed, &start);
        let mut solver = Solver::new(s, &bed);
        solver.step(&mut bed, &mut ()).projection_direct
    };
    assert_eq!(s0.cd.projection_direct, None);
    assert_eq!(direct_phases(&s0), 0);
    let mut on = s0.clone();
    on.cd.projection_direct = Some(true);
    assert!(direct_phases(&on) > 0);
    let mut zero = s0.clone();
    zero.theta_c_deg = 0.0;
    assert!(direct_phases(&zero) > 0);
    let mut gs = on.clone();
    gs.cd.solver = SolverKind::Nlgs;
    assert_eq!(direct_phases(&gs), 0);
}

#[test]
fn the_direct_phase_never_moves_a_disk_farther_than_a_step_can() {
    // Eight disks in a ring on the floor around a periodic box, every other
    // one raised by 0.02 d (a shallow zig-zag), each overlapping both
    // neighbours by 0.01 d. The overlaps come apart only by a deeper
    // zig-zag, and near the flat ring the gaps' normals are almost
    // horizontal: Gauss–Newton steps, linear in the rise, overshoot (0.12 d
    // in one phase when this was written). The farthest a step can move a
    // disk is `vmax·dt` (0.09 d): the direct phase may not move one farther
    // (`projection_max_move`), and the sweeps go on in small corrections
    // (0.027 d at most, measured). Without that bound it jumps.
    let rise = 0.02;
    let sx = (0.99f64 * 0.99 - rise * rise).sqrt();
    let s = scene(8.0 * sx);
    let d = s.diameter();
    let start: Vec<(f64, f64)> = (0..8)
        .map(|i| (0.5 + sx * i as f64, 0.5 + rise * (i % 2) as f64))
        .collect();
    // `StepStats::projection`: the largest single correction, a sweep's or
    // a direct phase's, in d (the sweeps' own are small steps; this ring
    // takes hundreds of them).
    let largest_move = |max_move: Option<f64>| {
        let mut bed = common::bed_with(&s, &[], &start);
        let mut solver = Solver::new(&s, &bed);
        solver.params.projection_stall = 10;
        let bound = solver.params.projection_max_move / d;
        if let Some(m) = max_move {
            solver.params.projection_max_move = m;
        }
        let st = solver.step(&mut bed, &mut ());
        (st.projection, bound, st)
    };
    let (moved, bound, st) = largest_move(None);
    assert!(
        (bound * d - s.cd.vmax * s.cd.dt).abs() <= 1e-15,
        "the bound is vmax·dt: {bound:e} d"
    );
    assert!(
        st.projection_direct > 0 && moved <= bound,
        "a correction of {moved:.3} d, more than vmax·dt = {bound:.3} d: {st:?}"
    );
    let (unbounded, _, st) = largest_move(Some(f64::INFINITY));
    eprintln!("ring: largest correction {moved:.4} d with the bound, {unbounded:.4} d without");
    assert!(
        unbounded > bound,
        "without the bound the phase should jump (largest correction {unbounded:.3} d): {st:?}"
    );
}

#[test]
fn a_disk_caught_above_an_exact_width_pocket_rests_there_without_a_cycle() {
    // The cycle built by hand. A row substrate 8 d wide, its first layer in
    // every pocket, the second in every pocket but one: that one is exactly
    // a diameter wide between its two neighbours. Every free disk is off
    // its lattice site by up to 1e-9 d (a bed's positions are exact to the
    // projection's tolerance only). A disk released 0.1 d above the empty
    // site falls in and is caught by no-slip friction on the tangents of
    // its two side contacts a little above the site, where their gaps,
    // about h²/2d, count as touching. From there, pulling the two loaded
    // gaps closed pushed the neighbours into the layer below, pushing them
    // out re-opened the gaps, and the sweeps cycled to their cap in 2555
    // of 3000 steps with the bed at rest, creeping the caught disk down
    // (2e-7 d a step: the frictionless motion the pull limit exists to
    // forbid) and leaving 695 steps unconverged. Leaving those gaps open
    // after a cap ended the cycle in 2180 of those steps, but 1450 steps in
    // a row were unconverged: the Gauss–Seidel fallback of one loaded a
    // contact across a gap of 9e-5 d, which the next step then counted as
    // closed (friction and a closing target beside a stuck contact: no
    // solution), and so on. Measured with both rules: 6 capped steps, 5
    // unconverged, the disk at rest 1.1e-3 d above its site.
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = 22.5;
    s.substrate.kind = SubstrateKind::Row;
    s.box_.width_d = 8.0;
    let h = 3f64.sqrt() / 2.0;
    let mut state = 12345u64;
    let mut jitter = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 1e-9
    };
    let fixed: Vec<(f64, f64)> = (0..8).map(|i| (0.5 + i as f64, 0.5)).collect();
    let mut free: Vec<(f64, f64)> = (0..8)
        .map(|i| (1.0 + i as f64 + jitter(), 0.5 + h + jitter()))
        .collect();
    free.extend(
        (0..8)
            .filter(|&i| i != 4)
            .map(|i| (0.5 + i as f64 + jitter(), 0.5 + 2.0 * h + jitter())),
    );
    let site = 0.5 + 2.0 * h;
    free.push((4.5, site + 0.1));
    let mut bed = common::bed_with(&s, &fixed, &free);
    let caught = bed.len() - 1;
    let d = s.diameter();
    let mut solver = Solver::new(&s, &bed);
    let (steps, mut capped, mut unconverged) = (3000, 0, 0);
    let mut y_at_rest = f64::NAN;
    let mut last = StepStats::default();
    for k in 0..steps {
        last = solver.step(&mut bed, &mut ());
        capped += u32::from(last.projection_capped);
        unconverged += u32::from(!last.converged);
        if k == steps - 1000 {
            y_at_rest = bed.pos[caught].y;
        }
    }
    let above = bed.pos[caught].y / d - site;
    let crept = (bed.pos[caught].y - y_at_rest).abs() / d;
    let overlap = bed
        .contacts(0.0)
        .iter()
        .map(|c| -c.gap / d)
        .fold(0.0, f64::max);
    eprintln!(
        "exact-width pocket: {capped} of {steps} steps capped, {unconverged} unconverged, the disk {above:.3e} d above its site, crept {crept:.3e} d in the last 1000 steps, overlap {overlap:.3e} d"
    );
    // The case itself: the disk fell, and was caught above its site (at the
    // site it would rest on the layer below, and nothing would cycle).
    assert!(
        above > 1e-5 && above < 1e-2,
        "the disk ends {above:e} d above its site"
    );
    assert!(
        last.max_speed < s.release.rest_speed,
        "not at rest: {last:?}"
    );
    assert!(capped * 100 < steps, "{capped} of {steps} steps at the cap");
    assert!(
        unconverged * 100 < steps,
        "{unconverged} of {steps} steps unconverged"
    );
    // At rest it stays: a locked disk is not pulled.
    assert!(
        crept < 1e-9,
        "the caught disk crept {crept:e} d in 1000 steps"
    );
    assert!(overlap <= 1e-9, "overlap {overlap:e} d left");
}

#[test]
fn a_disk_caught_in_a_pocket_of_the_second_layer_leaves_no_overlap_and_no_cycle() {
    // The same case in depositions: on the row substrate the second
    // layer's pockets are d apart, so an empty pocket between two filled
    // ones is exactly one diameter wide, and a disk dropping into it is
    // caught on the tangents of its two side contacts a little above the
    // pocket, where the sweeps cycle to their cap. Stopped there, they left
    // overlaps behind, the next step's sweeps took them up again, and the
    // cycle ran on at the cap step after step with the bed at rest
    // (measured on these runs before the fix: seed 0, 1153 of 6953 steps at
    // the cap and an overlap of 1.5e-7 d at the end).
    let mut capped = 0;
    for seed in 0..4 {
        let mut s = Scene::default();
        s.method = Method::Cd;
        s.theta_c_deg = 22.5;
        s.substrate.kind = SubstrateKind::Row;
        s.box_.width_d = 32.0;
        s.disks.count = 300;
        s.release.seed = seed;
        let cd = run(&s, &mut ()).unwrap().cd.unwrap();
        assert!(cd.settled, "seed {seed}: {cd:?}");
        // The projection's own tolerance, 1e-9 d.
        assert!(
            cd.final_max_overlap_d <= 1e-9,
            "seed {seed}: overlap {:.3e} d left",
            cd.final_max_overlap_d
        );
        assert!(
            cd.projection_capped_steps * 100 < cd.steps,
            "seed {seed}: {} of {} steps at the cap",
            cd.projection_capped_steps,
            cd.steps
        );
        capped += cd.projection_capped_steps;
    }
    // The case itself: some run must reach the cap, or this test no longer
    // exercises it (pick seeds that do).
    assert!(capped > 0, "no run reached the projection's cap");
}
