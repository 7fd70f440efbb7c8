//! Hard cases, each built exactly, each asserting that the solvers stay
//! numerically stable: no NaN or infinity, bounded overlap, no energy gain,
//! bounded sweeps, and the run finishes. Heavier variants are `#[ignore]`d
//! (run them with `cargo test --release --test hard_cases -- --ignored`;
//! docs/physics.md, "Hard cases", lists what each reaches). The 10⁵-disk CA
//! bed is `a_hundred_thousand_disk_bed_keeps_every_invariant` in
//! tests/ca_invariants.rs.

mod common;
use common::assert_cd_end_state;
use glam::DVec2;
use granrec::cd::{CdStats, Solver, SolverKind, settle};
use granrec::deposition::run;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::{Bed, Other};

const H: f64 = 0.866_025_403_784_438_6; // √3/2

/// Watches every CD step: finiteness, overlap, energy, sweeps.
#[derive(Default)]
struct Guard {
    steps: u64,
    max_sweeps: u32,
    unconverged: u64,
    worst_overlap: f64,
    /// Largest rise of the mechanical energy between two converged steps
    /// with the same bodies, in units of m g d (one disk lifted by one
    /// diameter).
    worst_rise: f64,
    /// The same over the steps that ended at the sweep cap, where Gauss–
    /// Seidel left the laws unmet (reported and bounded loosely).
    worst_rise_capped: f64,
    last: Option<(usize, f64)>,
    mgd: f64,
    finite: bool,
    d: f64,
}

impl Guard {
    fn new(s: &Scene) -> Self {
        let m = s.disks.density * std::f64::consts::PI * s.radius().powi(2);
        Guard {
            mgd: m * s.cd.gravity * s.diameter(),
            finite: true,
            d: s.diameter(),
            ..Default::default()
        }
    }

    /// The assertions every hard case shares.
    /// Energy: Moreau–Jean moves a disk along its end-of-step velocity, so
    /// a disk rolling over another at speed v leaves the circle it rolls on
    /// by (v dt)²/2d in a step and its weight rises by that much (the next
    /// step's contact takes it back): per step the energy may rise by at most
    /// `movers` such lifts at the velocity barrier, `movers·(vmax dt)²/2d²`
    /// m g d, and by nothing more.
    /// The bound is fixed before the run: it does not grow with the overlap
    /// the run reaches (asserted below `overlap_d` separately). Pushing out
    /// an overlap (the predictive Signorini target closes it within a step)
    /// gets no allowance of its own: in every case the measured rise stays
    /// under the rolling lift alone (largest: 1.3e-2 against 0.125 m g d at
    /// dt = 0.00707 s, with overlaps up to 1.6e-2 d), so energy from
    /// push-out beyond that is a failure, not a looser bound.
    fn check(&self, what: &str, overlap_d: f64, s: &Scene, movers: usize) {
        let rise_mgd = movers as f64 * (s.cd.vmax * s.cd.dt).powi(2) / (2.0 * self.d * self.d);
        eprintln!(
            "{what}: steps {}, max sweeps {}, unconverged {}, overlap {:.2e} d, energy rise {:.2e} m g d (bound {:.2e})",
            self.steps,
            self.max_sweeps,
            self.unconverged,
            self.worst_overlap / self.d,
            self.worst_rise,
            rise_mgd
        );
        eprintln!(
            "    energy rise in capped steps {:.2e} m g d",
            self.worst_rise_capped
        );
        assert!(
            self.worst_rise_capped < 0.1,
            "{what}: the energy rose by {:e} m g d in a step at the sweep cap",
            self.worst_rise_capped
        );
        assert!(
            self.finite,
            "{what}: a NaN or infinite position or velocity"
        );
        assert!(self.steps > 0, "{what}: no step was taken");
        assert!(
            self.worst_overlap / self.d < overlap_d,
            "{what}: overlap reached {:e} d",
            self.worst_overlap / self.d
        );
        assert!(
            self.worst_rise < rise_mgd,
            "{what}: the energy rose by {:e} m g d in one step",
            self.worst_rise
        );
    }
}

