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
use anyhow::{Context, Result};
use glam::DVec2;
use rerun::RecordingStream;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// How much a recording holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum, serde::Serialize)]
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

/// The recording flags, matching `rerun::clap::RerunArgs` (`--save`,
/// `--spawn`, `--connect`, `--stdout`) except that no flag means headless:
/// no stream is created at all.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RecordArgs {
    /// Save the recording to an .rrd file.
    #[arg(long, value_name = "PATH")]
    pub save: Option<PathBuf>,
    /// Start a Rerun viewer (`rerun` on PATH) and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a running viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect: Option<String>,
    /// Write the recording to standard output (pipe it into `rerun -`).
    #[arg(long)]
    pub stdout: bool,
    /// Open the recording following the latest data (the default for
    /// --spawn and --connect) instead of paused at the start.
    #[arg(long)]
    pub follow: bool,
    /// Detail of the recording [default: steps].
    #[arg(long, value_enum, value_name = "LEVEL")]
    pub record: Option<Level>,
}

impl RecordArgs {
    pub fn wanted(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some() || self.stdout
    }

    pub fn level(&self) -> Level {
        self.record.unwrap_or(Level::Steps)
    }

    /// Opens the stream described by the flags, with the granrec blueprint.
    pub fn open(&self, scene: &Scene) -> Result<RecordingStream> {
        let id = format!(
            "granrec-{}-{}-{}",
            scene.method.name(),
            scene.theta_c_deg,
            scene.seed()
        );
        let follow = self.follows();
        self.open_with(id, blueprint(follow))
    }

    /// Whether the viewer should follow the latest data (live viewing, or
    /// `--follow`).
    pub fn follows(&self) -> bool {
        self.follow || self.spawn || self.connect.is_some()
    }

    /// Opens the stream described by the flags with recording id `id` and
    /// layout `bp`.
    pub fn open_with(
        &self,
        id: String,
        bp: rerun::blueprint::Blueprint,
    ) -> Result<RecordingStream> {
        let n = [
            self.save.is_some(),
            self.spawn,
            self.connect.is_some(),
            self.stdout,
        ]
        .iter()
        .filter(|&&b| b)
        .count();
        anyhow::ensure!(n == 1, "choose one of --save, --spawn, --connect, --stdout");
        let b = rerun::RecordingStreamBuilder::new("granrec")
            .recording_id(id)
            .with_blueprint(bp);
        let rec = if let Some(p) = &self.save {
            // Fail now, with a clear message, rather than in the sink's thread.
            std::fs::File::create(p)
                .with_context(|| format!("cannot write recording {}", p.display()))?;
            b.save(p)
                .with_context(|| format!("cannot write recording {}", p.display()))?
        } else if self.spawn {
            b.spawn().context(
                "cannot spawn the Rerun viewer (is `rerun` on PATH? pip install rerun-sdk)",
            )?
        } else if let Some(url) = &self.connect {
            b.connect_grpc_opts(url.clone())
                .with_context(|| format!("cannot connect to {url}"))?
        } else {
            b.stdout().context("cannot record to stdout")?
        };
        rec.set_log_time_enabled(false);
        Ok(rec)
    }
}

/// The layout the recording opens with: the bed beside the time series and
/// the event log, paused at the start of the `particle` timeline (or
/// following the latest data, for live viewing).
pub fn blueprint(follow: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, Horizontal, Spatial2DView, TextLogView, TimePanel, TimeSeriesView, Vertical,
        components::PlayState,
    };
    Blueprint::new(Horizontal::new([
        Spatial2DView::new("bed").with_origin("/world").into(),
        Vertical::new([
            TimeSeriesView::new("metrics")
                .with_origin("/metrics")
                .into(),
            TimeSeriesView::new("solver").with_origin("/solver").into(),
            TextLogView::new("events").with_origin("/log").into(),
        ])
        .into(),
    ]))
    .with_time_panel(
        TimePanel::new()
            .with_timeline("particle")
            .with_play_state(if follow {
                PlayState::Following
            } else {
                PlayState::Paused
            }),
    )
}

