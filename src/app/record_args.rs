//! The recording flags and the stream they open.

use crate::record::{Level, blueprint};
use crate::scene::Scene;
use anyhow::{Context, Result};
use rerun::RecordingStream;
use std::path::PathBuf;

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
