//! The command line: raw flags become a checked scene (file, then flags on
//! top, then validation) before any work starts. `main` only maps errors to
//! exit codes.

use crate::app::output::Sink;
use crate::app::report;
use crate::deposition;
use crate::scene::{Method, Scene, SubstrateKind};
use anyhow::Result;
use clap::{Args, Parser};
use std::path::PathBuf;

mod run;
mod values;

#[cfg(feature = "rerun")]
use crate::app::record_args::RecordArgs;
use run::base_scene;
pub use run::{main_with, run_one};

/// Random deposition of disks, critical-angle and contact dynamics
/// (Bratberg, Radjai & Hansen, PRE 66, 031303, 2002).
#[derive(Parser, Debug)]
#[command(name = "granrec", version, about, long_about = None, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Run methods × critical angles × seeds in parallel into a results file.
    Sweep(SweepArgs),
    /// Combine shard results files into one canonical results file.
    Merge(MergeArgs),
    /// The paper's figures (PNG and CSV) and the claim-by-claim comparison
    /// with the paper (comparison.md) from one or more results files.
    Figures(FiguresArgs),
    /// Fig. 5 as pictures: one release sequence by CA, the CA packing
    /// relaxed by CD, and CD, with their contact networks, and the
    /// relaxation's displacements against depth (PNG and CSV).
    Picture(PictureArgs),
    /// Benchmark suite: accuracy against time, scaling, effects, recording
    /// (Markdown tables, CSV and a Pareto plot; docs/bench.md is its output).
    Bench(BenchArgs),
    /// One release sequence by several methods in one recording, side by
    /// side (CA beside CD, optionally the relaxed CA packing).
    #[cfg(feature = "rerun")]
    Compare(CompareArgs),
}

#[cfg(feature = "rerun")]
#[derive(Args, Debug, Clone)]
pub struct CompareArgs {
    /// Methods, comma-separated, each once: ca, cd, ca-relax.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "ca,cd")]
    pub methods: Vec<Method>,
    #[command(flatten)]
    pub flags: SceneFlags,
    /// Write every method's metrics as JSON to FILE, keyed by method.
    #[arg(long = "metrics-json", value_name = "FILE|-")]
    pub metrics_json: Option<PathBuf>,
    /// Neither the metrics tables nor progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub record: RecordArgs,
}

#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Output directory: bench.md and bench/*.csv, bench/pareto.png.
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
    /// Tiny runs (a minute): the same tables, for checking the suite itself.
    #[arg(long)]
    pub quick: bool,
    /// Instead of the suite: the CD step solvers side by side, run by run
    /// (bench/solvers.csv and .md; hours, resumable: the runs already in
    /// the CSV are kept).
    #[arg(long)]
    pub solvers: bool,
    /// With --solvers: grow the bed (250 to 4000 disks) instead
    /// (bench/solvers-scaling.*).
    #[arg(long, requires = "solvers")]
    pub scaling: bool,
    /// With --solvers: run nothing, only write the page from the CSV.
    #[arg(long, requires = "solvers")]
    pub render: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args, Debug, Clone)]
pub struct FiguresArgs {
    /// Results files written by `granrec sweep` (one or more: for example
    /// CA and CD of one size; each method and substrate is its own series).
    #[arg(value_name = "RESULTS", required = true, num_args = 1..)]
    pub results: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also save the curves against θc as Rerun plots to this .rrd file.
    #[cfg(feature = "rerun")]
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
}

#[derive(Args, Debug, Clone)]
pub struct PictureArgs {
    /// The scene (its method is ignored: all three are drawn). Without a
    /// scene file or --particles, 500 disks, as in the paper's Fig. 5.
    #[command(flatten)]
    pub flags: SceneFlags,
    /// Directory for the pictures (created; files of the same names in it
    /// are replaced, all at once, only when every picture is made).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Do not print the displacement profile.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Base scene (TOML); method, θc and seed are set by the sweep.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Methods, comma-separated: ca, cd, ca-relax.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "ca")]
    pub methods: Vec<Method>,
    /// Critical angles in degrees: `0,10,20` or an inclusive range `0:90:1`.
    #[arg(
        long = "theta-c",
        value_name = "LIST|START:STOP:STEP",
        default_value = "0:90:10"
    )]
    pub theta_c: String,
    /// Seeds: `N` (0..N) or a half-open range `A..B`.
    #[arg(long, value_name = "N|A..B", default_value = "10")]
    pub seeds: String,
    /// Number of disks per run.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub particles: Option<i64>,
    /// Box width in diameters.
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    pub width: Option<f64>,
    /// Substrate.
    #[arg(long, value_enum)]
    pub substrate: Option<SubstrateKind>,
    /// Results file (JSON lines); an existing one is resumed.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Run only the runs with index ≡ i (mod n): `i/n`.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<String>,
    /// Also decide whether each packing is statically admissible under the
    /// CD laws (the linear programme of `granrec --statics`, which for 1000
    /// disks can take minutes) and record the verdict. Runs already in the
    /// file are kept as they are, without one.
    #[arg(long)]
    pub statics: bool,
    /// Worker threads (default: every core; at most 1024).
    #[arg(long, value_name = "N", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1024))]
    pub jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// The merged results file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Shard results files.
    #[arg(required = true, value_name = "FILE")]
    pub inputs: Vec<PathBuf>,
}

