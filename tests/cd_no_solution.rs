//! A step of the paper's contact laws that has no solution, built by hand.
//!
//! One free disk A touches a fixed disk F on its lower right (contact 1,
//! normal at 60° from the vertical) and falls towards a fixed disk G right
//! under it, across a gap of 0.01 d (contact 2); it spins at 40 rad/s. With
//! no sliding (`μs = ∞`, the paper's law), contact 1 can only roll or
//! stick: rolling carries A into G faster than the gap allows, and stopping
//! the spin needs a torque beyond the rolling bound, while G (frictionless in
//! the step it closes, as every contact closing onto two held bodies is:
//! docs/physics.md, "When friction acts on a closing contact") pushes A
//! along its normal only. Every status of the two contacts is tried below
//! with exact linear algebra, independently of both solvers: none satisfies
//! the laws — not even with the no-slip cone closed (a friction impulse
//! allowed at zero normal impulse). With Coulomb sliding at finite `μs`
//! there is a solution, and in it contact 1 slips; as `μs` grows its normal
//! impulse shrinks like `1/μs` while the slip tends to a speed that is not
//! zero. That limit is what no slip excludes (docs/physics.md, "Why it
//! converges, and where it cannot"). Without the spin the same step has a
//! solution (A rolls on F at its bound into G), so the check is not empty.
//!
//! What the solvers do with it: the Newton solver's rule for a contact that
//! re-closes after its friction was switched on makes contact 1
//! frictionless for the step (counted, `friction_drops`), and solves that
//! law exactly; Gauss–Seidel, without the rule, ends the step unconverged.
//! Neither breaks.

mod common;

use glam::DVec2;
use granrec::cd::{CdStats, Solver, SolverKind, settle};
use granrec::scene::{Method, Scene, SubstrateKind};
use granrec::world::bed::Other;

const SPIN: f64 = 40.0;
const GAP_D: f64 = 0.01;

fn scene(theta_c_deg: f64, mu_s: Option<f64>) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = theta_c_deg;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 32.0;
    s.effects.sliding_friction = mu_s;
    s
}

/// Contact 1's normal (from F to A) and contact 2's (from G to A).
fn normals() -> [DVec2; 2] {
    let a = 60f64.to_radians();
    [DVec2::new(-a.sin(), a.cos()), DVec2::new(0.0, 1.0)]
}

/// A contact of the hand-built step: A on a fixed body.
struct Row {
    n: DVec2,
    target: f64,
    friction: bool,
}

/// The status of one contact: open, or closed with its tangential row stuck
/// (`None`) or sliding at `±μs Rn`, and its rolling row stuck or at
/// `±μr r Rn`.
#[derive(Clone, Copy, Debug)]
enum Status {
    Open,
    Closed { t: Option<f64>, r: Option<f64> },
}

