//! The CD deposition loop: release a disk a gap above where it would land,
//! step until the bed is at rest, release the next; and the relaxation of a
//! given bed (paper Fig. 5b, c).

use crate::cd::{CdStats, Solver, settle, settle_until};
use crate::observe::{CdContactView, Interrupted, Observer};
use crate::scene::{NextRelease, Scene};
use crate::world::bed::Bed;
use crate::world::fall::landing_height;
use crate::world::release::ReleaseSequence;
use glam::DVec2;

/// CD deposition of the scene's release sequence (paper Fig. 5c).
/// Returns the bed, the run's statistics and the last step's contacts.
pub fn deposit<O: Observer>(
    scene: &Scene,
    obs: &mut O,
) -> anyhow::Result<(Bed, CdStats, Vec<CdContactView>)> {
    let mut bed = Bed::new(scene);
    obs.run_started(scene, &bed);
    let mut solver = Solver::new(scene, &bed);
    let mut release = ReleaseSequence::new(scene.seed(), bed.width);
    let mut stats = CdStats::default();
    let r = scene.radius();
    let gap = scene.release.height_d * scene.diameter();
    for k in 0..scene.count() {
        let x = release.next_x();
        let y = landing_height(&bed, x, r)? + gap;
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
