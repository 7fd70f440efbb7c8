//! Rerun recording: an [`Observer`] that logs a run as timestamped entities
//! so it can be replayed in the Rerun viewer.
//!
//! Timelines: `particle` (index of the disk being deposited), `step` (every CA
//! relaxation step and every CD time step, increasing over the whole run),
//! `sim_time` (simulated seconds, CD) and `sweep` (every Gauss–Seidel sweep,
//! at the `iterations` level). `log_time` is disabled so files are
//! deterministic.
//!
//! Entities (lengths in diameters, y up — the 2D view draws y downward, so
//! y is negated when logged):
//! - `world/box`, `world/substrate`: static;
//! - `world/bed`: every deposited disk as one `Points2D` batch with state
//!   colours (a resting disk shaded by its displacement since deposition),
//!   logged when a disk is deposited and, during CD, whenever some
//!   disk has moved by [`BED_FRAME_MOVE`] d since the last frame;
//! - `world/falling` and `world/falling/path`: the disk being deposited;
//! - `world/ca/pivot`, `log/ca`: the rule of each CA relaxation step;
//! - `world/contacts`: CD contact network (width ∝ normal impulse, colour by
//!   status), when a disk is deposited (every step at `iterations`);
//! - `solver/*`: sweeps, residual (the stopping rule), law residual (the
//!   contact laws' largest violation), kinetic energy, largest speed per CD
//!   step;
//!   `solver/gs_residual` per sweep;
//! - `metrics/*`: ρ, z, a after each deposited disk.

use crate::observe::{CaRule, CdContactView, CdStepView, CdSweepView, ContactStatus, Observer};
use crate::scene::Scene;
use crate::world::bed::{Bed, Other};
use anyhow::Result;
use glam::DVec2;
use rerun::RecordingStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// How much a recording holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Level {
    /// One frame per deposited disk: the bed, the running metrics.
    Particles,
    /// Also every CA relaxation step and every CD time step (falling disk,
    /// rules, moving disks, solver scalars, contact network).
    Steps,
    /// Also every Gauss–Seidel sweep (residual and impulses).
    Iterations,
}

impl Level {
    /// Every level, in order.
    pub const ALL: [Level; 3] = [Level::Particles, Level::Steps, Level::Iterations];

    /// The level's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Level::Particles => "particles",
            Level::Steps => "steps",
            Level::Iterations => "iterations",
        }
    }
}

mod blueprint;
mod observer;

pub use blueprint::{blueprint, compare_blueprint};

const FROZEN: [u8; 3] = [150, 150, 165];
const MOVING: [u8; 3] = [255, 140, 0];
const RELEASED: [u8; 3] = [60, 200, 80];
const RATTLER: [u8; 3] = [220, 50, 50];
const SUBSTRATE: [u8; 3] = [90, 90, 100];
/// A resting disk that has moved a diameter or more since it was deposited
/// (between, blended with `FROZEN` in proportion to the displacement).
const SHIFTED: [u8; 3] = [200, 60, 200];

/// `FROZEN` blended towards `SHIFTED` by the displacement of disk `i` since
/// its deposition, saturating at one diameter `d` (x periodic, width `w`).
fn shifted(at: &[DVec2], i: usize, p: DVec2, d: f64, w: f64) -> [u8; 3] {
    let Some(q) = at.get(i) else {
        return FROZEN;
    };
    let mut dx = p.x - q.x;
    dx -= w * (dx / w).round();
    let t = ((dx * dx + (p.y - q.y).powi(2)).sqrt() / d).min(1.0);
    [0, 1, 2].map(|k| (FROZEN[k] as f64 + t * (SHIFTED[k] as f64 - FROZEN[k] as f64)).round() as u8)
}

/// Counts of what was logged, so tests can compare a file with its run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Logged {
    pub particles: u64,
    pub steps: u64,
    pub sweeps: u64,
    /// Newton iterations (`cd.solver = "newton"`, `iterations` level).
    pub newton_iterations: u64,
    pub bed_frames: u64,
    pub contact_frames: u64,
}

