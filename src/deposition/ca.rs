//! The CA deposition loop: release a disk, let it relax by the CA rules
//! until it freezes, release the next (paper Fig. 5a).

use crate::ca::{self, CaParams};
use crate::observe::{Interrupted, Observer};
use crate::scene::Scene;
use crate::world::bed::Bed;
use crate::world::release::{ReleaseSequence, TieBreak};
use anyhow::Result;
use serde::Serialize;

/// Statistics of a CA deposition.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CaStats {
    /// Relaxation steps over the run (rule evaluations, including the final freeze).
    pub steps: u64,
}

/// Deposits the scene's disks by the CA model.
pub fn deposit_ca<O: Observer>(scene: &Scene, obs: &mut O) -> Result<(Bed, CaStats)> {
    let mut bed = Bed::new(scene);
    obs.run_started(scene, &bed);
    let params = CaParams::from_scene(scene);
    let mut release = ReleaseSequence::new(scene.seed(), bed.width);
    let mut tie = TieBreak::new(scene.seed());
    let mut stats = CaStats::default();
    let r = scene.radius();
    for k in 0..scene.count() {
        let x = release.next_x();
        let (_, s) = ca::deposit(&mut bed, k, x, r, &params, &mut tie, obs)?;
        stats.steps += s.steps as u64;
        if obs.should_stop() {
            return Err(Interrupted.into());
        }
    }
    Ok((bed, stats))
}
