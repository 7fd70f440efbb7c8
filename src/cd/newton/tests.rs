//! Tests of the Newton workspace: the low-rank corrected factor against
//! new factors, and its sparse row and column operators against the matrix.

use super::{Newton, Row, SolveParams};
use crate::cd::{NewtonReport, Snapshot, Solver, StepStats};
use crate::scene::{Method, Scene, SubstrateKind};
use crate::world::bed::Bed;

/// A triangular pile on the floor (rows of 8, 7, 6 disks in contact),
/// and the Newton workspace of its first step, factorized.
fn pile() -> (Solver, Newton) {
    let h = 3f64.sqrt() / 2.0;
    let mut at = Vec::new();
    for (row, n) in [8, 7, 6].into_iter().enumerate() {
        for i in 0..n {
            at.push((1.0 + i as f64 + 0.5 * row as f64, 0.5 + h * row as f64));
        }
    }
    first_step(40.0, &at)
}

/// The first step of disks at `at` (in diameters) on the floor, 12 d wide,
/// at critical angle `theta_c` (degrees), and its Newton workspace,
/// factorized.
fn first_step(theta_c: f64, at: &[(f64, f64)]) -> (Solver, Newton) {
    let mut s = Scene::default();
    s.method = Method::Cd;
    s.theta_c_deg = theta_c;
    s.substrate.kind = SubstrateKind::Floor;
    s.box_.width_d = 12.0;
    let d = s.diameter();
    let mut bed = Bed::new(&s);
    for &(x, y) in at {
        bed.push(glam::DVec2::new(x * d, y * d), s.radius());
    }
    let mut solver = Solver::new(&s, &bed);
    solver.sync_bodies(&bed);
    solver.detect(&bed);
    solver.prepare();
    solver.free_velocities(&bed);
    solver.vf.clone_from(&solver.v);
    solver.wf.clone_from(&solver.omega);
    solver.warm_start();
    solver.targets();
    solver.frictions();
    let mut nw = Newton {
        eps: solver.params.regularization,
        gdt: solver.params.gravity * solver.params.dt,
        ..Default::default()
    };
    nw.setup(&solver, solver.params.impulse_scale);
    nw.map_to_factor();
    (solver, nw)
}

fn rhs(n: usize, seed: u64) -> Vec<f64> {
    (0..n)
        .map(|i| ((i as u64 * 2654435761 + seed * 97) % 1000) as f64 / 500.0 - 1.0)
        .collect()
}

/// `b = A x` for a known `x`: a right-hand side in the range of the
/// system, as Newton's are (a random one has components along the
/// self-stresses, where `A` is only `ε`, and no solver does better than
/// `1e-16 / ε` of it).
fn consistent(nw: &mut Newton, seed: u64) -> Vec<f64> {
    let n = 3 * nw.jac.len();
    let mut b = vec![0.0; n];
    nw.apply(&rhs(n, seed), &mut b);
    b
}

