//! Contact-dynamics runs as a whole: every run ends static, balanced, without
//! overlap or NaN; no energy is created; the paper's comparisons with CA.

mod common;
use common::assert_cd_end_state;
use glam::DVec2;
use granrec::cd::{CdStats, Solver, SolverKind, settle};
use granrec::deposition::run;
use granrec::observe::{CdStepView, Observer};
use granrec::scene::{Method, Scene, SubstrateKind};

fn assert_final_state(what: &str, out: &granrec::deposition::RunOutput, s: &Scene) {
    assert_cd_end_state(what, out, s, 1e-2);
}

fn small(method: Method, tc: f64, n: i64, seed: i64) -> Scene {
    let mut s = Scene::default();
    s.method = method;
    s.theta_c_deg = tc;
    s.disks.count = n;
    s.box_.width_d = 10.0;
    s.release.seed = seed;
    s
}

#[test]
fn cd_runs_end_static_balanced_and_without_overlap() {
    for (tc, sub) in [
        (0.0, SubstrateKind::Row),
        (20.0, SubstrateKind::Row),
        (45.0, SubstrateKind::Floor),
        (70.0, SubstrateKind::Row),
        (90.0, SubstrateKind::Row),
    ] {
        let mut s = small(Method::Cd, tc, 40, 2);
        s.substrate.kind = sub;
        let out = run(&s, &mut ()).unwrap();
        assert_eq!(out.bed.n_deposited(), 40);
        assert_final_state(&format!("cd θc={tc} {sub:?}"), &out, &s);
    }
    let s = small(Method::CaRelax, 40.0, 80, 3);
    let out = run(&s, &mut ()).unwrap();
    assert_final_state("ca-relax θc=40", &out, &s);
    // The reported displacements against ones measured here, disk by disk,
    // from the CA packing of the same scene (x periodic): a displacement
    // taken from the wrong bed, the wrong disks or after a copy of the
    // relaxed bed would differ.
    let r = out.relax.as_ref().unwrap();
    let mut ca = s.clone();
    ca.method = Method::Ca;
    let before = run(&ca, &mut ()).unwrap().bed;
    let (w, d) = (s.width(), s.diameter());
    let disp: Vec<f64> = (before.n_fixed..before.len())
        .map(|i| {
            let (a, b) = (before.pos[i], out.bed.pos[i]);
            let dx = (b.x - a.x) - w * ((b.x - a.x) / w).round();
            dx.hypot(b.y - a.y) / d
        })
        .collect();
    let n = disp.len() as f64;
    let mean = disp.iter().sum::<f64>() / n;
    let max = disp.iter().cloned().fold(0.0, f64::max);
    let moved = disp.iter().filter(|&&x| x > 0.01).count() as f64 / n;
    eprintln!("ca-relax θc=40: mean {mean:.4} d, max {max:.4} d, moved {moved:.3}");
    assert!(
        (r.mean_displacement_d - mean).abs() < 1e-12,
        "{r:?}, mean {mean}"
    );
    assert!(
        (r.max_displacement_d - max).abs() < 1e-12,
        "{r:?}, max {max}"
    );
    assert_eq!(r.moved_fraction, moved, "{r:?}");
    // CD relaxes a CA packing at 40° (paper, Fig. 5b): some disks move.
    assert!(moved > 0.0 && max > 0.01, "nothing moved: {r:?}");
}

/// Records the height and vertical velocity of one disk, the total energy,
/// the work the normal impulses did pushing overlaps apart, and the largest
/// overlap of each step.
struct Trace {
    body: usize,
    y: Vec<f64>,
    vy: Vec<f64>,
    energy: Vec<f64>,
    push_work: Vec<f64>,
    lift: Vec<f64>,
    power_bound: Vec<f64>,
    overlap: Vec<f64>,
    tol_v: f64,
    tol: f64,
    g: f64,
    m: f64,
    dt: f64,
}