impl Observer for Guard {
    fn wants_cd_contacts(&self) -> bool {
        true
    }
    fn cd_step(&mut self, v: &CdStepView) {
        self.steps += 1;
        self.max_sweeps = self.max_sweeps.max(v.sweeps);
        if !v.converged {
            self.unconverged += 1;
        }
        let bed = v.bed;
        let n = bed.n_fixed;
        self.finite &= bed.pos.iter().all(|p| p.is_finite())
            && v.velocities.iter().all(|u| u.is_finite())
            && v.omegas.iter().all(|w| w.is_finite());
        for c in v.contacts {
            self.worst_overlap = self.worst_overlap.max(-c.gap);
        }
        let g = self.mgd / self.d; // m g of one disk (equal disks)
        let e = v.kinetic_energy + (n..bed.len()).map(|i| g * bed.pos[i].y).sum::<f64>();
        if let Some((len, before)) = self.last
            && len == bed.len()
        {
            let rise = (e - before) / self.mgd;
            if v.converged {
                self.worst_rise = self.worst_rise.max(rise);
            } else {
                self.worst_rise_capped = self.worst_rise_capped.max(rise);
            }
        }
        self.last = Some((bed.len(), e));
    }
}

fn cd_scene(theta_c_deg: f64, substrate: SubstrateKind, width_d: f64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = theta_c_deg;
    s.substrate.kind = substrate;
    s.box_.width_d = width_d;
    s
}

fn settle_for(s: &Scene, bed: &mut Bed, seconds: f64, g: &mut Guard) -> (Solver, CdStats, bool) {
    let mut solver = Solver::new(s, bed);
    let mut stats = CdStats::default();
    let rested = settle(
        &mut solver,
        bed,
        &mut stats,
        s.release.rest_speed,
        seconds,
        g,
    )
    .unwrap();
    stats.end_state(&solver, bed);
    (solver, stats, rested)
}

/// Largest distance of a deposited disk from its triangular-lattice site on
/// a contiguous row of disks centred at ((k + ½) d, ½ d), in diameters.
fn lattice_deviation(bed: &Bed, d: f64) -> (f64, f64) {
    let mut worst: f64 = 0.0;
    let mut top: f64 = 0.0;
    for p in &bed.pos[bed.n_fixed..] {
        let (x, y) = (p.x / d, p.y / d);
        let layer = ((y - 0.5) / H).round();
        let fx = x - 0.5 - 0.5 * layer;
        let dev = DVec2::new(fx - fx.round(), y - 0.5 - layer * H).length();
        worst = worst.max(dev);
        top = top.max(layer);
    }
    (worst, top)
}

/// Fraction of deposited disks within `tol` diameters of a lattice site.
fn lattice_on_site(bed: &Bed, d: f64, tol: f64) -> f64 {
    let n = bed.len() - bed.n_fixed;
    let ok = bed.pos[bed.n_fixed..]
        .iter()
        .filter(|p| {
            let (x, y) = (p.x / d, p.y / d);
            let layer = ((y - 0.5) / H).round();
            let fx = x - 0.5 - 0.5 * layer;
            DVec2::new(fx - fx.round(), y - 0.5 - layer * H).length() < tol
        })
        .count();
    ok as f64 / n as f64
}

#[test]
fn ca_lattice_growth_at_zero_angle_stays_on_sites_over_six_hundred_layers() {
    // The paper notes that at θc = 0 a tiny error is amplified exponentially
    // layer after layer. With every disk seated exactly on its two supports
    // (docs/physics.md) granrec keeps 5000 disks, 625 layers, on their sites.
    let mut s = Scene::default();
    s.theta_c_deg = 0.0;
    s.box_.width_d = 8.0;
    s.disks.count = 5000;
    let out = run(&s, &mut ()).unwrap();
    let (dev, layers) = lattice_deviation(&out.bed, s.diameter());
    assert!(layers >= 620.0, "only {layers} layers");
    assert!(dev < 1e-9, "a disk is {dev:e} d off its lattice site");
}

