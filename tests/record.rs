//! Recordings read back with the rerun crate's own decoder: the entities,
//! timelines and row counts must match what the run reported; recording must
//! not change the physics; Ctrl-C must leave a valid file.
#![cfg(feature = "rerun")]

use granrec::deposition::run;
use granrec::record::{Level, Recorder};
use granrec::scene::{Method, Scene};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granrec-rec-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Rows per entity path and the timelines of the recording store in `path`.
fn read_back(path: &Path) -> (BTreeMap<String, usize>, Vec<String>) {
    let mut f = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let stores =
        rerun::ChunkStore::from_rrd_reader(&rerun::ChunkStoreConfig::COMPACTION_DISABLED, &mut f)
            .expect("a valid .rrd");
    let (_, store) = stores
        .into_iter()
        .find(|(id, _)| id.kind() == rerun::StoreKind::Recording)
        .expect("a recording store");
    let mut rows = BTreeMap::new();
    for chunk in store.iter_physical_chunks() {
        *rows
            .entry(
                chunk
                    .entity_path()
                    .to_string()
                    .trim_start_matches('/')
                    .to_string(),
            )
            .or_insert(0) += chunk.num_rows();
    }
    let timelines = store
        .schema()
        .timelines()
        .keys()
        .map(|t| t.to_string())
        .collect();
    (rows, timelines)
}

fn record(
    scene: &Scene,
    level: Level,
    path: &Path,
) -> (granrec::deposition::RunOutput, granrec::record::Logged) {
    let stream = rerun::RecordingStreamBuilder::new("granrec")
        .save(path)
        .unwrap();
    stream.set_log_time_enabled(false);
    let mut rec = Recorder::new(stream, level, scene);
    let out = run(scene, &mut rec).unwrap();
    assert!(rec.error().is_none());
    let logged = rec.finish().unwrap();
    (out, logged)
}

#[test]
fn ca_recording_holds_every_disk_and_relaxation_step() {
    let mut s = Scene::default();
    s.disks.count = 60;
    s.theta_c_deg = 20.0;
    let path = tmp("ca.rrd");
    let (out, logged) = record(&s, Level::Steps, &path);
    let (rows, timelines) = read_back(&path);
    for t in ["particle", "step"] {
        assert!(
            timelines.iter().any(|x| x == t),
            "timeline {t} missing: {timelines:?}"
        );
    }
    assert!(
        !timelines.iter().any(|x| x == "log_time"),
        "log_time must be disabled for deterministic files"
    );
    let ca_steps = out.ca.unwrap().steps;
    assert_eq!(logged.particles, 60);
    assert_eq!(logged.steps, ca_steps);
    assert_eq!(
        rows["log/ca"] as u64, ca_steps,
        "one rule entry per CA relaxation step"
    );
    assert_eq!(
        rows["world/falling"] as u64,
        ca_steps + 2 * 60,
        "release, every step, and cleared at the deposit"
    );
    assert_eq!(rows["world/bed"] as u64, logged.bed_frames);
    assert_eq!(logged.bed_frames, 61, "after each disk, and the final bed");
    assert_eq!(rows["world/substrate"], 1);
    assert_eq!(rows["world/box"], 1);
    assert_eq!(rows["metrics/z"], 60, "n ≤ 100: after every disk");
}

#[test]
fn particles_level_logs_no_steps() {
    let mut s = Scene::default();
    s.disks.count = 40;
    let path = tmp("ca-particles.rrd");
    let (_, logged) = record(&s, Level::Particles, &path);
    let (rows, _) = read_back(&path);
    assert_eq!(logged.steps, 0);
    assert!(!rows.contains_key("log/ca"));
    assert_eq!(rows["world/bed"], 41);
}

/// Records six CD disks on an 8 d box at the `iterations` level with
/// `solver`, checks that the file has the time timelines and `solver_timeline`,
/// and returns the run's statistics, what was logged and the rows per entity.
fn record_six_cd_disks(
    solver: granrec::cd::SolverKind,
    solver_timeline: &str,
) -> (
    granrec::cd::CdStats,
    granrec::record::Logged,
    BTreeMap<String, usize>,
) {
    let mut s = Scene::default();
    s.cd.solver = solver;
    s.method = Method::Cd;
    s.disks.count = 6;
    s.box_.width_d = 8.0;
    let path = tmp(&format!("cd-{solver_timeline}.rrd"));
    let (out, logged) = record(&s, Level::Iterations, &path);
    let (rows, timelines) = read_back(&path);
    for t in ["particle", "step", "sim_time", solver_timeline] {
        assert!(
            timelines.iter().any(|x| x == t),
            "timeline {t} missing: {timelines:?}"
        );
    }
    (out.cd.unwrap(), logged, rows)
}

#[test]
fn cd_recording_holds_every_time_step_and_sweep() {
    // Gauss–Seidel (the paper's solver): a row per sweep on its timeline.
    let (cd, logged, rows) = record_six_cd_disks(granrec::cd::SolverKind::Nlgs, "sweep");
    assert_eq!(logged.steps, cd.steps);
    assert_eq!(logged.sweeps, cd.sweeps);
    assert_eq!(rows["solver/sweeps"] as u64, cd.steps);
    assert_eq!(rows["solver/gs_residual"] as u64, cd.sweeps);
    assert_eq!(rows["world/contacts"] as u64, logged.contact_frames);
    assert_eq!(
        logged.contact_frames,
        cd.steps + 6,
        "every step, and each deposited disk"
    );
    assert_eq!(rows["world/bed"] as u64, logged.bed_frames);
    assert_eq!(rows["log/release"], 6);
}

