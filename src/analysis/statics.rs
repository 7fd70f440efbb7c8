//! Static admissibility: does a packing admit contact forces that balance
//! every deposited disk under the model's contact laws? A linear programme,
//! independent of any solver: per contact `Rn ≥ 0`, `|Rt| ≤ μs Rn` (free
//! without sliding), `|M| ≤ μr r Rn` (`M = 0` without rolling friction, free
//! at θc = 90°); per deposited disk, force and torque balance with its
//! weight. Feasible means rest is a solution of contact dynamics for this
//! packing (with a non-associated rolling law and no sliding it need not be
//! the only one); infeasible is a certificate that the packing must move,
//! whatever the solver. This separates rearrangements the model demands
//! from those a solver's error makes (docs/physics.md, "Is a packing
//! static?").
//!
//! The programme is built once and decided by the `clarabel` interior-point
//! method: a solution is admissible, a certificate of primal infeasibility
//! inadmissible. Where it ends undecided, or decides only at its reduced
//! ("almost") tolerances, the `microlp` simplex decides. The interior-point
//! method takes about a second on a 1000-disk packing where the simplex can
//! take minutes, and the simplex fails numerically on some packings whose
//! rows are nearly dependent; where both decide they agree (tests/statics.rs,
//! `examples/statics.rs`).

use crate::cd::law::Law;
use crate::world::bed::{Bed, Other};
use glam::DVec2;

/// Outcome of the static check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Statics {
    /// Some set of contact forces balances every deposited disk.
    Admissible,
    /// No set does: the packing must rearrange under the laws.
    Inadmissible,
}

/// Below this, a component of a contact normal is rounding noise and is set
/// to 0. A contact that is exactly horizontal or vertical, such as the one
/// between two disks in neighbouring pockets of the contiguous row, has the
/// other component of order 1e-16 rather than 0; kept, it spreads one
/// equation's coefficients over 15 decades and the simplex can fail on it
/// (docs/physics.md, "Is a packing static?").
pub const NORMAL_NOISE: f64 = 1e-12;

/// A normal component with its rounding noise removed.
fn snap(x: f64) -> f64 {
    if x.abs() < NORMAL_NOISE { 0.0 } else { x }
}

/// Which method decides the programme.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// The interior-point method, and the simplex where it is undecided or
    /// only almost sure: what [`check`] does.
    Auto,
    /// The `microlp` simplex alone (its numerical failures are errors).
    Simplex,
    /// The `clarabel` interior-point method alone ("almost" verdicts
    /// included; undecided is an error).
    InteriorPoint,
}

/// How the interior-point method ended.
enum Ending {
    /// Solved, or a certificate of infeasibility, at full tolerance.
    Sure(Statics),
    /// The same at the method's reduced tolerances.
    Almost(Statics),
    /// Neither (iteration limit, numerical trouble): why.
    Undecided(String),
}

/// Checks `bed` with contacts of gap below `contact_tol` under `law` (its
/// restitution plays no part). Forces are in units of a disk's weight
/// `m g` for a disk of radius `r_ref = bed.max_radius`.
pub fn check(bed: &Bed, law: &Law, contact_tol: f64) -> anyhow::Result<Statics> {
    check_with(bed, law, contact_tol, Solver::Auto)
}

/// [`check`] by a chosen method.
pub fn check_with(
    bed: &Bed,
    law: &Law,
    contact_tol: f64,
    solver: Solver,
) -> anyhow::Result<Statics> {
    let lp = Programme::of(bed, law, contact_tol);
    let simplex = |lp: &Programme| {
        lp.simplex()
            .map_err(|e| anyhow::anyhow!("static check: the simplex failed: {e}"))
    };
    match solver {
        Solver::Simplex => simplex(&lp),
        Solver::InteriorPoint => match lp.interior_point() {
            Ending::Sure(v) | Ending::Almost(v) => Ok(v),
            Ending::Undecided(why) => {
                anyhow::bail!("static check: the interior-point method ended undecided ({why})")
            }
        },
        Solver::Auto => match lp.interior_point() {
            Ending::Sure(v) => Ok(v),
            Ending::Almost(v) => Ok(lp.simplex().unwrap_or(v)),
            Ending::Undecided(why) => simplex(&lp).map_err(|e| {
                anyhow::anyhow!("{e:#}, after the interior-point method ended undecided ({why})")
            }),
        },
    }
}

/// One linear row: `(variable, coefficient)` pairs and the right-hand side.
type Row = (Vec<(usize, f64)>, f64);

/// The programme in a form either method reads: minimise `Σ cost·x`
/// subject to bounds, equations and `≤` rows.
struct Programme {
    cost: Vec<f64>,
    bounds: Vec<(f64, f64)>,
    eq: Vec<Row>,
    le: Vec<Row>,
}

impl Programme {
    /// A new variable: its index.
    fn var(&mut self, cost: f64, bounds: (f64, f64)) -> usize {
        self.cost.push(cost);
        self.bounds.push(bounds);
        self.cost.len() - 1
    }