/// CD at θc = 0 on an 8-disk contiguous row: the triangular lattice, layer
/// by layer; returns (largest lattice deviation in d, layers, guard).
fn cd_lattice(
    count: i64,
    solver: SolverKind,
    direct: bool,
    seed: i64,
) -> (f64, f64, Guard, Scene, granrec::deposition::RunOutput) {
    let mut s = cd_scene(0.0, SubstrateKind::Row, 8.0);
    s.disks.count = count;
    s.release.seed = seed;
    s.cd.solver = solver;
    s.cd.projection_direct = Some(direct);
    let mut g = Guard::new(&s);
    let out = run(&s, &mut g).unwrap();
    let (dev, layers) = lattice_deviation(&out.bed, s.diameter());
    (dev, layers, g, s, out)
}

/// What the CD growth at θc = 0 must keep, at any size, run by run over
/// `seeds`, and over them all: the mean ρ off the lattice and, with the
/// direct phase, few steps unconverged.
fn assert_cd_zero_angle_growth(count: i64, solver: SolverKind, direct: bool, seeds: &[i64]) {
    let (mut steps, mut unconverged, mut rho_sum) = (0, 0, 0.0);
    for &seed in seeds {
        let (g, rho) = cd_zero_angle_growth(count, solver, direct, seed);
        steps += g.steps;
        unconverged += g.unconverged;
        rho_sum += rho;
    }
    // Not the lattice: the first layer sits in its pockets (to 1e-4 d), but
    // from the second layer on a disk rolling into a pocket also touches a
    // seated neighbour, and without sliding its three contacts lock it
    // before it reaches the bottom (a static equilibrium of the model, not
    // a solver failure: CA ignores that friction). A single bed may still
    // grow as the lattice (ρ 0.908 in 3 of 36 seeds, with and without the
    // changes of issue #12's projection), so over several seeds it is the
    // mean that must stay off it.
    let rho = rho_sum / seeds.len() as f64;
    assert!(
        rho > 0.75 && rho < 0.88,
        "mean ρ = {rho} over seeds {seeds:?} (lattice 0.907)"
    );
    // The direct phase closes the projection's gaps that over-determined
    // the next steps. Measured over seeds 1–36 (200 disks): 407 of 184 084
    // steps unconverged (0.22 %), 39 at most in a run; seeds 1–6, 57 of
    // about 30 400. (Before the rules for an unconverged step's impulses and
    // for a capped projection: 688, 0.37 %, and 71 at most.)
    assert!(
        !direct || unconverged * 250 < steps,
        "{unconverged} of {steps} steps unconverged with the direct projection over seeds {seeds:?}"
    );
}

/// One run of [`assert_cd_zero_angle_growth`], its own checks; returns the
/// guard and ρ.
fn cd_zero_angle_growth(count: i64, solver: SolverKind, direct: bool, seed: i64) -> (Guard, f64) {
    let (dev, layers, g, s, out) = cd_lattice(count, solver, direct, seed);
    eprintln!(
        "CD ({solver:?}, direct projection {direct}) θc = 0, {count} disks, seed {seed}: steps {}, unconverged {}, overlap {:.2e} d, energy rise {:.2e} / {:.2e} (capped) m g d, ρ {:?}, largest lattice deviation {dev:.2e} d, on sites {:.3}",
        g.steps,
        g.unconverged,
        g.worst_overlap / g.d,
        g.worst_rise,
        g.worst_rise_capped,
        out.metrics.rho,
        lattice_on_site(&out.bed, s.diameter(), 1e-3)
    );
    assert!(g.finite, "NaN");
    assert!(
        g.worst_overlap / g.d < 5e-3,
        "transient overlap {} d",
        g.worst_overlap / g.d
    );
    assert!(g.worst_rise < 0.1, "energy rose by {} m g d", g.worst_rise);
    assert!(
        g.worst_rise_capped < 0.1,
        "energy rose by {} m g d in a capped step",
        g.worst_rise_capped
    );
    assert!(
        (g.unconverged as f64) < 0.05 * g.steps as f64,
        "{} of {} steps at the cap",
        g.unconverged,
        g.steps
    );
    assert!(layers as i64 >= count / 8 - 8, "only {layers} layers");
    let cd = out.cd.unwrap();
    assert!(cd.settled);
    assert!(
        cd.final_max_overlap_d < 1e-4,
        "final overlap {}",
        cd.final_max_overlap_d
    );
    let rho = out.metrics.rho.unwrap();
    let first: Vec<f64> = out.bed.pos[out.bed.n_fixed..]
        .iter()
        .map(|p| p.y / s.diameter())
        .filter(|&y| y < 1.8)
        .collect();
    assert_eq!(first.len(), 8, "first layer {first:?}");
    // Gauss–Seidel seats every disk of the first layer in its pocket. The
    // exact solver jams some on a seated neighbour first, as the layers
    // above jam (measured: 2 of 8, 2.8e-3 d above the pocket, without the
    // direct phase): each such disk must touch a first-layer neighbour and
    // stay within 1e-2 d.
    let d = s.diameter();
    let layer: Vec<DVec2> = out.bed.pos[out.bed.n_fixed..]
        .iter()
        .copied()
        .filter(|p| p.y / d < 1.8)
        .collect();
    for p in &layer {
        let y = p.y / d;
        if (y - 0.5 - H).abs() < 1e-4 {
            continue;
        }
        // With the direct phase too: seed 6 has a disk 5.8e-4 d above its
        // pocket, caught between two seated neighbours exactly d apart.
        // (Every disk was seated on seed 1 while the projection's cycle
        // crept caught disks into their pockets.)
        assert!(
            solver == SolverKind::Newton && y > 0.5 + H && y < 0.5 + H + 1e-2,
            "first layer at y = {y} d"
        );
        let touches = layer.iter().any(|q| {
            let mut dx = (q.x - p.x).abs() % out.bed.width;
            dx = dx.min(out.bed.width - dx);
            let dist = DVec2::new(dx, q.y - p.y).length();
            dist > 0.5 * d && dist < d * (1.0 + 1e-6)
        });
        assert!(
            touches,
            "first-layer disk at y = {y} d, off its pocket, touches no neighbour"
        );
    }
    (g, rho)
}

