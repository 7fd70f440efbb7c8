//! The CD deposition loop: release a disk, step until the bed is at rest,
//! settle; and the relaxation of a given bed.

use super::Solver;
use super::diagnostics::CdStats;
use crate::bed::Bed;
use crate::observer::{CdContactView, Interrupted, Observer};
use crate::scene::{NextRelease, Scene};
use glam::DVec2;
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

/// CD deposition of the scene's release sequence (paper Fig. 5c).
/// Returns the bed, the run's statistics and the last step's contacts.
pub fn deposit<O: Observer>(
    scene: &Scene,
    obs: &mut O,
) -> anyhow::Result<(Bed, CdStats, Vec<CdContactView>)> {
    let mut bed = Bed::new(scene);
    obs.run_started(scene, &bed);
    let mut solver = Solver::new(scene, &bed);
    let mut release = crate::release::ReleaseSequence::new(scene.seed(), bed.width);
    let mut stats = CdStats::default();
    let r = scene.radius();
    let gap = scene.release.height_d * scene.diameter();
    for k in 0..scene.count() {
        let x = release.next_x();
        let y = crate::ca::landing_height(&bed, x, r)? + gap;
        let at = DVec2::new(x, y);
        obs.disk_released(k, at);
        bed.push(at, r);
        solver.sync_bodies(&bed);
        let watch = match scene.release.next_when {
            NextRelease::BedAtRest => None,
            NextRelease::DiskAtRest => Some(bed.len() - 1),
        };
        let rested = settle_until(
            &mut solver,
            &mut bed,
            &mut stats,
            watch,
            scene.release.rest_speed,
            scene.release.max_wait_s,
            obs,
        )?;
        stats.wait_cap_hits += u64::from(!rested);
        obs.disk_deposited(k, &bed);
    }
    stats.settled = settle(
        &mut solver,
        &mut bed,
        &mut stats,
        scene.release.rest_speed,
        scene.release.settle_cap_s,
        obs,
    )?;
    stats.end_state(&solver, &bed);
    stats.finish();
    let contacts = solver.contact_views(&bed).to_vec();
    Ok((bed, stats, contacts))
}

/// Relaxes a finished bed by CD until static (paper Fig. 5b). Returns the
/// statistics and the last step's contacts.
pub fn relax<O: Observer>(
    scene: &Scene,
    bed: &mut Bed,
    obs: &mut O,
) -> Result<(CdStats, Vec<CdContactView>), Interrupted> {
    let mut solver = Solver::new(scene, bed);
    let mut stats = CdStats::default();
    obs.phase("cd relaxation", bed);
    stats.settled = settle(
        &mut solver,
        bed,
        &mut stats,
        scene.release.rest_speed,
        scene.release.settle_cap_s,
        obs,
    )?;
    stats.end_state(&solver, bed);
    stats.finish();
    let contacts = solver.contact_views(bed).to_vec();
    Ok((stats, contacts))
}
