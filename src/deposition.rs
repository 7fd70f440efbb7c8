//! The deposition loop: scene → bed → disks released one by one from the
//! source line → the method's solver → metrics. One function per method, all
//! generic over the observer.

use crate::bed::Bed;
use crate::ca::{self, CaParams};
use crate::metrics::{self, Metrics};
use crate::observer::Observer;
use crate::release::{ReleaseSequence, TieBreak};
use crate::scene::{Method, Scene};
use anyhow::Result;
use serde::Serialize;
use std::time::Instant;

/// Statistics of a CA deposition.
#[derive(Clone, Debug, Default, Serialize)]
pub struct CaStats {
    /// Relaxation steps over the run (rule evaluations, including the final freeze).
    pub steps: u64,
}

/// Everything a finished run produced.
pub struct RunOutput {
    pub bed: Bed,
    pub metrics: Metrics,
    /// Solver wall time (s): deposition and relaxation, not metrics or output.
    pub wall_s: f64,
    pub ca: Option<CaStats>,
}

/// Contact tolerance used by the metrics for a method (see docs/physics.md).
pub fn metric_contact_tol(scene: &Scene) -> f64 {
    match scene.method {
        Method::Ca => CaParams::from_scene(scene).contact_tol,
        Method::Cd | Method::CaRelax => 1e-3 * scene.diameter(),
    }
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
    }
    Ok((bed, stats))
}

/// Runs a validated scene with the given observer.
pub fn run<O: Observer>(scene: &Scene, obs: &mut O) -> Result<RunOutput> {
    scene.validate()?;
    let t0 = Instant::now();
    let (bed, ca) = match scene.method {
        Method::Ca => {
            let (bed, s) = deposit_ca(scene, obs)?;
            (bed, Some(s))
        }
        Method::Cd | Method::CaRelax => {
            anyhow::bail!("method {}: contact dynamics is not available in this build yet", scene.method.name())
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    obs.run_finished(&bed);
    let metrics = metrics::measure(&bed, scene.diameter(), metric_contact_tol(scene));
    Ok(RunOutput { bed, metrics, wall_s, ca })
}