fn residual(nw: &mut Newton, x: &[f64], b: &[f64]) -> f64 {
    let mut ax = vec![0.0; x.len()];
    nw.apply(x, &mut ax);
    ax.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// Moves contact `k` (its normal turned), marks the rows where the system
/// now differs from the factor's (at least 6), and solves a consistent
/// right-hand side (`seed`) by the corrected factor: unrefined to 1e-5 of
/// |b|, refined to `refine_to` of it. Returns `b` and the refined solution.
fn moved_and_corrected(
    nw: &mut Newton,
    sp: &SolveParams,
    k: usize,
    seed: u64,
    refine_to: f64,
) -> (Vec<f64>, Vec<f64>) {
    for side in &mut nw.jac[k] {
        side.1[0][0] *= 1.01;
        side.1[0][1] *= 0.99;
    }
    nw.lr_map();
    assert!(nw.lr_mark(sp.dirty_max));
    assert!(nw.lr.dirty.len() >= 6, "{} dirty rows", nw.lr.dirty.len());
    let b = consistent(nw, seed);
    let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut corrected = b.clone();
    nw.lr_solve(&mut corrected).unwrap();
    let r = residual(nw, &corrected, &b);
    assert!(r <= 1e-5 * bn, "unrefined residual {r}");
    let mut refined = b.clone();
    assert!(nw.lr_refined(&mut refined, refine_to * bn).unwrap());
    let r = residual(nw, &refined, &b);
    assert!(r <= refine_to * bn, "refined residual {r}");
    (b, refined)
}

/// After status changes of every kind and a moved contact, the factor
/// of the first system corrected by the low-rank update solves the new
/// system as a factorization of it does.
#[test]
fn the_corrected_factor_solves_what_a_new_factor_solves() {
    let (_solver, mut nw) = pile();
    let n = 3 * nw.jac.len();
    let sp = SolveParams {
        dirty_max: 1000,
        tol: 1e-13,
    };
    let mut rep = NewtonReport::default();
    let mut x = rhs(n, 1);
    nw.solve(&mut x, &sp, &mut rep).unwrap();
    assert_eq!(rep.factorizations, 1);
    assert!(nw.jac.len() > 30, "{} contacts", nw.jac.len());
    // Status changes: an equation released, one rolling at its bound, a
    // contact opened, and a moved contact (its normal turned).
    let eq: Vec<usize> = (0..nw.rows.len())
        .filter(|&k| nw.rows[k][2] == Row::Eq)
        .collect();
    assert!(eq.len() > 10);
    nw.rows[eq[2]][2] = Row::Bound(0.8);
    nw.rows[eq[5]][1] = Row::Off;
    nw.rows[eq[8]] = [Row::Off; 3];
    // Before refinement: the update itself is the inverse, to the
    // digits the Woodbury formula keeps around a factor of conditioning
    // 1/ε (measured 6e-7 of b for a bound row, 4e-10 for a moved
    // contact).
    let (b, refined) = moved_and_corrected(&mut nw, &sp, eq[10], 2, 1e-12);
    // A new factorization of the changed system gives the same solution.
    let f = rep.factorizations;
    nw.has_factor = false;
    let mut direct = b.clone();
    nw.solve(&mut direct, &sp, &mut rep).unwrap();
    assert_eq!(rep.factorizations, f + 1);
    let xn = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = direct
        .iter()
        .zip(&refined)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff <= 1e-6 * xn, "solutions differ by {diff} (|x| {xn})");
}

/// The sparse rows and columns the correction is built from are those
/// of the operator itself (`Newton::apply` on unit vectors), after
/// status changes of every kind: each entry, and no entry missed.
#[test]
fn sparse_rows_and_columns_are_the_operators() {
    let (_solver, mut nw) = pile();
    let eq: Vec<usize> = (0..nw.rows.len())
        .filter(|&k| nw.rows[k][2] == Row::Eq)
        .collect();
    nw.rows[eq[2]][2] = Row::Bound(0.8);
    nw.rows[eq[3]][1] = Row::Bound(-0.5);
    nw.rows[eq[5]][1] = Row::Off;
    nw.rows[eq[8]] = [Row::Off; 3];
    nw.lr_map();
    let n = 3 * nw.jac.len();
    let mut dense = vec![vec![0.0; n]; n];
    for (c, col) in dense.iter_mut().enumerate() {
        let mut e = vec![0.0; n];
        e[c] = 1.0;
        nw.apply(&e, col);
    }
    // Current row `3k + p` is unified row `cur_u[k] + p`.
    let uni = |i: usize| nw.lr.cur_u[i / 3] + i % 3;
    // `sparse` (unified indices) against `want(r)` for every current `r`.
    let agrees = |sparse: &[(usize, f64)], want: &dyn Fn(usize) -> f64, what: &str| {
        for r in 0..n {
            let got = sparse.iter().find(|e| e.0 == uni(r)).map_or(0.0, |e| e.1);
            let w = want(r);
            assert!(
                (got - w).abs() <= 1e-12 * w.abs().max(1.0),
                "{what}, entry {r}: {got} against {w}"
            );
        }
    };
    let mut checked = 0;
    for c in 0..n {
        let column = nw.lr_column_cur(uni(c));
        agrees(&column, &|r| dense[c][r], &format!("column {c}"));
        assert!(column.iter().all(|e| e.1 != 0.0), "a stored zero");
        checked += dense[c].iter().filter(|&&x| x != 0.0).count();
        agrees(
            &nw.lr_row_cur(uni(c)),
            &|r| dense[r][c],
            &format!("row {c}"),
        );
    }
    assert!(checked > 10 * n / 3, "{checked} nonzero entries");
}