impl SweepArgs {
    pub fn jobs(&self) -> Result<Vec<crate::app::sweep::Job>> {
        let base = base_scene(
            self.scene.as_deref(),
            self.particles,
            self.width,
            self.substrate,
            |_| {},
        )?;
        let angles = crate::app::sweep::parse_angles(&self.theta_c)?;
        let seeds = crate::app::sweep::parse_seeds(&self.seeds)?;
        // Every run of a sweep has the base scene's size; the largest
        // method's runs, as many at once as there are workers.
        let workers = self
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        for &m in &self.methods {
            let mut s = base.clone();
            s.method = m;
            s.check_memory(workers)?;
        }
        let mut jobs = crate::app::sweep::jobs(&base, &self.methods, &angles, &seeds)?;
        if let Some(spec) = &self.shard {
            let (i, n) = crate::app::sweep::parse_shard(spec)?;
            jobs.retain(|j| j.index % n == i);
        }
        Ok(jobs)
    }
}

/// One run: a scene file and/or flags (flags override the file).
#[derive(Args, Debug, Clone, Default)]
pub struct RunArgs {
    /// Deposition method.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    #[command(flatten)]
    pub flags: SceneFlags,
    /// Write the metrics as JSON to FILE (`-` for stdout; the table then goes to stderr).
    #[arg(long = "metrics-json", value_name = "FILE|-")]
    pub metrics_json: Option<PathBuf>,
    /// Do not print the metrics table.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also check whether the final packing admits contact forces that
    /// balance every disk under the CD laws of this scene (a linear
    /// programme; docs/physics.md, "Is a packing static?").
    #[arg(long)]
    pub statics: bool,
    /// Write the final packing to FILE: `.csv` (id, x, y, r, fixed; metres)
    /// or `.xyz` (extended XYZ, which OVITO opens). Repeat for both.
    #[arg(long = "packing-out", value_name = "FILE.csv|FILE.xyz")]
    pub packing_out: Vec<PathBuf>,
    /// Write the final contacts to FILE as CSV: a, b, normal, gap and, for
    /// CD and ca-relax, the impulses and status of the last step.
    #[arg(long = "contacts-out", value_name = "FILE.csv")]
    pub contacts_out: Option<PathBuf>,
    /// ca-relax: relax the packing in FILE (CSV with columns x, y, r and
    /// optionally fixed; granrec's `--packing-out` or another tool's) in
    /// the scene's box, instead of depositing one by CA.
    #[arg(long = "packing-in", value_name = "FILE.csv")]
    pub packing_in: Option<PathBuf>,
    #[cfg(feature = "rerun")]
    #[command(flatten)]
    pub record: RecordArgs,
}

impl RunArgs {
    /// The scene these arguments describe, validated.
    pub fn scene(&self) -> Result<Scene> {
        self.flags.scene(|s| {
            if let Some(m) = self.method {
                s.method = m;
            }
        })
    }
}

/// The flags that describe one scene, shared by a run and a comparison.
#[derive(Args, Debug, Clone, Default)]
pub struct SceneFlags {
    /// Scene file (TOML); see recordings/*.toml and docs/scenes.md.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Critical angle θc in degrees, in [0, 90].
    #[arg(long = "theta-c", value_name = "DEG", allow_negative_numbers = true)]
    pub theta_c: Option<f64>,
    /// Number of disks to deposit.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub particles: Option<i64>,
    /// Box width in diameters (periodic in x).
    #[arg(long, value_name = "D", allow_negative_numbers = true)]
    pub width: Option<f64>,
    /// Seed of the release sequence.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub seed: Option<i64>,
    /// Substrate: a row of fixed contiguous disks, or a flat floor.
    #[arg(long, value_enum)]
    pub substrate: Option<SubstrateKind>,
}

impl SceneFlags {
    /// The scene: the file, the flags on top, then `more`, validated.
    pub fn scene(&self, more: impl FnOnce(&mut Scene)) -> Result<Scene> {
        base_scene(
            self.scene.as_deref(),
            self.particles,
            self.width,
            self.substrate,
            |s| {
                if let Some(t) = self.theta_c {
                    s.theta_c_deg = t;
                }
                if let Some(seed) = self.seed {
                    s.release.seed = seed;
                }
                more(s);
            },
        )
    }
}