impl Logged {
    /// What the run's report says of its recording, at `level`.
    pub fn info(&self, level: Level) -> crate::observe::RecordingInfo {
        crate::observe::RecordingInfo {
            level: format!("{level:?}").to_lowercase(),
            particles: self.particles,
            steps: self.steps,
            sweeps: self.sweeps,
            newton_iterations: self.newton_iterations,
            bed_frames: self.bed_frames,
        }
    }
}

/// The Rerun observer.
pub struct Recorder {
    rec: RecordingStream,
    level: Level,
    d: f64,
    /// The contact tolerance of the run's metrics (`metric_contact_tol`).
    contact_tol: f64,
    rest_speed: f64,
    step: u64,
    sweep: u64,
    particle: usize,
    path: Vec<[f32; 2]>,
    metrics_every: usize,
    pub logged: Logged,
    stop: Option<Arc<AtomicBool>>,
    error: Option<String>,
    /// Positions at the last bed frame.
    framed: Vec<DVec2>,
    /// A released disk is on its way (CD deposition, not relaxation).
    falling: bool,
    /// Prefix of every entity path (`ca/` in a comparison; empty alone).
    prefix: String,
    /// State colours and contacts of the last CD step.
    colors: Vec<rerun::Color>,
    /// Where each body was when it was deposited (the substrate and a
    /// packing read in: where the run found them).
    deposited_at: Vec<DVec2>,
    contacts: Vec<CdContactView>,
}

/// A bed frame is logged when a disk has moved this far (in d) since the last.
pub const BED_FRAME_MOVE: f64 = 0.05;

/// Disks coloured by state: just released, moving, carrying no load,
/// resting (shaded by how far it moved since it was deposited).
fn state_colors(v: &CdStepView, rest_speed: f64, at: &[DVec2], d: f64) -> Vec<rerun::Color> {
    let bed = v.bed;
    let mut loaded = vec![false; bed.len()];
    for c in v.contacts {
        if c.rn > 0.0 {
            loaded[c.a] = true;
            if let Other::Body(j) = c.b {
                loaded[j] = true;
            }
        }
    }
    (bed.n_fixed..bed.len())
        .map(|i| {
            let s = v.velocities[i].length() + bed.radius[i] * v.omegas[i].abs();
            rgb(if i + 1 == bed.len() && s >= rest_speed {
                RELEASED
            } else if s >= rest_speed {
                MOVING
            } else if !loaded[i] {
                RATTLER
            } else {
                shifted(at, i, bed.pos[i], d, bed.width)
            })
        })
        .collect()
}

impl Recorder {
    pub fn new(rec: RecordingStream, level: Level, scene: &Scene) -> Self {
        let n = scene.count();
        Recorder {
            rec,
            level,
            d: scene.diameter(),
            contact_tol: crate::analysis::metrics::metric_contact_tol(scene),
            rest_speed: scene.release.rest_speed,
            step: 0,
            sweep: 0,
            particle: 0,
            path: Vec::new(),
            // Running metrics cost O(N) each: at most 100 evaluations a run.
            metrics_every: n.div_ceil(100).max(1),
            logged: Logged::default(),
            stop: None,
            error: None,
            framed: Vec::new(),
            falling: false,
            prefix: String::new(),
            colors: Vec::new(),
            deposited_at: Vec::new(),
            contacts: Vec::new(),
        }
    }

    /// Logs every entity under `prefix` (e.g. `cd/` for `cd/world/bed`), so
    /// several runs share one recording as sibling trees.
    pub fn with_prefix(mut self, prefix: &str) -> Self {
        self.prefix = prefix.to_string();
        self
    }

