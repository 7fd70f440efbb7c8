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
    /// The paper's figures (PNG and CSV) from a results file.
    Figures(FiguresArgs),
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
    pub record: crate::record::RecordArgs,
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
    /// Results file written by `granrec sweep`.
    #[arg(value_name = "RESULTS")]
    pub results: PathBuf,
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

fn run_sweep(a: &SweepArgs) -> Result<()> {
    let jobs = a.jobs()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.jobs.unwrap_or(0))
        .build()?;
    let report = pool.install(|| crate::app::sweep::run_sweep(&jobs, &a.out, !a.quiet, None))?;
    if let Some((line, bytes)) = report.cut {
        eprintln!(
            "granrec sweep: cut the incomplete last line {line} ({bytes} bytes) of {}, left by an interrupted run",
            a.out.display()
        );
    }
    if let Some(line) = report.terminated {
        eprintln!(
            "granrec sweep: the last run of {} (line {line}) had no final newline: kept, newline added",
            a.out.display()
        );
    }
    eprintln!(
        "granrec sweep: {} runs, {} already in {}, {} run now{}{}",
        report.total,
        report.skipped,
        a.out.display(),
        report.ran,
        if report.others > 0 {
            format!("; {} runs of other sweeps kept", report.others)
        } else {
            String::new()
        },
        if report.canonical {
            "; file complete and in canonical order"
        } else {
            ""
        }
    );
    Ok(())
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
    pub record: crate::record::RecordArgs,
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

/// A scene from an optional file with the common flags on top (and any
/// others `more` sets), validated.
fn base_scene(
    file: Option<&std::path::Path>,
    particles: Option<i64>,
    width: Option<f64>,
    substrate: Option<SubstrateKind>,
    more: impl FnOnce(&mut Scene),
) -> Result<Scene> {
    let mut s = match file {
        Some(p) => Scene::from_file(p)?,
        None => Scene::default(),
    };
    if let Some(n) = particles {
        s.disks.count = n;
    }
    if let Some(w) = width {
        s.box_.width_d = w;
    }
    if let Some(k) = substrate {
        s.substrate.kind = k;
    }
    more(&mut s);
    s.validate()?;
    Ok(s)
}

/// Runs one scene headless and reports it.
pub fn run_one(args: &RunArgs) -> Result<()> {
    let scene = args.scene()?;
    scene.check_memory(1)?;
    anyhow::ensure!(
        args.packing_in.is_none() || scene.method == Method::CaRelax,
        "--packing-in needs --method ca-relax (a packing is read only to be relaxed)"
    );
    let input = args
        .packing_in
        .as_deref()
        .map(|p| crate::app::packing::read_csv(p, &scene))
        .transpose()?;
    // No two outputs may be one file: the last would silently win.
    let mut outputs: Vec<&std::path::Path> = Vec::new();
    outputs.extend(args.metrics_json.as_deref());
    outputs.extend(args.packing_out.iter().map(|p| p.as_path()));
    outputs.extend(args.contacts_out.as_deref());
    #[cfg(feature = "rerun")]
    outputs.extend(args.record.save.as_deref());
    crate::app::output::distinct(&outputs)?;
    // Open outputs before the work, so a bad path costs nothing.
    let json = args.metrics_json.as_deref().map(Sink::create).transpose()?;
    // Standard output carries a data stream: the table goes to stderr.
    #[cfg(feature = "rerun")]
    let stream_to_stdout = args.record.stdout;
    #[cfg(not(feature = "rerun"))]
    let stream_to_stdout = false;
    let table_to_stderr = matches!(json, Some(Sink::Stdout))
        || stream_to_stdout
        || args
            .contacts_out
            .as_deref()
            .is_some_and(|p| p.as_os_str() == "-");
    let mut packings = Vec::new();
    for p in &args.packing_out {
        let f = crate::app::packing::Format::of(p)?;
        packings.push((f, Sink::create(p)?));
    }
    let contacts = args.contacts_out.as_deref().map(Sink::create).transpose()?;
    let mut out = run_observed(args, &scene, input)?;
    if args.statics {
        let law = crate::cd::CdParams::from_scene(&scene).law;
        let tol = deposition::metric_contact_tol(&scene);
        out.statics = Some(crate::analysis::statics::check(&out.run.bed, &law, tol)?);
    }
    if !args.quiet {
        let t = report::table(&scene, &out);
        if table_to_stderr {
            eprint!("{t}")
        } else {
            print!("{t}")
        }
    }
    for (f, sink) in packings {
        let bytes = match f {
            crate::app::packing::Format::Csv => crate::app::packing::to_csv(&out.run.bed)?,
            crate::app::packing::Format::Xyz => {
                crate::app::packing::to_xyz(&out.run.bed).into_bytes()
            }
        };
        sink.commit(&bytes)?;
    }
    if let Some(sink) = contacts {
        let cd = (scene.method != Method::Ca).then_some(out.run.contacts.as_slice());
        let tol = deposition::metric_contact_tol(&scene);
        sink.commit(&crate::app::packing::contacts_csv(&out.run.bed, cd, tol)?)?;
    }
    if let Some(sink) = json {
        sink.commit(report::to_json(&scene, &out).as_bytes())?;
    }
    Ok(())
}