impl Observer for Trace {
    fn wants_cd_contacts(&self) -> bool {
        true
    }
    fn cd_step(&mut self, v: &CdStepView) {
        self.y.push(v.bed.pos[self.body].y);
        self.vy.push(v.velocities[self.body].y);
        let pe: f64 = (v.bed.n_fixed..v.bed.len())
            .map(|i| self.m * self.g * v.bed.pos[i].y)
            .sum();
        self.energy.push(pe + v.kinetic_energy);
        self.lift.push(v.projection_lift);
        // Power of the contact impulses on the step's final velocities,
        // Σ Rn·un + Rt·ut + M·ωr. For implicit Euler, ΔE = Σ R·U − ½|Δv|²_M
        // (minus what the velocity barrier removes): the energy can rise by
        // no more than this. Converged laws make every term but Rn·un zero or
        // negative, and Rn·un > 0 only where the gap term opens an overlap.
        let bed = v.bed;
        self.push_work.push(
            v.contacts
                .iter()
                .map(|c| {
                    let a = c.a;
                    let (vb, wb, rb) = match c.b {
                        granrec::world::bed::Other::Body(j) => {
                            (v.velocities[j], v.omegas[j], bed.radius[j])
                        }
                        granrec::world::bed::Other::Floor => (DVec2::ZERO, 0.0, 0.0),
                    };
                    let t = DVec2::new(c.normal.y, -c.normal.x);
                    let dv = v.velocities[a] - vb;
                    let un = dv.dot(c.normal);
                    let ut = dv.dot(t) + bed.radius[a] * v.omegas[a] + rb * wb;
                    let wr = v.omegas[a] - wb;
                    c.rn * un + c.rt * ut + c.m * wr
                })
                .sum(),
        );
        self.overlap
            .push(v.contacts.iter().map(|c| -c.gap).fold(0.0, f64::max));
        // What the power may be: the push-out of overlaps, Rn·(−g)/dt, plus
        // the work of the law violations the step leaves, |R|·res·g·dt, with
        // res the law residual the solver reports for the step, and at least
        // ten times the tolerance (the slow Gauss–Seidel tail).
        let r = bed.max_radius;
        let res_v = (10.0 * self.tol_v).max(v.law_residual * self.tol_v / self.tol);
        self.power_bound.push(
            v.contacts
                .iter()
                .map(|c| {
                    c.rn * (-c.gap).max(0.0) / self.dt
                        + res_v * (c.rn.abs() + c.rt.abs() + c.m.abs() / r)
                })
                .sum(),
        );
    }
}

fn trace_for(s: &Scene, body: usize) -> Trace {
    let m = s.disks.density * std::f64::consts::PI * s.radius().powi(2);
    Trace {
        body,
        y: vec![],
        vy: vec![],
        energy: vec![],
        push_work: vec![],
        lift: vec![],
        power_bound: vec![],
        overlap: vec![],
        tol_v: s.cd.tolerance * s.cd.gravity * s.cd.dt,
        tol: s.cd.tolerance,
        g: s.cd.gravity,
        m,
        dt: s.cd.dt,
    }
}

