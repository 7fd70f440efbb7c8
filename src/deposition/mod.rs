//! The deposition loop: scene → bed → disks released one by one from the
//! source line → the method's solver → metrics. One function per method, all
//! generic over the observer.

use crate::analysis::metrics::{self, Metrics};
use crate::ca::CaParams;
use crate::observe::{CdContactView, Observer};
use crate::scene::{Method, Scene};
use crate::world::bed::Bed;
use anyhow::Result;
use serde::Serialize;

pub mod ca;
pub mod cd;

pub use ca::{CaStats, deposit_ca};
use std::time::Instant;

/// Everything a finished run produced.
pub struct RunOutput {
    pub bed: Bed,
    pub metrics: Metrics,
    /// Solver wall time (s): deposition and relaxation, not metrics or output.
    pub wall_s: f64,
    pub ca: Option<CaStats>,
    pub cd: Option<crate::cd::CdStats>,
    /// CD and ca-relax: the contacts of the last step, with their impulses.
    pub contacts: Vec<CdContactView>,
    /// ca-relax: the CA packing's metrics before relaxation, and how far the
    /// disks moved.
    pub relax: Option<Relaxation>,
}

/// What CD relaxation did to a CA packing (Fig. 5b).
#[derive(Clone, Debug, Serialize)]
pub struct Relaxation {
    pub before: Metrics,
    /// Mean and largest displacement of a deposited disk, in diameters.
    pub mean_displacement_d: f64,
    pub max_displacement_d: f64,
    /// Fraction of disks that moved more than 0.01 d.
    pub moved_fraction: f64,
}

/// Runs a validated scene with the given observer.
pub fn run<O: Observer>(scene: &Scene, obs: &mut O) -> Result<RunOutput> {
    run_on(scene, None, obs)
}

/// Runs a validated scene; `ca-relax` relaxes the packing `input` (read by
/// `crate::app::packing::read_csv`) instead of depositing one by CA. Only
/// `ca-relax` takes one.
pub fn run_on<O: Observer>(scene: &Scene, input: Option<Bed>, obs: &mut O) -> Result<RunOutput> {
    scene.validate()?;
    anyhow::ensure!(
        input.is_none() || scene.method == Method::CaRelax,
        "a packing is read only to be relaxed: use --method ca-relax with --packing-in"
    );
    let t0 = Instant::now();
    let (bed, ca, cd, contacts, before) = match scene.method {
        Method::Ca => {
            let (bed, s) = deposit_ca(scene, obs)?;
            (bed, Some(s), None, Vec::new(), None)
        }
        Method::Cd => {
            let (bed, s, c) = crate::deposition::cd::deposit(scene, obs)?;
            (bed, None, Some(s), c, None)
        }
        Method::CaRelax => {
            let (mut bed, s) = match input {
                Some(bed) => {
                    obs.run_started(scene, &bed);
                    (bed, None)
                }
                None => {
                    let (bed, s) = deposit_ca(scene, obs)?;
                    (bed, Some(s))
                }
            };
            let before_bed = bed.clone();
            let (cd, c) = crate::deposition::cd::relax(scene, &mut bed, obs)?;
            (bed, s, Some(cd), c, Some(before_bed))
        }
    };
    let wall_s = t0.elapsed().as_secs_f64();
    obs.run_finished(&bed);
    let metrics = metrics::measure(&bed, scene.diameter(), metrics::metric_contact_tol(scene));
    let relax = before.map(|b| {
        let d = scene.diameter();
        let disp: Vec<f64> = (b.n_fixed..b.len())
            .map(|i| b.delta_to(&bed, i) / d)
            .collect();
        let n = disp.len().max(1) as f64;
        Relaxation {
            before: metrics::measure(&b, d, CaParams::from_scene(scene).contact_tol),
            mean_displacement_d: disp.iter().sum::<f64>() / n,
            max_displacement_d: disp.iter().cloned().fold(0.0, f64::max),
            moved_fraction: disp.iter().filter(|&&x| x > 0.01).count() as f64 / n,
        }
    });
    Ok(RunOutput {
        bed,
        metrics,
        wall_s,
        ca,
        cd,
        contacts,
        relax,
    })
}