#[test]
fn cd_at_zero_angle_grows_stably_and_jams_off_the_lattice() {
    // The hardest case for Gauss–Seidel: without rolling resistance and
    // without sliding, three mutually touching disks cannot turn (their
    // no-slip constraints frustrate every rotation), so each arrival in a
    // pocket is a rigid, hyperstatic impact. Measured (200 disks): 21 of
    // 4 965 steps reach the sweep cap, transient overlaps up to 2.2e-4 d,
    // energy rises up to 2.2e-3 m g d, which the next steps take back; the
    // end state is static, balanced and overlap-free. Pinned here are
    // bounds with a margin over those (docs/physics.md, "Hard cases"). (Up
    // to issue #11, while touching contacts had the target −g/dt, ~10 % of
    // the steps reached the cap and overlaps reached 2e-2 d.)
    assert_cd_zero_angle_growth(200, SolverKind::Nlgs, false, &[1]);
}

#[test]
fn cd_at_zero_angle_grows_stably_with_the_newton_solver() {
    // The same case and bounds with the Newton step solver: every step it
    // solves meets the laws to 1e-7 g·dt, the others fall back to
    // Gauss–Seidel (counted as unconverged when inexact).
    assert_cd_zero_angle_growth(200, SolverKind::Newton, false, &[1]);
}

#[test]
fn cd_at_zero_angle_grows_stably_with_the_newton_solver_and_the_direct_projection() {
    // The same case with `cd.projection_direct = true` (the default at
    // θc = 0), over six seeds: the same bounds, and at most one step in 250
    // unconverged over them.
    assert_cd_zero_angle_growth(200, SolverKind::Newton, true, &[1, 2, 3, 4, 5, 6]);
}

#[test]
#[ignore = "heavy: 1600 disks of CD, more than 25 minutes; see docs/physics.md"]
fn cd_at_zero_angle_grows_stably_over_two_hundred_layers() {
    assert_cd_zero_angle_growth(1600, SolverKind::Nlgs, false, &[1]);
}

#[test]
#[ignore = "heavy: 1600 disks of CD with the Newton solver, about 13 CPU-minutes; see docs/physics.md"]
fn cd_at_zero_angle_grows_stably_over_two_hundred_layers_with_the_newton_solver() {
    assert_cd_zero_angle_growth(1600, SolverKind::Newton, false, &[1]);
}