/// The layout of a comparison (`granrec compare`): the beds of the methods
/// side by side (`ca/world`, `cd/world`, …) above one plot each of ρ, z and
/// a of every method against the number of disks, and the event logs; on
/// the shared `particle` timeline, so both beds show the same number of
/// disks.
pub fn compare_blueprint(methods: &[&str], follow: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, BlueprintPanel, Horizontal, SelectionPanel, Spatial2DView, TextLogView,
        TimePanel, TimeSeriesView, Vertical,
        components::{PanelState, PlayState},
    };
    let beds = methods.iter().map(|m| {
        Spatial2DView::new(*m)
            .with_origin(format!("/{m}/world"))
            .into()
    });
    let plot = |title: &str, entity: &str| {
        TimeSeriesView::new(title)
            .with_origin("/")
            .with_contents(methods.iter().map(|m| format!("+ /{m}/metrics/{entity}")))
            .into()
    };
    Blueprint::new(Vertical::new([
        Horizontal::new(beds).into(),
        Horizontal::new([
            plot("ρ against disks", "rho"),
            plot("z against disks", "z"),
            plot("a against disks", "anisotropy"),
            TextLogView::new("events")
                .with_origin("/")
                .with_contents(methods.iter().map(|m| format!("+ /{m}/log/**")))
                .into(),
        ])
        .into(),
    ]))
    // The beds and plots get the window; the blueprint, selection and time
    // panels open collapsed (the time panel to its timeline bar).
    .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
    .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
    .with_time_panel(
        TimePanel::new()
            .with_state(PanelState::Collapsed)
            .with_timeline("particle")
            .with_play_state(if follow {
                PlayState::Following
            } else {
                PlayState::Paused
            }),
    )
}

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
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e.to_string());
            }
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

impl Observer for Recorder {
    fn run_started(&mut self, scene: &Scene, bed: &Bed) {
        // A run starts at time zero on every timeline, also after another
        // run in the same stream (`granrec compare`).
        self.rec.reset_time();
        self.deposited_at.clone_from(&bed.pos);
        let w = (bed.width / self.d) as f32;
        let top = -((scene.count() as f64 / scene.box_.width_d) * 1.6 + 4.0) as f32;
        let walls = rerun::LineStrips2D::new([vec![[0.0, top], [0.0, 0.0], [w, 0.0], [w, top]]])
            .with_colors([rgb([80, 80, 90])])
            .with_radii([0.02f32]);
        let r = self.log_static("world/box", &walls);
        self.check(r);
        if bed.n_fixed > 0 {
            let subs: Vec<[f32; 2]> = (0..bed.n_fixed).map(|i| self.p(bed.pos[i])).collect();
            let r = self.log_static(
                "world/substrate",
                &rerun::Points2D::new(subs)
                    .with_radii([(bed.radius[0] / self.d) as f32])
                    .with_colors([rgb(SUBSTRATE)]),
            );
            self.check(r);
        }
        let text = format!(
            "granrec {}: method {}, θc = {}°, {} disks, width {} d, seed {}",
            env!("CARGO_PKG_VERSION"),
            scene.method.name(),
            scene.theta_c_deg,
            scene.count(),
            scene.box_.width_d,
            scene.seed()
        );
        let r = self.log_static("log/scene", &rerun::TextLog::new(text));
        self.check(r);
    }

    fn disk_released(&mut self, particle: usize, at: DVec2) {
        self.particle = particle;
        self.logged.particles += 1;
        self.rec.set_time_sequence("particle", particle as i64);
        self.path.clear();
        self.path.push(self.p(at));
        self.falling = true;
        if self.level >= Level::Steps {
            let r = self.log(
                "log/release",
                &rerun::TextLog::new(format!(
                    "disk {particle} released at x = {:.4} d, y = {:.4} d",
                    at.x / self.d,
                    at.y / self.d
                )),
            );
            self.check(r);
            self.log_falling(self.p(at), RELEASED);
        }
    }

    fn disk_landed(&mut self, _particle: usize, at: DVec2) {
        self.path.push(self.p(at));
    }

    fn ca_step(&mut self, particle: usize, rule: &CaRule, at: DVec2) {
        self.path.push(self.p(at));
        if self.level < Level::Steps {
            return;
        }
        self.time_step();
        let text = match rule {
            CaRule::Stick { on, theta } => format!(
                "disk {particle}: sticks on {on:?} at θ = {:.2}°",
                theta.to_degrees()
            ),
            CaRule::LocalMinimum { left, right } => {
                format!("disk {particle}: local minimum between {left:?} and {right:?}")
            }
            CaRule::Floor => format!("disk {particle}: rests on the floor"),
            CaRule::Rotate {
                pivot,
                from,
                to,
                hit,
            } => format!(
                "disk {particle}: rotates around {pivot} from {:.2}° to {:.2}°, {}",
                from.to_degrees(),
                to.to_degrees(),
                hit.map_or("reaching the horizontal".to_string(), |h| format!(
                    "meeting {h:?}"
                ))
            ),
            CaRule::FallAgain { .. } => {
                format!("disk {particle}: reached the horizontal, falls again")
            }
        };
        let color = if rule.is_freeze() { FROZEN } else { RELEASED };
        let p = self.p(at);
        self.log_falling(p, color);
        let r = self.log(
            "world/falling/path",
            &rerun::LineStrips2D::new([self.path.clone()])
                .with_radii([0.03f32])
                .with_colors([rgb(RELEASED)]),
        );
        self.check(r);
        let r = self.log(
            "log/ca",
            &rerun::TextLog::new(text).with_level(rule.label()),
        );
        self.check(r);
    }