/// Runs headless (observer `()`, no stream at all), or recorded when a
/// recording flag is given.
fn run_observed(
    args: &RunArgs,
    scene: &Scene,
    input: Option<crate::world::bed::Bed>,
) -> Result<report::Report> {
    #[cfg(feature = "rerun")]
    {
        if args.record.wanted() {
            return run_recorded(args, scene, input);
        }
        anyhow::ensure!(
            args.record.record.is_none() && !args.record.follow,
            "--record and --follow need one of --save, --spawn, --connect, --stdout"
        );
    }
    let mut bar = crate::app::progress::RunProgress::new(crate::app::progress::wanted(args.quiet));
    Ok(deposition::run_on(scene, input, &mut bar)?.into())
}

#[cfg(feature = "rerun")]
fn run_recorded(
    args: &RunArgs,
    scene: &Scene,
    input: Option<crate::world::bed::Bed>,
) -> Result<report::Report> {
    use anyhow::Context;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let stream = args.record.open(scene)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Ctrl-C ends the run at the next disk or step; the stream is then
        // flushed and dropped normally, so the file is complete.
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let rec = crate::record::Recorder::new(stream, args.record.level(), scene).with_stop_flag(stop);
    let bar = crate::app::progress::RunProgress::new(crate::app::progress::wanted(args.quiet));
    let mut obs = crate::observe::Tee(rec, bar);
    let out = deposition::run_on(scene, input, &mut obs);
    let rec = obs.0;
    if let Some(e) = rec.error() {
        eprintln!("granrec: warning: recording: {e}");
    }
    let logged = rec.finish()?;
    let out = out.map(|run| report::Report {
        recording: Some(logged.info(args.record.level())),
        ..run.into()
    });
    if let (Some(p), Ok(_)) = (&args.record.save, &out) {
        let size = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        eprintln!(
            "granrec: recorded {} particles, {} steps, {} sweeps to {} ({:.1} MB)",
            logged.particles,
            logged.steps,
            logged.sweeps,
            p.display(),
            size as f64 / 1e6
        );
    }
    out
}

/// The sweep's curves against θc as Rerun plots.
#[cfg(feature = "rerun")]
fn save_curves(results: &std::path::Path, p: &std::path::Path) -> Result<()> {
    use anyhow::Context;
    std::fs::File::create(p).with_context(|| format!("cannot write recording {}", p.display()))?;
    let rec = rerun::RecordingStreamBuilder::new("granrec-curves").save(p)?;
    rec.set_log_time_enabled(false);
    crate::app::figures::log_curves(&crate::app::figures::groups(results)?, &rec)?;
    rec.flush_blocking()
        .map_err(|e| anyhow::anyhow!("flushing {}: {e}", p.display()))?;
    eprintln!("granrec figures: curves saved to {}", p.display());
    Ok(())
}

/// Parses the command line and runs it.
pub fn main_with(cli: Cli) -> Result<()> {
    match &cli.command {
        None => run_one(&cli.run),
        Some(Command::Sweep(a)) => run_sweep(a),
        Some(Command::Figures(a)) => {
            anyhow::ensure!(
                a.results.exists(),
                "no such results file {}",
                a.results.display()
            );
            let files = crate::app::figures::write_all(
                &a.results,
                &a.out,
                crate::app::progress::wanted(a.quiet),
            )?;
            eprintln!(
                "granrec figures: {} files in {}",
                files.len(),
                a.out.display()
            );
            #[cfg(feature = "rerun")]
            if let Some(p) = &a.save {
                save_curves(&a.results, p)?;
            }
            Ok(())
        }
        Some(Command::Bench(a)) if a.solvers => {
            use crate::app::bench::solvers::{Suite, run};
            let suite = match (a.scaling, a.quick) {
                (true, true) => anyhow::bail!("--scaling and --quick: choose one"),
                (true, false) => Suite::Scaling,
                (false, true) => Suite::Quick,
                (false, false) => Suite::Main,
            };
            let files = run(
                suite,
                a.render,
                &a.out,
                crate::app::progress::wanted(a.quiet),
            )?;
            eprintln!(
                "granrec bench --solvers: {} and {}",
                files[0].display(),
                files[1].display()
            );
            Ok(())
        }
        Some(Command::Bench(a)) => {
            let size = if a.quick {
                crate::app::bench::Size::QUICK
            } else {
                crate::app::bench::Size::FULL
            };
            let r = crate::app::bench::run(
                &size,
                a.quick,
                &a.out,
                crate::app::progress::wanted(a.quiet),
            )?;
            eprintln!(
                "granrec bench: {} files in {}",
                r.files.len(),
                a.out.display()
            );
            Ok(())
        }
        #[cfg(feature = "rerun")]
        Some(Command::Compare(a)) => {
            let scene = a.flags.scene(|_| {})?;
            use anyhow::Context;
            use std::sync::Arc;
            use std::sync::atomic::{AtomicBool, Ordering};
            let stop = Arc::new(AtomicBool::new(false));
            {
                let stop = stop.clone();
                ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
                    .context("installing the Ctrl-C handler")?;
            }
            crate::app::compare::run(
                &scene,
                &a.methods,
                &a.record,
                a.metrics_json.as_deref(),
                a.quiet,
                stop,
            )?;
            Ok(())
        }
        Some(Command::Merge(a)) => {
            let r = crate::app::sweep::merge(&a.inputs, &a.out)?;
            for p in &r.torn {
                eprintln!(
                    "granrec merge: left out the incomplete last line of {}",
                    p.display()
                );
            }
            eprintln!(
                "granrec merge: {} runs into {}{}",
                r.runs,
                a.out.display(),
                if r.duplicates > 0 {
                    format!(" ({} found twice, kept once)", r.duplicates)
                } else {
                    String::new()
                }
            );
            Ok(())
        }
    }
}