#[test]
fn a_two_hundred_disk_column_stands_when_rolling_is_rigid() {
    // θc = 90°: a vertical column of 200 touching disks on one fixed disk is
    // one rigid chain. It must neither tilt nor buckle, and its shortening
    // (overlaps the tolerance leaves) must stay small. From a cold start (no
    // impulses to warm-start from):
    // - the Newton solver (the default) solves every step to its law
    //   tolerance, so the shortening is at most 200 contacts' approach of
    //   law_tolerance·g·dt over one step each (measured: 10 steps, no
    //   Gauss–Seidel sweep, overlaps of 2e-13 d);
    // - Gauss–Seidel with its CG steps (on at this θc, cap 1000): measured,
    //   at most 251 sweeps in a step and no step at the cap. (While touching
    //   contacts had the target −g/dt, each sweep pushed the lower disks'
    //   overlaps out again and the column needed the cap raised to 100 000
    //   to stand.)
    // docs/physics.md, "Hard cases".
    for solver in [SolverKind::Newton, SolverKind::Nlgs] {
        let mut s = cd_scene(90.0, SubstrateKind::Floor, 16.0);
        s.cd.solver = solver;
        let col: Vec<(f64, f64)> = (1..=200).map(|k| (8.0, 0.5 + k as f64)).collect();
        let mut bed = common::bed_with(&s, &[(8.0, 0.5)], &col);
        let before = bed.pos.clone();
        let mut g = Guard::new(&s);
        let (solver_, stats, _) = settle_for(&s, &mut bed, 0.3, &mut g);
        g.check(&format!("200-disk column, {solver:?}"), 1e-3, &s, 200);
        let d = s.diameter();
        let sideways = (1..bed.len())
            .map(|i| (bed.pos[i].x - before[i].x).abs())
            .fold(0.0, f64::max);
        assert!(
            sideways < 1e-12 * d,
            "{solver:?}: tilted by {} d",
            sideways / d
        );
        let sank = (before[200].y - bed.pos[200].y) / d;
        // Gauss–Seidel: 200 contacts, each left overlapping by ~5e-5 d by
        // its tolerance.
        let bound = match solver {
            SolverKind::Newton => 200.0 * s.cd.law_tolerance * s.cd.gravity * s.cd.dt.powi(2) / d,
            SolverKind::Nlgs => 2e-2,
        };
        assert!(sank.abs() < bound, "{solver:?}: the top sank by {sank} d");
        let (f, _) = solver_.imbalance(&bed);
        assert!(f < 1e-2, "{solver:?}: force imbalance {f} m g");
        assert!(stats.final_max_speed < s.release.rest_speed);
        assert_eq!(stats.unconverged_steps, 0, "{solver:?}: unconverged steps");
    }
}

/// A straight chain of `n` disks leaning at `lean_deg` from the vertical on
/// one fixed disk: every contact at the same angle, below any θc > lean, so
/// the CA model keeps it standing whatever its height.
fn leaning_chain(s: &Scene, n: usize, lean_deg: f64) -> Bed {
    let (sn, cs) = lean_deg.to_radians().sin_cos();
    let chain: Vec<(f64, f64)> = (1..=n)
        .map(|k| (4.0 + k as f64 * sn, 0.5 + k as f64 * cs))
        .collect();
    common::bed_with(s, &[(4.0, 0.5)], &chain)
}

/// A 30-disk chain leaning at 20° at θc = 90°, settled for `seconds`:
/// returns how far any disk moved (d), the guard and the solver's stats.
fn rigid_leaning_chain(seconds: f64, krylov: bool) -> (f64, Guard, CdStats, Scene) {
    let mut s = cd_scene(90.0, SubstrateKind::Floor, 32.0);
    s.cd.solver = SolverKind::Nlgs; // Gauss–Seidel, alone or with its CG steps
    s.cd.krylov = Some(krylov);
    let mut bed = leaning_chain(&s, 30, 20.0);
    let before = bed.pos.clone();
    let mut g = Guard::new(&s);
    let (_, mut stats, _) = settle_for(&s, &mut bed, seconds, &mut g);
    stats.finish();
    let moved = (1..bed.len())
        .map(|i| (bed.pos[i] - before[i]).length())
        .fold(0.0, f64::max)
        / s.diameter();
    (moved, g, stats, s)
}