    /// The entity path `path` under this recorder's prefix.
    fn entity<'a>(&self, path: &'a str) -> std::borrow::Cow<'a, str> {
        if self.prefix.is_empty() {
            path.into()
        } else {
            format!("{}{path}", self.prefix).into()
        }
    }

    fn log<A: ?Sized + rerun::AsComponents>(
        &self,
        path: &str,
        a: &A,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec.log(self.entity(path).as_ref(), a)
    }

    fn log_static<A: ?Sized + rerun::AsComponents>(
        &self,
        path: &str,
        a: &A,
    ) -> rerun::RecordingStreamResult<()> {
        self.rec.log_static(self.entity(path).as_ref(), a)
    }

    /// Stops the run at the next disk or step when `flag` is set (Ctrl-C).
    pub fn with_stop_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// The first logging error, if any (logging never aborts a run).
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Flushes everything to the sink (the file footer is written on drop).
    pub fn finish(self) -> Result<Logged> {
        self.rec
            .flush_blocking()
            .map_err(|e| anyhow::anyhow!("flushing the recording: {e}"))?;
        Ok(self.logged.clone())
    }

    fn p(&self, v: DVec2) -> [f32; 2] {
        [(v.x / self.d) as f32, (-v.y / self.d) as f32]
    }

    fn check(&mut self, r: rerun::RecordingStreamResult<()>) {
        if let Err(e) = r
            && self.error.is_none()
        {
            self.error = Some(e.to_string());
        }
    }

    fn log_bed(&mut self, bed: &Bed, colors: Option<Vec<rerun::Color>>) {
        let pos: Vec<[f32; 2]> = (bed.n_fixed..bed.len())
            .map(|i| self.p(bed.pos[i]))
            .collect();
        let n = pos.len();
        let colors = colors
            .unwrap_or_else(|| vec![rerun::Color::from_rgb(FROZEN[0], FROZEN[1], FROZEN[2]); n]);
        let radius = (bed.max_radius / self.d) as f32;
        let r = self.log(
            "world/bed",
            &rerun::Points2D::new(pos)
                .with_radii([radius])
                .with_colors(colors),
        );
        self.check(r);
        self.logged.bed_frames += 1;
        self.framed.clear();
        self.framed.extend_from_slice(&bed.pos);
    }

    /// The contact network: a segment between centres per loaded contact,
    /// width by normal impulse, colour by status.
    fn log_contacts(&mut self, bed: &Bed, contacts: &[CdContactView]) {
        let scale = contacts
            .iter()
            .map(|c| c.rn)
            .fold(0.0, f64::max)
            .max(1e-300);
        let mut strips = Vec::new();
        let mut radii = Vec::new();
        let mut colors = Vec::new();
        for c in contacts.iter().filter(|c| c.rn > 0.0) {
            let pa = bed.pos[c.a];
            let pb = match c.b {
                Other::Body(j) => pa - c.normal * (bed.radius[c.a] + bed.radius[j]),
                Other::Floor => DVec2::new(pa.x, 0.0),
            };
            strips.push(vec![self.p(pa), self.p(pb)]);
            radii.push((0.02 + 0.12 * c.rn / scale) as f32);
            colors.push(rgb(match c.status {
                ContactStatus::Stick => [40, 110, 220],
                ContactStatus::Rolling => [230, 60, 60],
                ContactStatus::Sliding => [200, 60, 200],
                ContactStatus::Open => [120, 120, 120],
            }));
        }
        let r = self.log(
            "world/contacts",
            &rerun::LineStrips2D::new(strips)
                .with_radii(radii)
                .with_colors(colors)
                .with_draw_order(40.0),
        );
        self.check(r);
        self.logged.contact_frames += 1;
    }

    /// The disk being deposited, at `p` (logged coordinates).
    fn log_falling(&mut self, p: [f32; 2], color: [u8; 3]) {
        let r = self.log(
            "world/falling",
            &rerun::Points2D::new([p])
                .with_radii([0.5f32])
                .with_colors([rgb(color)]),
        );
        self.check(r);
    }

    fn time_step(&mut self) {
        self.step += 1;
        self.logged.steps += 1;
        self.rec.set_time_sequence("step", self.step as i64);
    }
}

fn rgb(c: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(c[0], c[1], c[2])
}