#[test]
fn a_dropped_disk_does_not_bounce() {
    // Zero restitution: once the disk touches the floor (or a fixed disk) its
    // vertical velocity is never positive beyond the solver tolerance
    // (tol·g·dt = 3e-6 m/s, against an impact at vmax = 0.3 m/s) and it never
    // rises.
    for on_disk in [false, true] {
        let mut s = small(Method::Cd, 90.0, 1, 0);
        s.substrate.kind = SubstrateKind::Floor;
        let (d, r) = (s.diameter(), s.radius());
        let support: &[(f64, f64)] = if on_disk { &[(5.0, 2.0)] } else { &[] };
        let mut bed = common::bed_with(&s, support, &[]);
        let rest_y = if on_disk { 3.0 * d } else { r };
        bed.push(DVec2::new(5.0 * d, rest_y + 3.0 * d), r);
        let body = bed.len() - 1;
        let mut solver = Solver::new(&s, &bed);
        let mut stats = CdStats::default();
        let mut t = trace_for(&s, body);
        settle(&mut solver, &mut bed, &mut stats, -1.0, 0.6, &mut t).unwrap();
        let hit =
            t.y.iter()
                .position(|&y| y <= rest_y + 1e-6 * d)
                .expect("the disk lands");
        for k in hit..t.y.len() {
            assert!(t.vy[k] <= t.tol_v, "bounced: vy = {} at step {k}", t.vy[k]);
            assert!(t.y[k] <= rest_y + 1e-6 * d, "rose to {} d", t.y[k] / d);
        }
        assert!((t.y.last().unwrap() - rest_y).abs() < 1e-4 * d);
    }
}

#[test]
fn settling_never_creates_energy() {
    // A CA packing relaxed by CD (θc = 30°): with zero restitution, rolling
    // friction and no sliding every contact law dissipates. Energy balance of
    // the scheme: between two steps the energy rises by at most the power of
    // the contact impulses on the new velocities plus the potential energy
    // the gap projection adds (plus rounding), and that
    // power is small: only overlaps left by an unconverged step are pushed
    // apart (positive Rn·un), everything else dissipates.
    for seed in [5, 6] {
        let s = small(Method::CaRelax, 30.0, 80, seed);
        let (mut bed, _) = granrec::deposition::deposit_ca(&s, &mut ()).unwrap();
        let before = bed.pos.clone();
        let mut solver = Solver::new(&s, &bed);
        let mut stats = CdStats::default();
        let mut t = trace_for(&s, bed.len() - 1);
        settle(
            &mut solver,
            &mut bed,
            &mut stats,
            s.release.rest_speed,
            5.0,
            &mut t,
        )
        .unwrap();
        let round = 1e-12 * t.energy[0].abs();

        for k in 1..t.energy.len() {
            let rise = t.energy[k] - t.energy[k - 1];
            assert!(
                rise <= t.push_work[k] + t.lift[k] + round,
                "seed {seed} step {k}: energy rose by {rise:e} J, contact power {:e} J, projection {:e} J",
                t.push_work[k],
                t.lift[k]
            );
            // And the contact power is no more than the push-out of overlaps
            // and the tolerance-level residual of the laws.
            assert!(
                t.push_work[k] <= t.power_bound[k] + round,
                "seed {seed} step {k}: contact power {:e} J above {:e}",
                t.push_work[k],
                t.power_bound[k]
            );
        }
        let worst = t.overlap.iter().cloned().fold(0.0, f64::max) / s.diameter();
        assert!(worst < 1e-2, "seed {seed}: overlap reached {worst} d");
        // Overall: no energy gained, and some lost wherever the packing
        // rearranged (a CA packing the rolling law holds stays exactly at
        // rest under the exact step solver: seed 6 does, in 10 steps).
        let (e0, e1) = (t.energy[0], *t.energy.last().unwrap());
        assert!(
            e1 <= e0 + round,
            "seed {seed}: relaxation gained {:e} J",
            e1 - e0
        );
        let moved = before
            .iter()
            .zip(&bed.pos)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max);
        assert!(
            moved < 1e-6 * s.diameter() || e1 < e0 - round,
            "seed {seed}: the packing moved {} d and lost {:e} J",
            moved / s.diameter(),
            e0 - e1
        );
    }
}