#[test]
fn a_rigid_leaning_chain_stays_numerically_stable_and_reports_its_law_residual() {
    // With μr infinite and no sliding this chain is one rigid body on one
    // contact and must stand. Gauss–Seidel cannot solve it: its Delassus
    // operator has lever arms up to 30 d, the velocity-change rule stops
    // while stick is violated by ~4e-3 g·dt at every contact (even after
    // 100 000 sweeps), and the chain topples slowly. Pinned: the run stays
    // stable (finite, no overlap, no energy gain), and the law residual that
    // CdStats reports shows the violation the stopping rule misses.
    let (moved, g, stats, s) = rigid_leaning_chain(0.3, false);
    g.check("leaning chain at 90°", 5e-3, &s, 30);
    assert!(
        stats.max_law_residual > 10.0 * s.cd.tolerance,
        "law residual {} would mean Gauss–Seidel alone solves the chain",
        stats.max_law_residual
    );
    // It must stand, and with Gauss–Seidel alone it does not: pinned, so
    // that a solver change that holds it is seen (measured: 9.26 d in
    // 0.3 s). The CG steps hold it (next test).
    eprintln!("rigid leaning chain: moved {moved:.2} d in 0.3 s");
    assert!(
        moved > 1.0,
        "the chain moved only {moved} d: Gauss–Seidel alone now holds it; \
         update this test and docs/physics.md"
    );
}

#[test]
fn a_rigid_leaning_chain_stands_with_the_krylov_step() {
    // The conjugate-gradient steps (`cd.krylov`, the default at θc = 90°)
    // solve the chain's stick rows together: the chain stands.
    let (moved, g, stats, s) = rigid_leaning_chain(0.5, true);
    g.check("leaning chain at 90°, krylov", 1e-4, &s, 30);
    assert!(moved < 1e-3, "the rigid chain moved {moved} d");
    assert!(
        stats.max_law_residual < 1e-2,
        "law residual {}",
        stats.max_law_residual
    );
}

#[test]
fn a_leaning_chain_that_ca_would_keep_topples_under_finite_rolling_friction() {
    // Why CD is denser than CA even at θc = 80°–85° (docs/physics.md): the
    // base contact of a chain of k disks leaning at φ must carry the torque
    // k m g · (k d/2) sin φ with at most μr (d/2) k m g cos φ, so the chain
    // topples once k tan φ > μr = tan θc, although each contact angle
    // (φ = 20°) is far below θc. Here k tan φ = 30 · 0.364 = 10.9 > tan 80° =
    // 5.7, while 5 disks (1.8) stand.
    let mut s = cd_scene(80.0, SubstrateKind::Floor, 32.0);
    s.cd.max_sweeps = 100_000; // a cold chain: see the 200-disk column
    for (n, topples) in [(5, false), (30, true)] {
        let mut bed = leaning_chain(&s, n, 20.0);
        let top0 = bed.pos[n];
        let mut g = Guard::new(&s);
        settle_for(&s, &mut bed, 1.0, &mut g);
        g.check(&format!("{n}-disk leaning chain at 80°"), 2e-2, &s, n);
        let moved = (bed.pos[n] - top0).length() / s.diameter();
        if topples {
            assert!(moved > 1.0, "the {n}-disk chain only moved {moved} d");
        } else {
            assert!(moved < 1e-2, "the {n}-disk chain moved {moved} d");
        }
    }
}

#[test]
fn a_disk_released_exactly_above_a_disk_centre_stays_balanced_and_finite() {
    // At θc = 0 a disk landing exactly on top of another is in an unstable
    // equilibrium: with a vertical normal nothing breaks the symmetry, so CD
    // keeps it balanced (CA tosses a seeded coin instead, tests/ca_degenerate).
    let s = cd_scene(0.0, SubstrateKind::Floor, 16.0);
    let mut bed = common::bed_with(&s, &[(8.0, 0.5)], &[(8.0, 1.6)]);
    let mut g = Guard::new(&s);
    let (solver, stats, rested) = settle_for(&s, &mut bed, 1.0, &mut g);
    g.check("on top of a centre", 1e-3, &s, 1);
    assert!(rested);
    let d = s.diameter();
    assert_eq!(bed.pos[1].x, 8.0 * d, "the symmetry broke");
    assert!((bed.pos[1].y - 1.5 * d).abs() < 1e-4 * d);
    let (f, t) = solver.imbalance(&bed);
    assert!(f < 1e-4 && t < 1e-12, "imbalance {f}, {t}");
    assert!(stats.unconverged_steps == 0);
}