/// With no change, nothing is dirty and a solve is one pass over the
/// factor; past `dirty_max` changed rows the system is factorized anew.
#[test]
fn an_unchanged_system_reuses_the_factor_and_a_changed_one_past_the_cap_refactors() {
    let (_solver, mut nw) = pile();
    let sp = SolveParams {
        dirty_max: 3,
        tol: 1e-13,
    };
    let mut rep = NewtonReport::default();
    let mut x = consistent(&mut nw, 3);
    nw.solve(&mut x, &sp, &mut rep).unwrap();
    let mut y = consistent(&mut nw, 4);
    nw.solve(&mut y, &sp, &mut rep).unwrap();
    assert_eq!((rep.factorizations, nw.lr.dirty.len()), (1, 0));
    for k in 0..4 {
        nw.rows[k] = [Row::Off; 3];
    }
    let b = consistent(&mut nw, 5);
    let mut z = b.clone();
    nw.solve(&mut z, &sp, &mut rep).unwrap();
    assert_eq!(rep.factorizations, 2, "past the cap: a new factor");
    let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(residual(&mut nw, &z, &b) <= 1e-9 * bn);
}

/// A factor made with rows at their bound (the Woodbury correction in the
/// factor's space, `system.rs`) solves the system those rows make: its
/// solution is the dense LU's of the operator itself (`Newton::apply` on
/// unit vectors), on one column and on several at once.
#[test]
fn a_factor_with_bound_rows_solves_the_bound_system() {
    let (_solver, mut nw) = pile();
    let eq: Vec<usize> = (0..nw.rows.len())
        .filter(|&k| nw.rows[k][2] == Row::Eq && nw.rows[k][1] == Row::Eq)
        .collect();
    assert!(eq.len() > 12);
    for (i, &k) in eq.iter().step_by(3).enumerate() {
        let c = if i % 2 == 0 { 0.8 } else { -0.6 };
        nw.rows[k][2 - i % 2] = Row::Bound(c);
    }
    let n = 3 * nw.jac.len();
    let mut dense = faer::Mat::<f64>::zeros(n, n);
    let mut col = vec![0.0; n];
    for c in 0..n {
        let mut e = vec![0.0; n];
        e[c] = 1.0;
        nw.apply(&e, &mut col);
        for r in 0..n {
            dense[(r, c)] = col[r];
        }
    }
    let lu = dense.partial_piv_lu();
    let sp = SolveParams {
        dirty_max: 1000,
        tol: 1e-13,
    };
    let mut rep = NewtonReport::default();
    let b = consistent(&mut nw, 7);
    let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut x = b.clone();
    nw.solve(&mut x, &sp, &mut rep).unwrap();
    assert_eq!(rep.factorizations, 1);
    assert!(nw.bound.len() >= 4, "{} bound rows", nw.bound.len());
    let r = residual(&mut nw, &x, &b);
    assert!(r <= 1e-9 * bn, "residual {r} of |b| {bn}");
    let want = faer::linalg::solvers::Solve::solve(&lu, faer::Mat::from_fn(n, 1, |i, _| b[i]));
    let xn = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let diff = (0..n)
        .map(|i| (x[i] - want[(i, 0)]).abs())
        .fold(0.0, f64::max);
    assert!(
        diff <= 1e-6 * xn,
        "differs from the dense LU by {diff} (|x| {xn})"
    );
    // Three columns at once, each as it is alone.
    let cols: Vec<Vec<f64>> = (8..11).map(|s| consistent(&mut nw, s)).collect();
    let mut z: Vec<f64> = cols.concat();
    nw.precondition_factor_columns(&mut z, 3);
    for (c, b) in cols.iter().enumerate() {
        let mut one = b.clone();
        nw.precondition_factor(&mut one);
        let d = (0..n)
            .map(|i| (z[c * n + i] - one[i]).abs())
            .fold(0.0, f64::max);
        assert!(d <= 1e-12 * xn.max(1.0), "column {c} differs by {d}");
    }
}

