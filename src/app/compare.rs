//! `granrec compare`: one release sequence deposited by several methods
//! (CA, CD, the CA packing relaxed by CD) into one recording, each under
//! its own entity tree (`ca/…`, `cd/…`, `ca-relax/…`) on the shared
//! `particle` timeline, with a layout that shows the beds side by side over
//! the plots of ρ, z and a of every method (`record::compare_blueprint`).
//! The runs are the very ones `granrec --method M` makes: the same solver
//! core, recorded; their metrics go to the JSON keyed by method.

use crate::app::output::Sink;
use crate::app::progress::{RunProgress, wanted};
use crate::app::record_args::RecordArgs;
use crate::app::report;
use crate::deposition;
use crate::observe::Tee;
use crate::record::{Recorder, compare_blueprint};
use crate::scene::{Method, Scene};
use anyhow::Result;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Runs `scene` by each of `methods` into one recording; returns each
/// method's run. Output files are opened before any work; `stop` set (by a
/// Ctrl-C handler) ends the current run at its next disk or step, with the
/// recording closed cleanly.
pub fn run(
    scene: &Scene,
    methods: &[Method],
    record: &RecordArgs,
    metrics_json: Option<&std::path::Path>,
    quiet: bool,
    stop: Arc<AtomicBool>,
) -> Result<Vec<(Scene, report::Report)>> {
    anyhow::ensure!(
        record.wanted(),
        "compare records its runs: give one of --save FILE.rrd, --spawn, --connect, --stdout"
    );
    anyhow::ensure!(!methods.is_empty(), "--methods: name at least one method");
    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    let mut seen = std::collections::HashSet::new();
    anyhow::ensure!(
        names.iter().all(|n| seen.insert(*n)),
        "--methods: each method once (got {})",
        names.join(",")
    );
    let scenes: Vec<Scene> = methods
        .iter()
        .map(|&m| {
            let mut s = scene.clone();
            s.method = m;
            s.validate()?;
            s.check_memory(1)?;
            Ok(s)
        })
        .collect::<Result<_>>()?;
    let mut outputs: Vec<&std::path::Path> = metrics_json.into_iter().collect();
    outputs.extend(record.save.as_deref());
    crate::app::output::distinct(&outputs)?;
    let json = metrics_json.map(Sink::create).transpose()?;
    let id = format!(
        "granrec-compare-{}-{}-{}",
        names.join("-"),
        scene.theta_c_deg,
        scene.seed()
    );
    let stream = record.open_with(id, compare_blueprint(&names, record.follows()))?;
    let mut runs = Vec::new();
    for s in scenes {
        let rec = Recorder::new(stream.clone(), record.level(), &s)
            .with_prefix(&format!("{}/", s.method.name()))
            .with_stop_flag(stop.clone());
        let mut obs = Tee(rec, RunProgress::new(wanted(quiet)));
        let out = deposition::run(&s, &mut obs);
        let rec = obs.0;
        if let Some(e) = rec.error() {
            crate::app::output::note!("granrec: warning: recording: {e}");
        }
        let logged = rec.finish()?;
        let out = report::Report {
            recording: Some(logged.info(record.level())),
            ..out?.into()
        };
        runs.push((s, out));
    }
    if !quiet {
        // Standard output may carry the recording or the JSON.
        let to_stderr = matches!(json, Some(Sink::Stdout)) || record.stdout;
        for (s, out) in &runs {
            let t = report::table(s, out);
            if to_stderr {
                crate::app::output::note_text(&t)
            } else {
                crate::app::output::print_text(&t)?;
            }
        }
    }
    if let Some(sink) = json {
        let mut all = serde_json::Map::new();
        for (s, out) in &runs {
            let v: serde_json::Value = serde_json::from_str(&report::to_json(s, out))?;
            all.insert(s.method.name().to_string(), v);
        }
        let mut text = serde_json::to_string_pretty(&all)?;
        text.push('\n');
        sink.commit(text.as_bytes())?;
    }
    Ok(runs)
}