#[test]
fn cd_recording_holds_every_newton_iteration() {
    // The default solver: every Newton iteration (residual, statuses
    // changed, step length) on the `newton_iteration` timeline, as the
    // second reader in .ci/run counts them.
    let (cd, logged, rows) =
        record_six_cd_disks(granrec::cd::SolverKind::Newton, "newton_iteration");
    assert!(cd.newton_iterations > 0);
    assert_eq!(logged.steps, cd.steps);
    assert_eq!(logged.newton_iterations, cd.newton_iterations);
    for e in [
        "solver/newton/residual",
        "solver/newton/status_changes",
        "solver/newton/step_length",
    ] {
        assert_eq!(rows[e] as u64, cd.newton_iterations, "{e}");
    }
    assert_eq!(rows["world/contacts"] as u64, cd.steps + 6);
}

#[test]
fn recording_does_not_change_the_physics() {
    for method in [Method::Ca, Method::Cd] {
        let mut s = Scene::default();
        s.method = method;
        s.disks.count = if method == Method::Ca { 300 } else { 8 };
        s.box_.width_d = if method == Method::Ca { 32.0 } else { 8.0 };
        s.theta_c_deg = 30.0;
        let headless = run(&s, &mut ()).unwrap();
        let (recorded, _) = record(
            &s,
            Level::Iterations,
            &tmp(&format!("same-{}.rrd", method.name())),
        );
        assert_eq!(headless.metrics, recorded.metrics, "{method:?}");
        assert_eq!(headless.bed.pos, recorded.bed.pos);
    }
}

#[test]
fn ctrl_c_midway_leaves_a_complete_recording() {
    let path = tmp("sigint.rrd");
    let _ = std::fs::remove_file(&path);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args([
            "--method",
            "cd",
            "--particles",
            "2000",
            "--save",
            path.to_str().unwrap(),
            "-q",
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way and has written something.
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0) < 20_000 {
        assert!(t0.elapsed().as_secs() < 120, "the recording never grew");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (rows, _) = read_back(&path);
    assert!(
        rows.get("solver/sweeps").copied().unwrap_or(0) > 0,
        "steps were recorded: {rows:?}"
    );
    assert!(rows["world/bed"] > 0);
}

#[test]
fn unwritable_recording_path_fails_before_the_run() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["--save", "/nonexistent-dir/x.rrd"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("cannot write recording"), "{err}");
    // A detail level without a destination is a mistake, not a headless run.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["--record", "steps"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("need one of --save"));
}

#[test]
fn sweep_curves_go_to_rerun_as_plots() {
    let d = std::env::temp_dir().join(format!("granrec-curves-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let res = d.join("res.jsonl");
    let bin = env!("CARGO_BIN_EXE_granrec");
    let o = std::process::Command::new(bin)
        .args([
            "sweep",
            "--theta-c",
            "0:90:30",
            "--seeds",
            "3",
            "--particles",
            "200",
            "-q",
            "--out",
            res.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rrd = d.join("curves.rrd");
    let o = std::process::Command::new(bin)
        .args([
            "figures",
            res.to_str().unwrap(),
            "--out",
            d.join("figs").to_str().unwrap(),
            "--save",
            rrd.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (rows, timelines) = read_back(&rrd);
    assert!(timelines.iter().any(|t| t == "theta_c"));
    for q in ["rho", "z", "anisotropy", "theta1_deg"] {
        assert_eq!(
            rows[&format!("curves/{q}/ca")],
            4,
            "{q}: one point per angle (0, 30, 60, 90)"
        );
        assert_eq!(rows[&format!("curves/{q}/ca_sem")], 4);
    }
}

/// `granrec compare`: both methods in one file, each under its own tree,
/// the same number of `particle` rows, and the very runs headless mode
/// makes (metrics bit-identical).
#[test]
fn a_comparison_records_both_methods_as_their_headless_runs() {
    let mut s = Scene::default();
    s.disks.count = 40;
    s.box_.width_d = 8.0;
    s.theta_c_deg = 40.0;
    s.release.seed = 5;
    let path = tmp("compare.rrd");
    let args = granrec::app::record_args::RecordArgs {
        save: Some(path.clone()),
        ..Default::default()
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let runs =
        granrec::app::compare::run(&s, &[Method::Ca, Method::Cd], &args, None, true, stop).unwrap();
    let (rows, timelines) = read_back(&path);
    assert!(timelines.iter().any(|t| t == "particle"), "{timelines:?}");
    for (scene, out) in &runs {
        let m = scene.method.name();
        let logged = out.recording.as_ref().unwrap();
        assert_eq!(rows.get(&format!("{m}/log/release")), Some(&40), "{m}");
        assert_eq!(
            rows.get(&format!("{m}/world/bed")).copied(),
            Some(logged.bed_frames as usize),
            "{m}"
        );
        assert!(!rows.contains_key("world/bed"), "an unprefixed entity");
        let headless = granrec::app::report::Report::from(run(scene, &mut ()).unwrap());
        let strip = |o: &granrec::app::report::Report| {
            let mut v: serde_json::Value =
                serde_json::from_str(&granrec::app::report::to_json(scene, o)).unwrap();
            let o = v.as_object_mut().unwrap();
            o.remove("wall_s");
            o.remove("recording");
            v
        };
        assert_eq!(strip(out), strip(&headless), "{m}");
    }
    assert_eq!(runs.len(), 2);
}