/// As `the_corrected_factor_solves_what_a_new_factor_solves`, from a factor
/// made with rows at their bound (whose Woodbury correction the low-rank
/// columns pass through): one of them released, another row put at its
/// bound, an equation opened and a contact moved.
#[test]
fn a_corrected_factor_with_bound_rows_solves_what_a_new_factor_solves() {
    let (_solver, mut nw) = pile();
    let n = 3 * nw.jac.len();
    let sp = SolveParams {
        dirty_max: 1000,
        tol: 1e-13,
    };
    let eq: Vec<usize> = (0..nw.rows.len())
        .filter(|&k| nw.rows[k][2] == Row::Eq && nw.rows[k][1] == Row::Eq)
        .collect();
    assert!(eq.len() > 12);
    nw.rows[eq[1]][2] = Row::Bound(0.8);
    nw.rows[eq[4]][1] = Row::Bound(-0.5);
    nw.rows[eq[7]][2] = Row::Bound(-0.8);
    let mut rep = NewtonReport::default();
    let mut x = consistent(&mut nw, 11);
    nw.solve(&mut x, &sp, &mut rep).unwrap();
    assert_eq!((rep.factorizations, nw.bound.len()), (1, 3));
    nw.rows[eq[1]][2] = Row::Eq;
    nw.rows[eq[9]][2] = Row::Bound(0.8);
    nw.rows[eq[11]] = [Row::Off; 3];
    // Refinement contracts: measured 1.4e-7, 3.1e-8, 5.3e-10, 2.9e-11 of
    // |b| after 0 to 3 corrections (the solver asks 1e-12 of |b| or its
    // linear tolerance, and factorizes anew where refinement stops short).
    let (b, _) = moved_and_corrected(&mut nw, &sp, eq[4], 12, 1e-9);
    let bn = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // A new factor of the changed system solves it as well. (The two
    // solutions are not compared: with rows at the bound the system has
    // directions where `A` is of order `ε`, along which a residual of
    // 1e-9 of |b| leaves the solution free by 1e-9 / ε of it; measured, they
    // differ by 3e-2 of |x|.)
    nw.has_factor = false;
    let mut direct = b.clone();
    nw.solve(&mut direct, &sp, &mut rep).unwrap();
    assert_eq!(rep.factorizations, 2);
    assert_eq!(direct.len(), n);
    let r = residual(&mut nw, &direct, &b);
    assert!(r <= 1e-9 * bn, "new factor: residual {r}");
}

/// The first step of a column of 12 disks on the floor, leaning 2° from
/// the vertical, at θc = 1°: every contact needs a rolling torque the law
/// does not allow, so the column folds, its rolling rows at their bounds.
/// Solved whole by `newton_whole`, releasing one row per solve, with a
/// first round of `first` linear solves and `later` in the rounds after it,
/// no fallback: (converged, Newton iterations, Gauss–Seidel sweeps, law
/// residual in g·dt, velocities).
fn whole_step(first: u32, later: u32) -> (bool, u32, u32, f64, Vec<[f64; 3]>) {
    let lean = 2f64.to_radians();
    let at: Vec<(f64, f64)> = (0..12)
        .map(|i| (6.0 + i as f64 * lean.sin(), 0.5 + i as f64 * lean.cos()))
        .collect();
    let (mut s, _) = first_step(1.0, &at);
    s.params.newton_first_round = first;
    s.params.newton_max_iterations = later;
    s.params.newton_gs_fallback = false;
    // One release per solve from the first: as many solves as rows to move.
    s.params.newton_single_release_after = 0;
    let radius = vec![Scene::default().radius(); s.v.len()];
    let mut warm = Snapshot::default();
    warm.take(0.0, &s.v, &s.omega, &s.contacts);
    let mut out = StepStats::default();
    let (_, _, converged) = s.newton_whole(&radius, &mut (), &mut out, &warm);
    let gdt = s.params.gravity * s.params.dt;
    let v = (0..s.v.len())
        .map(|i| [s.v[i].x, s.v[i].y, s.omega[i]])
        .collect();
    (
        converged,
        out.newton_iterations,
        out.sweeps,
        s.law_residual() / gdt,
        v,
    )
}

/// The first round has a cap of its own (`newton_first_round`): a step
/// whose statuses need `n` linear solves is solved in the first round when
/// it allows `n`, with no Gauss–Seidel round, to the very state a long cap
/// in every round gives; allowed `n − 1`, the first round stops short and
/// a Gauss–Seidel round follows.
#[test]
fn the_first_round_has_a_cap_of_its_own() {
    let (ok, n, sweeps, residual, v) = whole_step(1000, 1000);
    assert!(ok && sweeps == 0, "not solved in one round");
    assert!(residual <= 1e-7, "law residual {residual} g·dt");
    assert!(n >= 8, "{n} solves: not a step that needs a long round");
    let (ok2, n2, sweeps2, _, v2) = whole_step(n, 1);
    assert!(ok2, "not solved with a first round of {n}");
    assert_eq!((n2, sweeps2), (n, 0));
    assert_eq!(v2, v, "another state than the long cap's");
    let (_, n3, sweeps3, _, _) = whole_step(n - 1, 1);
    assert!(
        sweeps3 > 0,
        "no Gauss–Seidel round after a first round cut short"
    );
    assert!(n3 > n - 1, "the rounds after the first had no solve");
}
