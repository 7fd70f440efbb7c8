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

use crate::cd::law::Law;
use crate::world::bed::{Bed, Other};
use glam::DVec2;
use microlp::{ComparisonOp, OptimizationDirection, Problem, Variable};

/// Outcome of the static check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Statics {
    /// Some set of contact forces balances every deposited disk.
    Admissible,
    /// No set does: the packing must rearrange under the laws.
    Inadmissible,
}

/// Checks `bed` with contacts of gap below `contact_tol` under `law` (its
/// restitution plays no part). Forces are in units of a disk's weight
/// `m g` for a disk of radius `r_ref = bed.max_radius`.
pub fn check(bed: &Bed, law: &Law, contact_tol: f64) -> anyhow::Result<Statics> {
    let r_ref = bed.max_radius;
    let n = bed.len();
    let mut lp = Problem::new(OptimizationDirection::Minimize);
    // Force x, force y and torque rows of every body.
    let mut rows: Vec<[Vec<(Variable, f64)>; 3]> = vec![Default::default(); n];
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
        let rn = lp.add_var(1.0, (0.0, f64::INFINITY));
        let free = (f64::NEG_INFINITY, f64::INFINITY);
        let rt = lp.add_var(0.0, free);
        let m = lp.add_var(0.0, if law.mu_r > 0.0 { free } else { (0.0, 0.0) });
        let nv = c.normal;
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
                lp.add_constraint([(rt, s), (rn, -law.mu_s)], ComparisonOp::Le, 0.0);
            }
            if law.mu_r > 0.0 && law.mu_r.is_finite() {
                lp.add_constraint([(m, s), (rn, -law.mu_r * r_roll)], ComparisonOp::Le, 0.0);
            }
        }
    }
    for i in bed.n_fixed..n {
        let w = (bed.radius[i] / r_ref).powi(2);
        let [fx, fy, tq] = std::mem::take(&mut rows[i]);
        lp.add_constraint(fx, ComparisonOp::Eq, 0.0);
        lp.add_constraint(fy, ComparisonOp::Eq, w);
        lp.add_constraint(tq, ComparisonOp::Eq, 0.0);
    }
    match lp.solve() {
        Ok(_) => Ok(Statics::Admissible),
        Err(microlp::Error::Infeasible) => Ok(Statics::Inadmissible),
        Err(e) => anyhow::bail!("static check: the linear programme failed: {e}"),
    }
}