/// Solves `A x = b` (k ≤ 4) by Gaussian elimination with partial pivoting;
/// `None` where the system is singular.
fn gauss(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let k = b.len();
    // Equilibrated: every row, then every column, scaled to a largest
    // entry of 1 (a bound column carries μs, up to 1e5 here), so that a
    // pivot is small only where the system is singular.
    for (row, bi) in a.iter_mut().zip(b.iter_mut()) {
        let m = row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if m == 0.0 {
            return None;
        }
        row.iter_mut().for_each(|v| *v /= m);
        *bi /= m;
    }
    let col_scale: Vec<f64> = (0..k)
        .map(|j| a.iter().fold(0.0f64, |m, row| m.max(row[j].abs())))
        .collect();
    if col_scale.contains(&0.0) {
        return None;
    }
    for row in a.iter_mut() {
        for (v, m) in row.iter_mut().zip(&col_scale) {
            *v /= m;
        }
    }
    for c in 0..k {
        let p = (c..k).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() <= 1e-10 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for i in c + 1..k {
            let f = a[i][c] / a[c][c];
            for j in c..k {
                a[i][j] -= f * a[c][j];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = vec![0.0; k];
    for c in (0..k).rev() {
        let s: f64 = (c + 1..k).map(|j| a[c][j] * x[j]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    Some(x.iter().zip(&col_scale).map(|(x, m)| x / m).collect())
}

/// Every status of the step's contacts whose laws hold (with the no-slip
/// cone closed: a friction impulse is accepted at `Rn = 0`, which can only
/// add solutions), with the velocity `(vx, vy, ω)` each gives and contact
/// 1's slip `ut`.
fn solutions(
    qf: [f64; 3],
    rows: &[Row],
    m: f64,
    r: f64,
    mu_s: f64,
    mu_r: f64,
) -> Vec<(Vec<Status>, [f64; 3], f64)> {
    let inv = [1.0 / m, 1.0 / m, 2.0 / (m * r * r)];
    // Jacobian rows (un, ut, ωr) of a contact of A on a fixed body.
    let jac = |n: DVec2| {
        let t = DVec2::new(n.y, -n.x);
        [[n.x, n.y, 0.0], [t.x, t.y, r], [0.0, 0.0, 1.0]]
    };
    let dot = |h: [f64; 3], q: [f64; 3]| h[0] * q[0] + h[1] * q[1] + h[2] * q[2];
    let mut options: Vec<Vec<Status>> = Vec::new();
    for row in rows {
        let mut o = vec![Status::Open];
        if row.friction {
            let mut ts = vec![None];
            if mu_s.is_finite() {
                ts.extend([Some(mu_s), Some(-mu_s)]);
            }
            for &t in &ts {
                for rr in [None, Some(mu_r * r), Some(-mu_r * r)] {
                    o.push(Status::Closed { t, r: rr });
                }
            }
        } else {
            o.push(Status::Closed {
                t: Some(0.0),
                r: Some(0.0),
            });
        }
        options.push(o);
    }
    let mut found = Vec::new();
    let mut idx = vec![0usize; rows.len()];
    loop {
        let st: Vec<Status> = idx.iter().zip(&options).map(|(&i, o)| o[i]).collect();
        // Unknowns: per closed contact its Rn (carrying its bound rows) and
        // the impulse of each stuck row; one equation per unknown.
        let mut cols: Vec<[f64; 3]> = Vec::new();
        let mut eqs: Vec<([f64; 3], f64)> = Vec::new();
        for (row, s) in rows.iter().zip(&st) {
            if let Status::Closed { t, r: rr } = *s {
                let [hn, ht, hr] = jac(row.n);
                let mut c = hn;
                for k in 0..3 {
                    c[k] += t.unwrap_or(0.0) * ht[k] + rr.unwrap_or(0.0) * hr[k];
                }
                cols.push(c);
                eqs.push((hn, row.target));
                if t.is_none() {
                    cols.push(ht);
                    eqs.push((ht, 0.0));
                }
                if rr.is_none() {
                    cols.push(hr);
                    eqs.push((hr, 0.0));
                }
            }
        }
        let a: Vec<Vec<f64>> = eqs
            .iter()
            .map(|(h, _)| {
                cols.iter()
                    .map(|c| (0..3).map(|k| h[k] * inv[k] * c[k]).sum())
                    .collect()
            })
            .collect();
        let b: Vec<f64> = eqs.iter().map(|(h, u)| u - dot(*h, qf)).collect();
        let x = if cols.is_empty() {
            Some(Vec::new())
        } else {
            gauss(a, b.clone())
        };
        match x {
            None => {
                // Singular: the velocities have fewer freedoms than the
                // equations. The only such set here is contact 1 stuck with
                // contact 2 closed, in which A cannot move, so contact 2 cannot
                // close its gap: inconsistent, no solution in this set.
                assert!(
                    matches!(
                        st[..],
                        [Status::Closed { t: None, r: None }, Status::Closed { .. }]
                    ),
                    "a singular status set the check cannot decide: {st:?}"
                );
            }
            Some(x) => {
                let mut q = qf;
                for (c, xi) in cols.iter().zip(&x) {
                    for k in 0..3 {
                        q[k] += inv[k] * c[k] * xi;
                    }
                }
                let tol = 1e-12;
                let mut ok = true;
                let mut xi = x.iter();
                let mut slip = 0.0;
                for (i, (row, s)) in rows.iter().zip(&st).enumerate() {
                    let [hn, ht, hr] = jac(row.n);
                    let (un, ut, wr) = (dot(hn, q), dot(ht, q), dot(hr, q));
                    if i == 0 {
                        slip = ut;
                    }
                    match *s {
                        Status::Open => ok &= un >= row.target - tol,
                        Status::Closed { t, r: rr } => {
                            let rn = *xi.next().unwrap();
                            ok &= rn >= -tol;
                            let rt = match t {
                                None => *xi.next().unwrap(),
                                Some(c) => c * rn,
                            };
                            let mm = match rr {
                                None => *xi.next().unwrap(),
                                Some(c) => c * rn,
                            };
                            if !row.friction {
                                continue;
                            }
                            match t {
                                None => ok &= !mu_s.is_finite() || rt.abs() <= mu_s * rn + tol,
                                Some(_) => ok &= rt * ut <= tol,
                            }
                            match rr {
                                None => ok &= mm.abs() <= mu_r * r * rn + tol,
                                Some(_) => ok &= mm * wr <= tol,
                            }
                        }
                    }
                }
                if ok {
                    found.push((st.clone(), q, slip));
                }
            }
        }
        // Next status combination.
        let mut k = 0;
        loop {
            if k == idx.len() {
                return found;
            }
            idx[k] += 1;
            if idx[k] < options[k].len() {
                break;
            }
            idx[k] = 0;
            k += 1;
        }
    }
}

/// The step's free velocity and contacts, in the units of the scene.
fn hand_built(s: &Scene) -> ([f64; 3], Vec<Row>) {
    let p = granrec::cd::CdParams::from_scene(s);
    let [n1, n2] = normals();
    let gap = GAP_D * s.diameter();
    // Gravity's increment at rest is g dt = vmax: the barrier leaves it.
    let qf = [0.0, -(p.gravity * p.dt).min(p.vmax), SPIN];
    let rows = vec![
        Row {
            n: n1,
            target: 0.0,
            friction: true,
        },
        Row {
            n: n2,
            target: -gap / p.dt,
            friction: false,
        },
    ];
    (qf, rows)
}

fn mass(s: &Scene) -> f64 {
    let r = s.radius();
    s.disks.density * std::f64::consts::PI * r * r
}

#[test]
fn with_no_sliding_no_status_of_the_step_satisfies_the_laws() {
    for theta_c in [30.0, 45.0, 55.0] {
        let s = scene(theta_c, None);
        let (qf, rows) = hand_built(&s);
        let mu_r = f64::to_radians(theta_c).tan();
        let none = solutions(qf, &rows, mass(&s), s.radius(), f64::INFINITY, mu_r);
        assert!(none.is_empty(), "θc = {theta_c}: {:?}", none);
        // With Coulomb sliding there is a solution, and contact 1 slips in
        // every one; the slip does not vanish as μs grows.
        let mut slips = Vec::new();
        for mu_s in [0.5, 10.0, 1e3, 1e5] {
            let some = solutions(qf, &rows, mass(&s), s.radius(), mu_s, mu_r);
            assert!(!some.is_empty(), "θc = {theta_c}, μs = {mu_s}: none");
            let slip = some.iter().map(|x| x.2.abs()).fold(f64::INFINITY, f64::min);
            assert!(slip > 1e-3, "θc = {theta_c}, μs = {mu_s}: slip {slip} m/s");
            slips.push(slip);
        }
        println!("θc = {theta_c}: slip at contact 1 for μs = 0.5, 10, 1e3, 1e5: {slips:?} m/s");
        // Converged: the last two differ by less than a percent of the
        // slip, which stays a sizeable share of the disk's speed r ω.
        let (a, b) = (slips[2], slips[3]);
        assert!((a - b).abs() < 1e-2 * b, "{slips:?}");
        assert!(b > 0.1 * s.radius() * SPIN, "{slips:?}");
    }
}

/// The hand-built step as a bed: A free at (8, 3) d, F and G fixed.
fn bed_and_solver(s: &Scene) -> (granrec::world::bed::Bed, Solver) {
    let [n1, n2] = normals();
    let a = DVec2::new(8.0, 3.0);
    let f = a - n1;
    let g = a - n2 * (1.0 + GAP_D);
    let bed = common::bed_with(s, &[(f.x, f.y), (g.x, g.y)], &[(a.x, a.y)]);
    let mut solver = Solver::new(s, &bed);
    solver.omega[2] = SPIN;
    (bed, solver)
}

#[test]
fn newton_frees_the_contact_that_cannot_hold_and_gauss_seidel_is_left_unconverged() {
    // The Newton solver's rule for a contact that re-closes after its
    // friction was switched on (with friction it unloads, without it
    // interpenetrates): frictionless for the rest of the step, counted in
    // `friction_drops`. Here contact 1 is that contact, and the step is
    // solved for that law: A slides on F, still loaded, and keeps its spin.
    // Gauss–Seidel has no such rule and ends the step unconverged. Either
    // way the run goes on, finite.
    for solver_kind in [SolverKind::Newton, SolverKind::Nlgs] {
        let mut s = scene(45.0, None);
        s.cd.solver = solver_kind;
        let (mut bed, mut solver) = bed_and_solver(&s);
        let st = solver.step(&mut bed, &mut ());
        assert_eq!(st.contacts, 2, "{solver_kind:?}: the step's contacts");
        let tol = s.cd.law_tolerance;
        match solver_kind {
            SolverKind::Newton => {
                assert!(st.converged && !st.fallback, "{st:?}");
                assert!(st.law_residual <= tol, "{}", st.law_residual);
                assert_eq!(st.friction_drops, 1);
                let views = solver.contact_views(&bed).to_vec();
                let on_f = views.iter().find(|c| c.b == Other::Body(0)).unwrap();
                assert!(on_f.rn > 0.0 && on_f.rt == 0.0 && on_f.m == 0.0, "{on_f:?}");
                let [n1, _] = normals();
                let t = DVec2::new(n1.y, -n1.x);
                let ut = solver.v[2].dot(t) + s.radius() * solver.omega[2];
                assert!(ut.abs() > 0.1 * s.radius() * SPIN, "slip {ut} m/s");
                assert_eq!(solver.omega[2], SPIN, "no torque reached A");
                // The run's statistics count it.
                let (mut bed1, mut solver1) = bed_and_solver(&s);
                let mut one = CdStats::default();
                settle(
                    &mut solver1,
                    &mut bed1,
                    &mut one,
                    -1.0,
                    0.5 * s.cd.dt,
                    &mut (),
                )
                .unwrap();
                assert_eq!(
                    (one.steps, one.friction_drops, one.friction_drop_steps),
                    (1, 1, 1)
                );
            }
            SolverKind::Nlgs => {
                assert!(!st.converged, "{st:?}");
                assert!(st.law_residual > 10.0 * tol, "{}", st.law_residual);
                assert_eq!(st.friction_drops, 0);
            }
        }
        let mut stats = CdStats::default();
        settle(&mut solver, &mut bed, &mut stats, -1.0, 0.5, &mut ()).unwrap();
        assert!(bed.pos.iter().all(|p| p.is_finite()));
        assert!(solver.v.iter().all(|v| v.is_finite()));
        assert!(solver.omega.iter().all(|w| w.is_finite()));
    }
}

#[test]
fn with_sliding_friction_the_same_step_is_solved_and_slips() {
    let s = scene(45.0, Some(0.5));
    let (mut bed, mut solver) = bed_and_solver(&s);
    let st = solver.step(&mut bed, &mut ());
    assert!(st.converged && !st.fallback, "{st:?}");
    assert!(
        st.law_residual <= s.cd.law_tolerance,
        "law residual {}",
        st.law_residual
    );
    // Contact 1 slips: A's contact point moves along F's surface.
    let [n1, _] = normals();
    let t = DVec2::new(n1.y, -n1.x);
    let ut = solver.v[2].dot(t) + s.radius() * solver.omega[2];
    let (qf, rows) = hand_built(&s);
    let mu_r = 45f64.to_radians().tan();
    let want = solutions(qf, &rows, mass(&s), s.radius(), 0.5, mu_r);
    assert!(
        want.iter().any(|x| (x.2 - ut).abs() < 1e-6),
        "slip {ut} m/s, the hand solutions {:?}",
        want.iter().map(|x| x.2).collect::<Vec<_>>()
    );
}
