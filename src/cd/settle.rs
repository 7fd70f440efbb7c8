//! Stepping the solver until the bed (or one disk) is at rest.

use super::Solver;
use super::diagnostics::CdStats;
use crate::observe::{Interrupted, Observer};
use crate::world::bed::Bed;

/// Whether every deposited disk is slower than `rest_speed`.
pub fn at_rest(max_speed: f64, rest_speed: f64) -> bool {
    max_speed < rest_speed
}

/// Consecutive steps below the rest speed that make a bed static: a disk
/// just starting to roll from a marginal balance accelerates slowly.
pub const REST_STEPS: u32 = 10;

/// Steps until the bed is at rest (every disk slower than `rest_speed` for
/// [`REST_STEPS`] steps) or `cap_s` of simulated time has passed. Returns
/// whether it came to rest.
pub fn settle<O: Observer>(
    solver: &mut Solver,
    bed: &mut Bed,
    stats: &mut CdStats,
    rest_speed: f64,
    cap_s: f64,
    obs: &mut O,
) -> Result<bool, Interrupted> {
    settle_until(solver, bed, stats, None, rest_speed, cap_s, obs)
}

/// Like [`settle`], but with `watch = Some(i)` only body `i` must be at rest.
pub fn settle_until<O: Observer>(
    solver: &mut Solver,
    bed: &mut Bed,
    stats: &mut CdStats,
    watch: Option<usize>,
    rest_speed: f64,
    cap_s: f64,
    obs: &mut O,
) -> Result<bool, Interrupted> {
    let t0 = solver.time;
    let mut quiet = 0;
    loop {
        let s = solver.step(bed, obs);
        stats.add(&s, solver.params.dt);
        let speed = match watch {
            None => s.max_speed,
            Some(i) => solver.v[i].length() + bed.radius[i] * solver.omega[i].abs(),
        };
        quiet = if at_rest(speed, rest_speed) {
            quiet + 1
        } else {
            0
        };
        if obs.should_stop() {
            return Err(Interrupted);
        }
        if quiet >= REST_STEPS {
            return Ok(true);
        }
        if solver.time - t0 >= cap_s {
            return Ok(false);
        }
    }
}
