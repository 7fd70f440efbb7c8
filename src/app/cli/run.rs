//! What each command does with its checked arguments.

use super::*;

/// A scene from an optional file with the common flags on top (and any
/// others `more` sets), validated.
pub(super) fn base_scene(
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
        let tol = crate::analysis::metrics::metric_contact_tol(&scene);
        out.statics = Some(crate::analysis::statics::check(&out.run.bed, &law, tol)?);
    }
    if !args.quiet {
        let t = report::table(&scene, &out);
        if table_to_stderr {
            crate::app::output::note_text(&t)
        } else {
            crate::app::output::print_text(&t)?;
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
        let tol = crate::analysis::metrics::metric_contact_tol(&scene);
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
    let stream = args.record.open(scene)?;
    // Ctrl-C (or SIGTERM) ends the run at the next disk or step; the stream
    // is then flushed and dropped normally, so the file is complete.
    let stop = crate::app::interrupt::graceful();
    let rec = crate::record::Recorder::new(stream, args.record.level(), scene).with_stop_flag(stop);
    let bar = crate::app::progress::RunProgress::new(crate::app::progress::wanted(args.quiet));
    let mut obs = crate::observe::Tee(rec, bar);
    let out = deposition::run_on(scene, input, &mut obs);
    let rec = obs.0;
    if let Some(e) = rec.error() {
        crate::app::output::note!("granrec: warning: recording: {e}");
    }
    let logged = rec.finish()?;
    let out = out.map(|run| report::Report {
        recording: Some(logged.info(args.record.level())),
        ..run.into()
    });
    if let (Some(p), Ok(_)) = (&args.record.save, &out) {
        let size = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        crate::app::output::note!(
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
fn save_curves(results: &[std::path::PathBuf], p: &std::path::Path) -> Result<()> {
    use anyhow::Context;
    std::fs::File::create(p).with_context(|| format!("cannot write recording {}", p.display()))?;
    let rec = rerun::RecordingStreamBuilder::new("granrec-curves").save(p)?;
    rec.set_log_time_enabled(false);
    crate::app::figures::log_curves(&crate::app::figures::groups(results)?, &rec)?;
    rec.flush_blocking()
        .map_err(|e| anyhow::anyhow!("flushing {}: {e}", p.display()))?;
    crate::app::output::note!("granrec figures: curves saved to {}", p.display());
    Ok(())
}

/// Parses the command line and runs it.
pub fn main_with(cli: Cli) -> Result<()> {
    match &cli.command {
        None => run_one(&cli.run),
        Some(Command::Sweep(a)) => run_sweep(a),
        Some(Command::Figures(a)) => {
            for r in &a.results {
                anyhow::ensure!(r.exists(), "no such results file {}", r.display());
            }
            let files = crate::app::figures::write_all(
                &a.results,
                &a.out,
                crate::app::progress::wanted(a.quiet),
            )?;
            crate::app::output::note!(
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
        Some(Command::Picture(a)) => {
            let default_size = a.flags.scene.is_none() && a.flags.particles.is_none();
            let scene = a.flags.scene(|s| {
                if default_size {
                    s.disks.count = 500;
                }
            })?;
            let p = crate::app::picture::write_all(&scene, &a.out)?;
            if !a.quiet {
                let mut t = String::from(
                    "depth (d)  disks  mean displacement (d)  largest (d)  moved > 0.01 d\n",
                );
                for b in &p.profile {
                    t.push_str(&format!(
                        "{:9.0}  {:5}  {:21.4}  {:11.4}  {:14.3}\n",
                        b.depth_d, b.disks, b.mean_d, b.max_d, b.moved_fraction
                    ));
                }
                crate::app::output::print_text(&t)?;
            }
            crate::app::output::note!(
                "granrec picture: {} files in {}",
                p.written.len(),
                a.out.display()
            );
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
            crate::app::output::note!(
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
            crate::app::output::note!(
                "granrec bench: {} files in {}",
                r.files.len(),
                a.out.display()
            );
            Ok(())
        }
        #[cfg(feature = "rerun")]
        Some(Command::Compare(a)) => {
            let scene = a.flags.scene(|_| {})?;
            let stop = crate::app::interrupt::graceful();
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
                crate::app::output::note!(
                    "granrec merge: left out the incomplete last line of {}",
                    p.display()
                );
            }
            crate::app::output::note!(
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

fn run_sweep(a: &SweepArgs) -> Result<()> {
    let jobs = a.jobs()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.jobs.unwrap_or(0))
        .build()?;
    let report =
        pool.install(|| crate::app::sweep::run_sweep(&jobs, &a.out, !a.quiet, None, a.statics))?;
    if let Some((line, bytes)) = report.cut {
        crate::app::output::note!(
            "granrec sweep: cut the incomplete last line {line} ({bytes} bytes) of {}, left by an interrupted run",
            a.out.display()
        );
    }
    if let Some(line) = report.terminated {
        crate::app::output::note!(
            "granrec sweep: the last run of {} (line {line}) had no final newline: kept, newline added",
            a.out.display()
        );
    }
    crate::app::output::note!(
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