#[test]
fn a_disk_released_exactly_above_a_contact_point_lands_in_the_pocket_symmetrically() {
    // On the contiguous row, x = 8 d is the contact point of row disks 7 and 8:
    // the disk touches both at once and must carry equal normal impulses.
    let s = cd_scene(40.0, SubstrateKind::Row, 16.0);
    let d = s.diameter();
    let mut bed = common::bed_with(&s, &[], &[(8.0, 2.0)]);
    let mut g = Guard::new(&s);
    let (mut solver, _, rested) = settle_for(&s, &mut bed, 1.0, &mut g);
    g.check("above a contact point", 1e-3, &s, 1);
    assert!(rested);
    let p = bed.pos[bed.len() - 1];
    // Symmetric to the solver tolerance: Gauss–Seidel visits one support first.
    assert!((p.x - 8.0 * d).abs() < 1e-5 * d, "x = {} d", p.x / d);
    assert!((p.y - (0.5 + H) * d).abs() < 1e-4 * d, "y = {} d", p.y / d);
    // Both supports carry it, and together exactly its weight (without
    // sliding the split between them is not unique: see tests/cd_local.rs).
    let views = solver.contact_views(&bed).to_vec();
    let touching: Vec<_> = views.iter().filter(|c| c.gap < 1e-6 * d).collect();
    assert_eq!(touching.len(), 2, "{views:?}");
    let mut net = DVec2::ZERO;
    for c in &touching {
        assert!(c.rn > 0.0, "a support carries nothing: {c:?}");
        net += c.normal * c.rn + DVec2::new(c.normal.y, -c.normal.x) * c.rt;
    }
    let mg_dt = solver.mass(bed.len() - 1) * s.cd.gravity * s.cd.dt;
    assert!(
        (net - DVec2::new(0.0, mg_dt)).length() < 1e-4 * mg_dt,
        "{net:?} vs {mg_dt}"
    );
}

#[test]
fn a_disk_released_on_the_periodic_seam_lands_in_the_seam_pocket() {
    // x = 0 and x = W − ε are the pocket of the last and the first row disk,
    // across the periodic seam.
    let s = cd_scene(40.0, SubstrateKind::Row, 16.0);
    let d = s.diameter();
    for x in [0.0, 16.0 * d - 1e-15] {
        let mut bed = Bed::new(&s);
        bed.push(DVec2::new(x, 2.0 * d), s.radius());
        let mut g = Guard::new(&s);
        let (_, _, rested) = settle_for(&s, &mut bed, 1.0, &mut g);
        g.check("on the seam", 1e-3, &s, 1);
        assert!(rested);
        let p = bed.pos[bed.len() - 1];
        let dx = p.x.min(16.0 * d - p.x);
        assert!(dx < 1e-5 * d, "x = {} d", p.x / d);
        assert!((p.y - (0.5 + H) * d).abs() < 1e-4 * d, "y = {} d", p.y / d);
        let mut n = 0;
        bed.contacts_of(bed.len() - 1, 1e-6 * d, |c| {
            assert!(matches!(c.b, Other::Body(0) | Other::Body(15)), "{c:?}");
            n += 1;
        });
        assert_eq!(n, 2);
    }
}