    fn of(bed: &Bed, law: &Law, contact_tol: f64) -> Programme {
        let r_ref = bed.max_radius;
        let n = bed.len();
        let mut lp = Programme {
            cost: Vec::new(),
            bounds: Vec::new(),
            eq: Vec::new(),
            le: Vec::new(),
        };
        // Force x, force y and torque rows of every body.
        let mut rows: Vec<[Vec<(usize, f64)>; 3]> = vec![Default::default(); n];
        for c in bed.contacts(contact_tol) {
            let ra = bed.radius[c.a] / r_ref;
            let rb = match c.b {
                Other::Body(j) => bed.radius[j] / r_ref,
                Other::Floor => 0.0,
            };
            let r_roll = if rb > 0.0 {
                2.0 * ra * rb / (ra + rb)
            } else {
                ra
            };
            // Minimising the total normal force keeps the programme bounded.
            let rn = lp.var(1.0, (0.0, f64::INFINITY));
            let free = (f64::NEG_INFINITY, f64::INFINITY);
            let rt = lp.var(0.0, free);
            let m = lp.var(0.0, if law.mu_r > 0.0 { free } else { (0.0, 0.0) });
            let nv = DVec2::new(snap(c.normal.x), snap(c.normal.y));
            let t = DVec2::new(nv.y, -nv.x);
            // The sign convention of `cd::push_impulse`: on a, Rn n + Rt t and
            // torque ra Rt + M; on b the opposite force and torque rb Rt − M.
            let ra_rows = &mut rows[c.a];
            ra_rows[0].extend([(rn, nv.x), (rt, t.x)]);
            ra_rows[1].extend([(rn, nv.y), (rt, t.y)]);
            ra_rows[2].extend([(rt, ra), (m, 1.0)]);
            if let Other::Body(j) = c.b {
                let rb_rows = &mut rows[j];
                rb_rows[0].extend([(rn, -nv.x), (rt, -t.x)]);
                rb_rows[1].extend([(rn, -nv.y), (rt, -t.y)]);
                rb_rows[2].extend([(rt, rb), (m, -1.0)]);
            }
            for s in [1.0, -1.0] {
                if law.mu_s.is_finite() {
                    lp.le.push((vec![(rt, s), (rn, -law.mu_s)], 0.0));
                }
                if law.mu_r > 0.0 && law.mu_r.is_finite() {
                    lp.le.push((vec![(m, s), (rn, -law.mu_r * r_roll)], 0.0));
                }
            }
        }
        for i in bed.n_fixed..n {
            let w = (bed.radius[i] / r_ref).powi(2);
            let [fx, fy, tq] = std::mem::take(&mut rows[i]);
            lp.eq.push((fx, 0.0));
            lp.eq.push((fy, w));
            lp.eq.push((tq, 0.0));
        }
        lp
    }

    /// The simplex's verdict, or its error.
    fn simplex(&self) -> Result<Statics, microlp::Error> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let mut lp = Problem::new(OptimizationDirection::Minimize);
        let vars: Vec<_> = self
            .cost
            .iter()
            .zip(&self.bounds)
            .map(|(&c, &b)| lp.add_var(c, b))
            .collect();
        let terms =
            |row: &[(usize, f64)]| row.iter().map(|&(k, c)| (vars[k], c)).collect::<Vec<_>>();
        for (row, rhs) in &self.eq {
            lp.add_constraint(terms(row), ComparisonOp::Eq, *rhs);
        }
        for (row, rhs) in &self.le {
            lp.add_constraint(terms(row), ComparisonOp::Le, *rhs);
        }
        match lp.solve() {
            Ok(_) => Ok(Statics::Admissible),
            Err(microlp::Error::Infeasible) => Ok(Statics::Inadmissible),
            Err(e) => Err(e),
        }
    }

    /// How the interior-point method ends on the programme.
    fn interior_point(&self) -> Ending {
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
        };
        let n = self.cost.len();
        // Rows `A x + s = b`: the equations (s = 0), then the `≤` rows and
        // the finite bounds (s ≥ 0). A fixed variable is an equation.
        let mut eq: Vec<Row> = self.eq.clone();
        let mut le: Vec<Row> = self.le.clone();
        for (k, &(lo, hi)) in self.bounds.iter().enumerate() {
            if lo == hi {
                eq.push((vec![(k, 1.0)], lo));
                continue;
            }
            if lo.is_finite() {
                le.push((vec![(k, -1.0)], -lo));
            }
            if hi.is_finite() {
                le.push((vec![(k, 1.0)], hi));
            }
        }
        let (n_eq, n_le) = (eq.len(), le.len());
        let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        let mut b = Vec::with_capacity(n_eq + n_le);
        for (i, (row, rhs)) in eq.iter().chain(&le).enumerate() {
            for &(k, c) in row {
                cols[k].push((i, c));
            }
            b.push(*rhs);
        }
        // Rows were visited in order, so each column is sorted by row; and
        // a row names each variable once (a contact's two bodies differ).
        let mut colptr = vec![0];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for col in &cols {
            rowval.extend(col.iter().map(|&(i, _)| i));
            nzval.extend(col.iter().map(|&(_, c)| c));
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(n_eq + n_le, n, colptr, rowval, nzval);
        let p = CscMatrix::zeros((n, n));
        let cones = [
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_le),
        ];
        let settings = match DefaultSettingsBuilder::default().verbose(false).build() {
            Ok(settings) => settings,
            Err(e) => return Ending::Undecided(format!("its settings: {e:?}")),
        };
        let mut solver = match DefaultSolver::new(&p, &self.cost, &a, &b, &cones, settings) {
            Ok(solver) => solver,
            Err(e) => return Ending::Undecided(format!("it rejected the programme: {e:?}")),
        };
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => Ending::Sure(Statics::Admissible),
            SolverStatus::PrimalInfeasible => Ending::Sure(Statics::Inadmissible),
            SolverStatus::AlmostSolved => Ending::Almost(Statics::Admissible),
            SolverStatus::AlmostPrimalInfeasible => Ending::Almost(Statics::Inadmissible),
            other => Ending::Undecided(format!("{other:?}")),
        }
    }
}