#[test]
fn cd_is_denser_than_ca_with_the_largest_gap_at_intermediate_angles() {
    // Paper §III A, Fig. 6: ρ(CD) > ρ(CA) for θc = 30°–70°, the largest gap
    // near 50° (0.45 → 0.60), small below 20° and above 80°; CA relaxed by
    // CD lies between up to 70° (at 85° see below).
    // Beds of 150 disks 16 d wide, the same three release sequences for all
    // methods (paired), so the comparison is not drowned in seed noise.
    let angles = [10.0, 30.0, 50.0, 70.0, 85.0];
    let mut rows = Vec::new();
    // At 85°, per seed: (statically admissible CA packing, largest
    // displacement of its relaxation in d).
    let mut at_85 = Vec::new();
    for &tc in &angles {
        let (mut ca, mut rx, mut cd) = (0.0, 0.0, 0.0);
        for seed in 0..3 {
            for method in [Method::Ca, Method::CaRelax, Method::Cd] {
                let mut s = small(method, tc, 150, seed);
                s.box_.width_d = 16.0;
                let out = run(&s, &mut ()).unwrap();
                if method != Method::Ca {
                    assert_final_state(&format!("{method:?} θc={tc} seed {seed}"), &out, &s);
                }
                if method == Method::CaRelax && tc == 85.0 {
                    let (bed, _) = granrec::deposition::deposit_ca(&s, &mut ()).unwrap();
                    let law = granrec::cd::CdParams::from_scene(&s).law;
                    let verdict =
                        granrec::analysis::statics::check(&bed, &law, 1e-9 * s.diameter());
                    at_85.push((
                        verdict.unwrap() == granrec::analysis::statics::Statics::Admissible,
                        out.relax.unwrap().max_displacement_d,
                    ));
                }
                let rho = out.metrics.rho.unwrap() / 3.0;
                match method {
                    Method::Ca => ca += rho,
                    Method::CaRelax => rx += rho,
                    Method::Cd => cd += rho,
                }
            }
        }
        rows.push((tc, ca, rx, cd));
    }
    let gap = |i: usize| rows[i].3 - rows[i].1;
    let table = format!("(θc, ρ CA, ρ CA-relax, ρ CD): {rows:?}");
    for i in 1..=3 {
        assert!(
            gap(i) > 0.02,
            "CD must be denser at θc = {}°: {table}",
            angles[i]
        );
    }
    assert!(gap(0) < 0.03, "small gap at 10°: {table}");
    let (imax, _) = (0..angles.len())
        .map(|i| (i, gap(i)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(
        (2..=3).contains(&imax),
        "largest gap at 50°–70°, found at {}°: {table}",
        angles[imax]
    );
    assert!(
        gap(2) > 0.08,
        "the gap at 50° is the paper's large one (0.15): {table}"
    );
    assert!(
        gap(4).abs() < 0.02,
        "small gap above 80° (paper: negligible): {table}"
    );
    for &(tc, ca, rx, cd) in &rows[..4] {
        assert!(
            rx >= ca - 0.005 && rx <= cd + 0.01,
            "CA-relax between CA and CD at {tc}°: {table}"
        );
    }
    // At 85° CD deposition stays at CA, toppling each unstable branch as it
    // forms, but a finished CA packing is often statically inadmissible
    // under the rolling law (the statics LP: 1 of these 3 is admissible)
    // and must rearrange when relaxed, while an admissible one must stay:
    // the exact step solver moves exactly the inadmissible ones, and they
    // compact. (Gauss–Seidel, unconverged in most of those steps, moved
    // 93 % of the disks of every inadmissible packing and compacted them by
    // +0.019 on average.)
    for (seed, &(admissible, moved)) in at_85.iter().enumerate() {
        assert!(
            admissible == (moved < 1e-3),
            "seed {seed} at 85°: admissible {admissible}, the relaxation moved {moved} d"
        );
    }
    assert!(at_85.iter().any(|a| !a.0), "no inadmissible packing at 85°");
    let (_, ca, rx, _) = rows[4];
    assert!(
        rx > ca + 0.002,
        "CA-relax at 85° compacts the inadmissible packings: {table}"
    );
}

#[test]
fn cd_is_deterministic() {
    let s = small(Method::Cd, 35.0, 20, 4);
    let a = run(&s, &mut ()).unwrap();
    let b = run(&s, &mut ()).unwrap();
    assert!(
        a.bed
            .pos
            .iter()
            .zip(&b.bed.pos)
            .all(|(p, q)| p.x.to_bits() == q.x.to_bits() && p.y.to_bits() == q.y.to_bits())
    );
    assert_eq!(a.metrics, b.metrics);
    assert_eq!(a.cd.unwrap().sweeps, b.cd.unwrap().sweeps);
}

/// Records the worst Coulomb and rolling-bound excess of any contact after
/// any step, relative to the bound (`worst`) and as an impulse in units of
/// one disk's `m g dt` (`worst_abs`, the rolling excess divided by `r`).
#[derive(Default)]
struct ConeWatch {
    mu_s: f64,
    mu_r_r: f64,
    r: f64,
    mg_dt: f64,
    worst: f64,
    worst_abs: f64,
    steps: u64,
}

impl Observer for ConeWatch {
    fn cd_step(&mut self, v: &CdStepView) {
        self.steps += 1;
        for c in v.contacts {
            let tol = 1e-9 * c.rn.abs().max(1e-30);
            assert!(c.rn >= -tol, "negative normal impulse {}", c.rn);
            let t = (c.rt.abs() - self.mu_s * c.rn) / c.rn.max(1e-30);
            let m = (c.m.abs() - self.mu_r_r * c.rn) / c.rn.max(1e-30);
            if c.rn > 0.0 {
                self.worst = self.worst.max(t).max(m);
                let t_abs = c.rt.abs() - self.mu_s * c.rn;
                let m_abs = (c.m.abs() - self.mu_r_r * c.rn) / self.r;
                self.worst_abs = self.worst_abs.max(t_abs.max(m_abs) / self.mg_dt);
            }
        }
    }
    fn wants_cd_contacts(&self) -> bool {
        true
    }
}

#[test]
fn impulses_stay_in_the_coulomb_and_rolling_cones_with_either_solver() {
    // With finite sliding friction, every impulse after every step lies in
    // its admissible cone: with Gauss–Seidel and the CG steps on (θc = 80°:
    // their default) the CG step is cut at the first bound, tangential ones
    // included, so to rounding; the Newton solver holds each bound as a law
    // of its status, met to its law tolerance: an excess ΔR on a contact
    // would change a velocity by at least ΔR/m, a law residual of
    // ΔR/(m g dt) in g·dt, so a solved step has ΔR ≤ law_tolerance·m g dt.
    for solver in [SolverKind::Nlgs, SolverKind::Newton] {
        let mut s = small(Method::Cd, 80.0, 60, 3);
        s.effects.sliding_friction = Some(0.3);
        s.cd.solver = solver;
        let mass = s.disks.density * std::f64::consts::PI * s.radius().powi(2);
        let mut w = ConeWatch {
            mu_s: 0.3,
            mu_r_r: 80f64.to_radians().tan() * s.radius(),
            r: s.radius(),
            mg_dt: mass * s.cd.gravity * s.cd.dt,
            ..Default::default()
        };
        let out = run(&s, &mut w).unwrap();
        let cd = out.cd.as_ref().unwrap();
        assert!(w.steps > 100);
        if solver == SolverKind::Nlgs {
            assert!(granrec::cd::CdParams::from_scene(&s).krylov);
            assert!(cd.cg_solves > 0, "no CG step was taken");
            assert!(
                w.worst < 1e-9,
                "Gauss–Seidel: a bound was exceeded by {:.3e} of itself",
                w.worst
            );
        } else {
            assert_eq!(cd.unconverged_steps, 0);
            assert!(
                w.worst_abs <= s.cd.law_tolerance,
                "Newton: a bound was exceeded by {:.3e} m g dt",
                w.worst_abs
            );
        }
    }
}
