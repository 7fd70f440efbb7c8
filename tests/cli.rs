//! The binary as a user meets it: bad input gives one line naming the field
//! and a non-zero exit, never a panic or a half-written file; good input gives
//! the documented JSON; a run is deterministic.

mod common;

use common::{fails_with, granrec, tmpdir};
use std::path::PathBuf;
use std::process::Command;

#[test]
fn out_of_range_flags_name_their_field() {
    fails_with(&["--theta-c", "95"], "theta_c_deg (--theta-c)");
    fails_with(&["--theta-c", "-1"], "theta_c_deg");
    fails_with(&["--theta-c", "NaN"], "theta_c_deg");
    fails_with(&["--particles", "0"], "disks.count (--particles)");
    fails_with(&["--particles", "-5"], "disks.count");
    fails_with(&["--width", "1.5"], "box.width_d (--width)");
    fails_with(&["--seed", "-3"], "release.seed");
    fails_with(&["--method", "md"], "--method");
    fails_with(&["--particles", "many"], "--particles");
}

#[test]
fn bad_scene_files() {
    let d = tmpdir("scenes");
    fails_with(
        &["--scene", d.join("missing.toml").to_str().unwrap()],
        "cannot read scene file",
    );
    let unknown = d.join("unknown.toml");
    std::fs::write(&unknown, "theta_c_deg = 30\n[disks]\ncuont = 10\n").unwrap();
    fails_with(
        &["--scene", unknown.to_str().unwrap()],
        "unknown field `cuont`",
    );
    let range = d.join("range.toml");
    std::fs::write(&range, "[box]\nwidth_d = 0.5\n").unwrap();
    fails_with(&["--scene", range.to_str().unwrap()], "box.width_d");
    let nan = d.join("nan.toml");
    std::fs::write(&nan, "theta_c_deg = nan\n").unwrap();
    fails_with(&["--scene", nan.to_str().unwrap()], "theta_c_deg");
    let neg = d.join("neg.toml");
    std::fs::write(&neg, "[cd]\ndt = -0.1\n").unwrap();
    fails_with(&["--scene", neg.to_str().unwrap()], "cd.dt");
    // Flags override the file: the same bad file is fixed by a flag.
    let out = granrec(&[
        "--scene",
        range.to_str().unwrap(),
        "--width",
        "8",
        "--particles",
        "20",
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn unwritable_output_fails_before_work_and_leaves_nothing() {
    fails_with(
        &[
            "--particles",
            "10",
            "--metrics-json",
            "/nonexistent-dir/m.json",
        ],
        "cannot write output file",
    );
    let d = tmpdir("unwritable");
    // A directory is not a file.
    fails_with(
        &["--particles", "10", "--metrics-json", d.to_str().unwrap()],
        "is a directory",
    );
    // A bad value after a good path: no file appears.
    let target = d.join("m.json");
    fails_with(
        &[
            "--theta-c",
            "100",
            "--metrics-json",
            target.to_str().unwrap(),
        ],
        "theta_c_deg",
    );
    assert!(!target.exists());
    assert_eq!(
        std::fs::read_dir(&d).unwrap().count(),
        0,
        "no temporary left behind"
    );
}

#[test]
fn metrics_json_has_the_documented_fields_and_is_deterministic() {
    let d = tmpdir("json");
    let a = d.join("a.json");
    let b = d.join("b.json");
    for p in [&a, &b] {
        let out = granrec(&[
            "--theta-c",
            "40",
            "--particles",
            "300",
            "--seed",
            "4",
            "--metrics-json",
            p.to_str().unwrap(),
        ]);
        assert!(out.status.success());
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("solid fraction"),
            "table on stdout"
        );
    }
    let parse = |p: &PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (mut ja, mut jb) = (parse(&a), parse(&b));
    for key in [
        "method",
        "theta_c_deg",
        "seed",
        "particles",
        "rho",
        "z",
        "anisotropy",
        "theta1_deg",
        "p_q",
        "contacts",
        "wall_s",
    ] {
        assert!(ja.get(key).is_some(), "missing {key}");
    }
    assert_eq!(ja["method"], "ca");
    assert_eq!(ja["particles"], 300);
    assert_eq!(ja["p_q"].as_array().unwrap().len(), 7);
    let sum: f64 = ja["p_q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((sum - 1.0).abs() < 1e-12);
    // Bit-identical except the wall time.
    ja.as_object_mut().unwrap().remove("wall_s");
    jb.as_object_mut().unwrap().remove("wall_s");
    assert_eq!(ja, jb);
    // `-` writes JSON alone on stdout (the table moves to stderr).
    let out = granrec(&["--particles", "50", "--metrics-json", "-"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is pure JSON");
    assert_eq!(v["particles"], 50);
}

#[test]
fn bench_writes_its_page_tables_and_plot() {
    // `granrec bench --quick`: the suite of docs/bench.md on tiny runs.
    let dir = tmpdir("bench");
    let out = granrec(&["bench", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("bench.md")).unwrap();
    for heading in [
        "## CD accuracy against time",
        "## CA: cost per disk",
        "## CD: cost against N and box width",
        "## CD solver: Gauss–Seidel alone or with conjugate-gradient steps",
        "## Effects: what each costs",
    ] {
        assert!(md.contains(heading), "missing {heading}");
    }
    // One row per knob value of the accuracy study, the default in bold.
    let knob_rows: Vec<&str> = md
        .lines()
        .filter(|l| {
            [
                "| tolerance |",
                "| sweep cap |",
                "| time step",
                "| velocity barrier",
                "| relaxation |",
            ]
            .iter()
            .any(|k| l.starts_with(k))
        })
        .collect();
    assert_eq!(knob_rows.len(), 5 + 5 + 3 + 3 + 3, "{md}");
    let bold = knob_rows.iter().filter(|l| l.contains("**")).count();
    assert_eq!(bold, 5, "one default per knob: {md}");
    // The solver comparison at 90°: both solvers, the CG steps the default.
    let solver_rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| 90° |")).collect();
    assert_eq!(solver_rows.len(), 2, "{md}");
    assert!(
        solver_rows[1].contains("**GS + CG**") && !solver_rows[0].contains("**"),
        "{md}"
    );
    for f in [
        "accuracy.csv",
        "ca_scaling.csv",
        "cd_scaling.csv",
        "solver.csv",
        "effects.csv",
    ] {
        let csv = std::fs::read_to_string(dir.join("bench").join(f)).unwrap();
        assert!(csv.lines().count() > 2, "{f}: {csv}");
        assert!(!csv.contains("NaN,") || f == "accuracy.csv", "{f}: {csv}");
    }
    let png = std::fs::read(dir.join("bench/pareto.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // An output directory that cannot be made fails before any work.
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    fails_with(
        &[
            "bench",
            "--quick",
            "--out",
            file.join("sub").to_str().unwrap(),
        ],
        "cannot create",
    );
}

#[test]
fn solvers_bench_runs_both_solvers_resumes_and_refuses_a_foreign_csv() {
    // `granrec bench --solvers --quick`: one tiny bed, both solvers.
    let dir = tmpdir("bench-solvers");
    let d = dir.to_str().unwrap();
    let ok = |args: &[&str]| {
        let out = granrec(args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    ok(&["bench", "--solvers", "--quick", "-q", "--out", d]);
    let csv_path = dir.join("bench/solvers-quick.csv");
    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "a header and two runs: {csv}");
    assert_eq!(
        rows[0][..5],
        ["particles", "width_d", "theta_c", "seed", "solver"]
    );
    assert!(rows.iter().all(|r| r.len() == rows[0].len()), "{csv}");
    let solvers: Vec<&str> = rows[1..].iter().map(|r| r[4]).collect();
    assert_eq!(solvers, ["nlgs", "newton"]);
    for r in &rows[1..] {
        assert_eq!(r[..4], ["20", "8", "90", "1"], "{csv}");
        let cpu: f64 = r[5].parse().unwrap();
        let steps: u64 = r[6].parse().unwrap();
        assert!(cpu > 0.0 && steps > 0, "{csv}");
    }
    let md = std::fs::read_to_string(dir.join("bench/solvers-quick.md")).unwrap();
    let side: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| 20 | 8 | 90 | newton | 1 |"))
        .collect();
    assert_eq!(side.len(), 1, "the side-by-side row: {md}");
    // Its ratio is Gauss–Seidel's CPU time over Newton's, from the CSV.
    let ratio = rows[1][5].parse::<f64>().unwrap() / rows[2][5].parse::<f64>().unwrap();
    assert!(
        side[0].contains(&format!("| {ratio:.1}× |")),
        "{ratio}: {md}"
    );
    // Run again: both runs are in the CSV, so nothing runs and nothing
    // changes in it.
    ok(&["bench", "--solvers", "--quick", "-q", "--out", d]);
    assert_eq!(std::fs::read_to_string(&csv_path).unwrap(), csv);
    // `--render` rewrites the page alone, identically.
    ok(&[
        "bench",
        "--solvers",
        "--quick",
        "--render",
        "-q",
        "--out",
        d,
    ]);
    assert_eq!(
        std::fs::read_to_string(dir.join("bench/solvers-quick.md")).unwrap(),
        md
    );
    // A CSV that is not this bench's is refused, and left as it was.
    let foreign = "theta_c,rho\n40,0.5\n";
    std::fs::write(&csv_path, foreign).unwrap();
    fails_with(
        &["bench", "--solvers", "--quick", "-q", "--out", d],
        "not a results file of this version of `granrec bench --solvers`",
    );
    assert_eq!(std::fs::read_to_string(&csv_path).unwrap(), foreign);
    // The solvers' options need --solvers.
    fails_with(&["bench", "--scaling", "--out", d], "--solvers");
}

#[test]
fn statics_flag_reports_whether_the_packing_must_rearrange() {
    // `--statics`: a CA packing of 1000 disks is statically admissible at
    // 90° and not at 85° (tests/statics.rs has the physics); without the
    // flag the field is absent.
    let json = |args: &[&str]| -> serde_json::Value {
        let out = granrec(args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let at = |tc: &str| json(&["--theta-c", tc, "--statics", "--metrics-json", "-", "-q"]);
    assert_eq!(at("90")["statics"], "admissible");
    assert_eq!(at("85")["statics"], "inadmissible");
    let plain = json(&["--theta-c", "85", "--metrics-json", "-", "-q"]);
    assert!(plain.get("statics").is_none());
    let table = granrec(&["--theta-c", "85", "--statics"]);
    assert!(String::from_utf8_lossy(&table.stdout).contains("inadmissible"));
}

/// Progress bars are for a person at a terminal: with stderr a pipe, or
/// with `-q` on a terminal, nothing of them is written; on a terminal
/// (a pseudo-terminal from `script`) the bar counts the disks.
#[test]
fn progress_bars_only_on_a_terminal_and_never_with_quiet() {
    for q in [false, true] {
        let mut args = vec!["--method", "cd", "--particles", "30", "--width", "8"];
        if q {
            args.push("-q");
        }
        let out = granrec(&args);
        assert!(out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.contains("disks") && !err.contains('\r'),
            "-q {q}: {err:?}"
        );
    }
    let bin = env!("CARGO_BIN_EXE_granrec");
    let tty = |extra: &str| -> String {
        let cmd = format!("{bin} --method cd --particles 30 --width 8 {extra} >/dev/null");
        let out = Command::new("script")
            .args(["-qec", &cmd, "/dev/null"])
            .output()
            .expect("util-linux script gives the test a terminal");
        assert!(out.status.success(), "{cmd}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let shown = tty("");
    assert!(
        shown.contains("/30 disks"),
        "no bar on a terminal: {shown:?}"
    );
    let quiet = tty("-q");
    assert!(!quiet.contains("disks"), "a bar with -q: {quiet:?}");
}

/// `granrec compare` needs somewhere to record, and each method once; a bad
/// flag costs nothing and leaves no file.
#[cfg(feature = "rerun")]
#[test]
fn compare_needs_a_recording_and_each_method_once() {
    let d = tmpdir("compare");
    fails_with(&["compare", "--particles", "5"], "compare records its runs");
    let rrd = d.join("cmp.rrd");
    let rrd = rrd.to_str().unwrap();
    fails_with(
        &["compare", "--methods", "ca,cd,ca", "--save", rrd],
        "--methods: each method once",
    );
    fails_with(
        &["compare", "--theta-c", "95", "--save", rrd],
        "theta_c_deg",
    );
    assert!(
        !d.join("cmp.rrd").exists(),
        "a failed compare left a recording"
    );
}

#[test]
fn the_report_names_the_step_solver_that_ran() {
    // The default (Newton; the projection's direct phase below 12.5° only)
    // and the paper's Gauss–Seidel, as a scene selects it.
    let line = |args: &[&str]| {
        let o = granrec(args);
        assert!(o.status.success(), "{args:?}");
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .find(|l| l.contains("CD step solver"))
            .map(str::to_string)
            .unwrap_or_default()
    };
    let small = ["--method", "cd", "--particles", "8", "--width", "8"];
    let with = |extra: &[&'static str]| [&small[..], extra].concat();
    assert!(
        line(&with(&["--theta-c", "40"])).ends_with("newton, the gap projection's sweeps alone")
    );
    assert!(
        line(&with(&["--theta-c", "10"]))
            .ends_with("newton, the gap projection with its direct phase")
    );
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/recordings/cd-nlgs-theta40.toml"
    );
    assert!(line(&with(&["--scene", scene])).ends_with("nlgs (Gauss–Seidel), without CG steps"));
    assert!(line(&["--method", "ca", "--particles", "8", "--width", "8"]).is_empty());
}

/// The writing end of a pipe whose reader is gone: a reader that stopped
/// reading (`granrec … | head` once `head` is done).
fn closed_pipe() -> std::io::PipeWriter {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    writer
}

/// A reader that stops reading (`granrec … | head`) must not cost the
/// user the files the run still had to write: the table on a closed pipe
/// is dropped, the packing is written, the exit is clean (it used to be a
/// panic in `print!`, before the packing was written).
#[test]
fn a_closed_standard_output_drops_the_table_and_still_writes_the_files() {
    let d = tmpdir("closed-stdout");
    let packing = d.join("bed.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["--particles", "30", "--width", "8", "--packing-out"])
        .arg(&packing)
        .stdout(closed_pipe())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let csv = std::fs::read_to_string(&packing).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 30 + 8,
        "header, 30 disks, 8 substrate disks:\n{csv}"
    );
    // The help on a closed pipe, the same.
    let out = Command::new(env!("CARGO_BIN_EXE_granrec"))
        .arg("--help")
        .stdout(closed_pipe())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The same on standard error: with `--metrics-json -` the table goes to
/// standard error, and a closed one (`granrec … 2>&1 | head` once `head`
/// is done) used to panic in `eprint!` before the JSON and the packing were
/// written (exit 101, both lost).
#[test]
fn a_closed_standard_error_drops_the_table_and_still_writes_the_results() {
    let d = tmpdir("closed-stderr");
    let packing = d.join("bed.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["--particles", "30", "--width", "8", "--metrics-json", "-"])
        .arg("--packing-out")
        .arg(&packing)
        .stderr(closed_pipe())
        .output()
        .unwrap();
    assert!(out.status.success(), "exit {:?}", out.status);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["particles"], 30);
    let csv = std::fs::read_to_string(&packing).unwrap();
    assert_eq!(csv.lines().count(), 1 + 30 + 8, "{csv}");
    // An error message on a closed standard error: still the error's exit
    // code, not a panic's (101).
    let out = Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args(["--particles", "0"])
        .stderr(closed_pipe())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

/// The names in `d`, sorted.
fn listing(d: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_terminated_run_leaves_its_outputs_as_they_were_and_nothing_beside_them() {
    // A job runner's SIGTERM (or Ctrl-C) in the middle of a headless run:
    // the output sink's temporary file, made up front, was left behind
    // (0.3), a hidden `.granrec-…` in the user's directory. Now it is
    // removed, the file already there is untouched and the exit status is
    // 130, as after Ctrl-C.
    let d = tmpdir("terminated");
    let out = d.join("out.json");
    std::fs::write(&out, "keep\n").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_granrec"))
        .args([
            "--method",
            "cd",
            "--particles",
            "2000",
            "--theta-c",
            "5",
            "-q",
        ])
        .arg("--metrics-json")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The run has begun once its temporary file is there.
    let t0 = std::time::Instant::now();
    while listing(&d).len() < 2 {
        assert!(
            t0.elapsed().as_secs() < 60,
            "no temporary file: {:?}",
            listing(&d)
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended by itself"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(listing(&d)[0].starts_with(".granrec-"), "{:?}", listing(&d));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(listing(&d), ["out.json"]);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep\n");
}