    fn disk_deposited(&mut self, particle: usize, bed: &Bed) {
        self.falling = false;
        for i in self.deposited_at.len()..bed.len() {
            self.deposited_at.push(bed.pos[i]);
        }
        self.rec.set_time_sequence("particle", particle as i64);
        if self.level >= Level::Steps {
            // The disk now belongs to the bed: no falling disk until the next.
            let r = self.log("world/falling", &rerun::Clear::recursive());
            self.check(r);
        }
        let colors = (self.colors.len() == bed.n_deposited()).then(|| self.colors.clone());
        self.log_bed(bed, colors);
        if !self.contacts.is_empty() {
            let contacts = std::mem::take(&mut self.contacts);
            self.log_contacts(bed, &contacts);
            self.contacts = contacts;
        }
        if particle % self.metrics_every == 0 {
            let m = crate::analysis::metrics::measure(bed, self.d, 1e-3 * self.d);
            if let Some(rho) = m.rho {
                let r = self.log("metrics/rho", &rerun::Scalars::new([rho]));
                self.check(r);
            }
            let r = self.log("metrics/z", &rerun::Scalars::new([m.z]));
            self.check(r);
            let r = self.log("metrics/anisotropy", &rerun::Scalars::new([m.anisotropy]));
            self.check(r);
        }
    }

    fn wants_cd_contacts(&self) -> bool {
        true
    }

    fn cd_step(&mut self, v: &CdStepView) {
        let bed = v.bed;
        // Keep the state of this step: the frame logged when the disk is
        // deposited shows it.
        self.colors = state_colors(v, self.rest_speed, &self.deposited_at, self.d);
        self.contacts.clear();
        self.contacts.extend_from_slice(v.contacts);
        if self.level < Level::Steps {
            return;
        }
        self.time_step();
        self.rec.set_duration_secs("sim_time", v.sim_time);
        for (name, x) in [
            ("solver/sweeps", v.sweeps as f64),
            ("solver/residual", v.residual),
            ("solver/law_residual", v.law_residual),
            ("solver/kinetic_energy", v.kinetic_energy),
            ("solver/max_speed", v.max_speed),
        ] {
            let r = self.log(name, &rerun::Scalars::new([x]));
            self.check(r);
        }
        let newest = bed.len() - 1;
        if self.falling {
            let p = self.p(bed.pos[newest]);
            self.path.push(p);
            self.log_falling(p, RELEASED);
        }
        // The whole bed is logged again only once some disk has moved by
        // BED_FRAME_MOVE since the last frame (every step at `iterations`):
        // a creeping bed does not cost a frame per step.
        let moved = (bed.n_fixed..bed.len()).any(|i| {
            self.framed
                .get(i)
                .is_none_or(|q| (bed.pos[i] - *q).length() > BED_FRAME_MOVE * self.d)
        });
        if moved || self.level >= Level::Iterations {
            let colors = self.colors.clone();
            self.log_bed(bed, Some(colors));
        }
        if self.level >= Level::Iterations {
            let contacts = std::mem::take(&mut self.contacts);
            self.log_contacts(bed, &contacts);
            self.contacts = contacts;
        }
    }

    fn wants_cd_sweeps(&self) -> bool {
        self.level >= Level::Iterations
    }

    fn cd_sweep(&mut self, v: &CdSweepView) {
        self.sweep += 1;
        self.logged.sweeps += 1;
        self.rec.set_time_sequence("sweep", self.sweep as i64);
        let r = self.log("solver/gs_residual", &rerun::Scalars::new([v.residual]));
        self.check(r);
    }

    fn cd_newton_iteration(&mut self, _step: u64, it: &crate::observe::NewtonIteration) {
        if self.level < Level::Iterations {
            return;
        }
        self.logged.newton_iterations += 1;
        self.rec
            .set_time_sequence("newton_iteration", self.logged.newton_iterations as i64);
        let r = self.log(
            "solver/newton/residual",
            &rerun::Scalars::new([it.residual]),
        );
        self.check(r);
        let r = self.log(
            "solver/newton/status_changes",
            &rerun::Scalars::new([it.status_changes as f64]),
        );
        self.check(r);
        let r = self.log(
            "solver/newton/step_length",
            &rerun::Scalars::new([it.step_length]),
        );
        self.check(r);
    }

    fn phase(&mut self, name: &str, _bed: &Bed) {
        let r = self.log("log/events", &rerun::TextLog::new(name.to_string()));
        self.check(r);
    }

    fn run_finished(&mut self, bed: &Bed) {
        // The final bed at rest, each disk shaded by how far it moved since
        // its deposition (all grey for CA; the rearrangements for CD).
        let colors = (bed.n_fixed..bed.len())
            .map(|i| {
                rgb(shifted(
                    &self.deposited_at,
                    i,
                    bed.pos[i],
                    self.d,
                    bed.width,
                ))
            })
            .collect();
        self.log_bed(bed, Some(colors));
        let r = self.log("log/events", &rerun::TextLog::new("run finished"));
        self.check(r);
    }

    fn should_stop(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }
}