#[test]
fn grazing_contacts_do_not_hold_a_falling_disk() {
    // A disk falling past a fixed disk exactly tangent to it (centres one
    // diameter apart horizontally), and one just touching it (1e-9 d of
    // overlap): without sliding a closed contact sticks tangentially, so the
    // touching disk could hang on the equator of its neighbour with an
    // infinitesimal normal force. It must not: it reaches the floor.
    let s = cd_scene(40.0, SubstrateKind::Floor, 16.0);
    let d = s.diameter();
    for offset in [1.0, 1.0 - 1e-9] {
        let mut bed = common::bed_with(&s, &[(8.0, 3.0)], &[(8.0 + offset, 3.0)]);
        let mut g = Guard::new(&s);
        let (_, _, rested) = settle_for(&s, &mut bed, 2.0, &mut g);
        g.check(&format!("grazing at {offset} d"), 1e-3, &s, 1);
        assert!(rested);
        let p = bed.pos[1];
        assert!(
            (p.y - 0.5 * d).abs() < 1e-4 * d,
            "offset {offset}: stopped at y = {} d",
            p.y / d
        );
    }
}

#[test]
fn the_smallest_and_largest_time_steps_stay_stable() {
    // Two rules bound dt from above: one step moves a disk at most d/2
    // (vmax·dt ≤ d/2), and the barrier must not cut gravity (g·dt ≤ vmax).
    // At the paper's α = vmax/(g dt) = 1 both meet at dt = √(d/2g) = 7.07 ms
    // (vmax = 0.707 m/s); the smallest step tried is a tenth of the paper's.
    let d = Scene::default().diameter();
    let g = Scene::default().cd.gravity;
    let largest = (0.5 * d / g).sqrt();
    for (dt, vmax) in [(0.0003, 0.3), (largest, g * largest)] {
        let mut s = cd_scene(30.0, SubstrateKind::Row, 8.0);
        s.disks.count = 30;
        s.cd.dt = dt;
        s.cd.vmax = vmax;
        s.validate().unwrap();
        let mut guard = Guard::new(&s);
        let out = run(&s, &mut guard).unwrap();
        guard.check(&format!("dt = {dt}"), 5e-2, &s, 1);
        // Static, balanced (force to 2e-2 m g), overlap-free, finite.
        assert_cd_end_state(&format!("dt = {dt}"), &out, &s, 2e-2);
    }
    // Beyond either rule the scene is refused with a one-line reason.
    let mut s = Scene::default();
    s.cd.dt = largest * 1.01;
    s.cd.vmax = g * s.cd.dt;
    assert!(s.validate().unwrap_err().to_string().contains("cd.vmax"));
    let mut s = Scene::default();
    s.cd.dt = 0.0031;
    assert!(s.validate().unwrap_err().to_string().contains("cd.dt"));
}

/// Largest displacement (d) of a CA packing at θc = 90° relaxed by CD, with
/// the given solver (and, for Gauss–Seidel, CG steps).
fn ca_relax_at_ninety(solver: SolverKind, krylov: Option<bool>) -> f64 {
    let mut s = Scene::default();
    s.cd.solver = solver;
    s.method = Method::CaRelax;
    s.theta_c_deg = 90.0;
    s.disks.count = 150;
    s.box_.width_d = 16.0;
    s.cd.krylov = krylov;
    run(&s, &mut ()).unwrap().relax.unwrap().max_displacement_d
}

#[test]
fn a_ca_packing_at_ninety_degrees_is_static_under_contact_dynamics() {
    // At θc = 90° nothing can roll or slide and every CA disk rests with a
    // positive normal force, so the CA packing is statically admissible
    // (tests/statics.rs) and relaxing it by CD must move nothing. With the
    // default (Newton) solver it stays, and so it does with Gauss–Seidel and
    // its conjugate-gradient steps (on by default at this θc).
    for solver in [SolverKind::Newton, SolverKind::Nlgs] {
        let moved = ca_relax_at_ninety(solver, None);
        assert!(moved < 1e-2, "{solver:?} moved {moved} d");
    }
}

#[test]
fn gauss_seidel_alone_lets_a_static_ca_packing_at_ninety_degrees_move() {
    // Why the conjugate-gradient steps are on at high θc: Gauss–Seidel
    // alone cannot hold the rigid trees (measured, 150 disks, 16 d, seeds
    // 0–2: ρ 0.394 → 0.436, CD deposition 0.457). Pinned so that a change
    // that makes Gauss–Seidel alone hold them is noticed and the default
    // revisited.
    let moved = ca_relax_at_ninety(SolverKind::Nlgs, Some(false));
    assert!(moved > 0.1, "Gauss–Seidel alone moved only {moved} d");
}
