//! Sweeps as a researcher runs them: killed and resumed, sharded and merged,
//! and refusing bad arguments with one line.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granrec"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granrec-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Compares two results files line by line, naming the first difference.
fn same(a: &[Value], b: &[Value], what: &str) {
    assert_eq!(
        a.len(),
        b.len(),
        "{what}: {} lines against {}",
        a.len(),
        b.len()
    );
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        if x != y {
            let keys: Vec<&String> = x
                .as_object()
                .unwrap()
                .keys()
                .filter(|k| x[k.as_str()] != y[k.as_str()])
                .collect();
            panic!("{what}: line {i} differs in {keys:?}");
        }
    }
}

/// The lines of a results file with the per-run wall time removed (the one
/// field that legitimately differs between two computations of a run).
fn content(p: &Path) -> Vec<Value> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("wall_s");
            v
        })
        .collect()
}

const ARGS: [&str; 8] = [
    "sweep",
    "--theta-c",
    "0:90:5",
    "--seeds",
    "8",
    "--particles",
    "4000",
    "-q",
];

fn sweep(out: &Path, extra: &[&str]) {
    let o = bin()
        .args(ARGS)
        .args(["--out", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_sweep_killed_midway_and_resumed_equals_an_uninterrupted_one() {
    // Runs slow enough (30 000-disk CA beds, tens of ms each, 60 runs on one
    // worker) that the sweep is still writing when it is killed: the kill
    // comes once 10 lines are there, and the test checks the sweep was
    // still running and had not written every run.
    let args = [
        "sweep",
        "--theta-c",
        "0:90:10",
        "--seeds",
        "6",
        "--particles",
        "30000",
        "-q",
    ];
    let d = dir("resume");
    let whole = d.join("whole.jsonl");
    let o = bin()
        .args(args)
        .args(["--out", whole.to_str().unwrap(), "--jobs", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = content(&whole);
    assert_eq!(want.len(), 10 * 6);
    // Kill a sweep once it has written 10 lines (SIGKILL: no clean-up).
    let part = d.join("part.jsonl");
    let mut child = bin()
        .args(args)
        .args(["--out", part.to_str().unwrap(), "--jobs", "1"])
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&part)
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < 10
    {
        assert!(t0.elapsed().as_secs() < 120, "no 10 lines in 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sweep finished before it could be killed"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let before = std::fs::read_to_string(&part).unwrap();
    // (Should the kill have torn a line itself, replace that tear by ours.)
    let before = &before[..before.rfind('\n').map_or(0, |i| i + 1)];
    let n_before = before.lines().count();
    assert!(
        n_before >= 10 && n_before < want.len(),
        "killed midway: {n_before} lines"
    );
    // And tear its last line, as a kill during a write would.
    std::fs::write(&part, format!("{before}{{\"anisotropy\":0.5,\"band")).unwrap();
    let o = bin()
        .args(args)
        .args(["--out", part.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "cut the incomplete last line {} (23 bytes)",
            n_before + 1
        )),
        "the cut is reported: {err}"
    );
    same(
        &content(&part),
        &want,
        "resumed sweep against the uninterrupted one",
    );
}

/// Runs `granrec ARGS`; returns (success, stderr).
fn granrec(args: &[&str]) -> (bool, String) {
    let o = bin().args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Asserts a refusal: non-zero exit, one line on stderr containing `needle`.
fn refused(args: &[&str], needle: &str) -> String {
    let (ok, err) = granrec(args);
    assert!(!ok, "{args:?} succeeded: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
    err
}

/// Names in a directory (to see that nothing, not even a temporary file,
/// was left beside a refused file).
fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const SMALL: [&str; 4] = ["sweep", "--width", "8", "-q"];

/// A sweep of 60-disk CA runs 8 d wide, unless `extra` sets `--particles`.
fn small_sweep(out: &Path, extra: &[&str]) -> String {
    let mut args: Vec<&str> = SMALL.to_vec();
    if !extra.contains(&"--particles") {
        args.extend(["--particles", "60"]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    let (ok, err) = granrec(&args);
    assert!(ok, "{args:?}: {err}");
    err
}

#[test]
fn a_sweep_pointed_at_a_file_that_is_not_a_results_file_leaves_it_byte_identical() {
    let d = dir("foreign");
    let readme = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("README.md", readme, "is not a granrec results file: line 1"),
        (
            "data.csv",
            b"a,b\n1,2\n".to_vec(),
            "is not a granrec results file: line 1",
        ),
        (
            "other.jsonl",
            b"{\"id\":1,\"value\":2}\n{\"id\":2,\"value\":3}\n".to_vec(),
            "no granrec run key",
        ),
        // A lone line without a newline is not taken for a torn run.
        (
            "partial.jsonl",
            b"{\"id\":1,\"val".to_vec(),
            "holds no complete run",
        ),
        (
            "binary.dat",
            vec![0u8, 159, 146, 150, b'\n', 7],
            "is not a granrec results file",
        ),
    ];
    for (name, bytes, needle) in cases {
        let p = d.join(name);
        std::fs::write(&p, &bytes).unwrap();
        let listing = names(&d);
        let mut args: Vec<&str> = SMALL.to_vec();
        args.extend([
            "--seeds",
            "1",
            "--theta-c",
            "40",
            "--out",
            p.to_str().unwrap(),
        ]);
        let err = refused(&args, needle);
        assert!(err.contains(name), "the error names the file: {err}");
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "{name} was changed");
        assert_eq!(names(&d), listing, "{name}: something was written");
    }
}

/// Rewrites every run of the results file `p` as if granrec `version`
/// had made it.
fn stamp_version(p: &Path, version: &str) {
    let ours = format!("\"granrec_version\":\"{}\"", env!("CARGO_PKG_VERSION"));
    let text = std::fs::read_to_string(p).unwrap();
    assert!(text.contains(&ours), "{text}");
    let text = text.replace(&ours, &format!("\"granrec_version\":\"{version}\""));
    std::fs::write(p, text).unwrap();
}

/// A CA sweep of one run at 40° into `d/ca.jsonl`, and one of `cd_runs`
/// into `d/cd.jsonl`.
fn two_files(d: &Path, cd_runs: &[&str]) -> (PathBuf, PathBuf) {
    let (ca, cd) = (d.join("ca.jsonl"), d.join("cd.jsonl"));
    small_sweep(&ca, &["--seeds", "1", "--theta-c", "40"]);
    small_sweep(&cd, cd_runs);
    (ca, cd)
}

/// The arguments of a small sweep of `runs` into `out`.
fn sweep_into<'a>(runs: &[&'a str], out: &'a str) -> Vec<&'a str> {
    SMALL
        .iter()
        .chain(runs)
        .chain(&["--out", out])
        .copied()
        .collect()
}

#[test]
fn a_cd_run_of_granrec_0_1_is_refused_and_a_ca_run_is_kept() {
    // granrec 0.1's CD default was Gauss–Seidel, and a key leaves defaults
    // out: its CD records' keys now name Newton runs. sweep, merge and
    // figures refuse such a file with one line and leave it as it is; CA
    // records, which no default change touched, are still read.
    let d = dir("stale-default");
    let cd_runs = [
        "--seeds",
        "1",
        "--theta-c",
        "90",
        "--particles",
        "6",
        "--methods",
        "cd",
    ];
    let (ca, cd) = two_files(&d, &cd_runs);
    for p in [&ca, &cd] {
        stamp_version(p, "0.1.0");
    }
    // The old CA run is still a run: resuming finds it done.
    let before = std::fs::read(&ca).unwrap();
    small_sweep(&ca, &["--seeds", "1", "--theta-c", "40"]);
    assert_eq!(
        std::fs::read(&ca).unwrap(),
        before,
        "the CA run was run again"
    );
    let bytes = std::fs::read(&cd).unwrap();
    let listing = names(&d);
    let out = d.join("merged.jsonl");
    let figs = d.join("figs");
    let cd_s = cd.to_str().unwrap();
    let resume = sweep_into(&cd_runs, cd_s);
    for args in [
        resume,
        vec!["merge", "--out", out.to_str().unwrap(), cd_s],
        vec!["figures", "-q", "--out", figs.to_str().unwrap(), cd_s],
    ] {
        let err = refused(&args, "line 1: a cd run of granrec 0.1.0");
        assert!(err.contains("nlgs") && err.contains("cd.jsonl"), "{err}");
        assert_eq!(
            std::fs::read(&cd).unwrap(),
            bytes,
            "{args:?} changed the file"
        );
        assert_eq!(names(&d), listing, "{args:?} wrote something");
    }
}

#[test]
fn a_sweep_refuses_to_resume_cd_runs_of_another_minor_version_but_figures_read_them() {
    // CD's defaults change only between minor versions (0.3: the
    // projection's rules), and a key leaves defaults out: a CD run of the
    // minor version before has this version's key. A CD sweep into its file
    // would take it for done, or mix the two, so it is refused, and the
    // file left as it is; `figures` still reads it, and a CA run of that
    // version resumes as done.
    let d = dir("other-minor");
    let cd_runs = [
        "--seeds",
        "1",
        "--theta-c",
        "90",
        "--particles",
        "40",
        "--methods",
        "ca,cd",
    ];
    let (ca, cd) = two_files(&d, &cd_runs);
    let (major, minor) = {
        let mut v = env!("CARGO_PKG_VERSION").split('.');
        let major: u32 = v.next().unwrap().parse().unwrap();
        (major, v.next().unwrap().parse::<u32>().unwrap())
    };
    assert!(minor >= 2, "no older minor version to stand for");
    let old = format!("{major}.{}.0", minor - 1);
    for p in [&ca, &cd] {
        stamp_version(p, &old);
    }
    let before = std::fs::read(&ca).unwrap();
    small_sweep(&ca, &["--seeds", "1", "--theta-c", "40"]);
    assert_eq!(
        std::fs::read(&ca).unwrap(),
        before,
        "the CA run was run again"
    );
    let bytes = std::fs::read(&cd).unwrap();
    let listing = names(&d);
    let cd_s = cd.to_str().unwrap();
    let resume = sweep_into(&cd_runs, cd_s);
    let err = refused(&resume, &format!("line 2: a cd run of granrec {old}"));
    assert!(err.contains("new") && err.contains("cd.jsonl"), "{err}");
    assert_eq!(
        std::fs::read(&cd).unwrap(),
        bytes,
        "the sweep changed the file"
    );
    assert_eq!(names(&d), listing, "the sweep wrote something");
    // Nor does a CD sweep of another scene mix its runs with it; a CA sweep
    // appends.
    let other_runs = [
        "--seeds",
        "1",
        "--theta-c",
        "80",
        "--particles",
        "40",
        "--methods",
        "cd",
    ];
    let other = sweep_into(&other_runs, cd_s);
    refused(&other, &format!("line 2: a cd run of granrec {old}"));
    assert_eq!(
        std::fs::read(&cd).unwrap(),
        bytes,
        "the sweep changed the file"
    );
    small_sweep(
        &cd,
        &["--seeds", "1", "--theta-c", "80", "--particles", "40"],
    );
    assert_eq!(std::fs::read_to_string(&cd).unwrap().lines().count(), 3);
    let figs = d.join("figs");
    let (ok, err) = granrec(&["figures", "-q", "--out", figs.to_str().unwrap(), cd_s]);
    assert!(ok, "figures refused the file: {err}");
}

#[test]
fn a_corrupt_line_in_the_middle_is_reported_and_nothing_is_cut() {
    let d = dir("corrupt");
    let p = d.join("res.jsonl");
    small_sweep(&p, &["--theta-c", "0,40", "--seeds", "3"]);
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().count(), 6);
    // Line 3 damaged (a disk error, a bad edit), complete lines after it.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[2] = lines[2][..lines[2].len() / 2].to_string();
    let bad = lines.join("\n") + "\n";
    std::fs::write(&p, &bad).unwrap();
    // A sweep with a run still to do, so that it would write.
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(["--theta-c", "0,40,80", "--seeds", "3"]);
    args.extend(["--out", p.to_str().unwrap()]);
    let err = refused(&args, "line 3: not a granrec run record");
    assert!(err.contains("res.jsonl"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        bad,
        "the file changed"
    );
    // Figures and merge refuse it too.
    let figs = d.join("figs");
    refused(
        &[
            "figures",
            p.to_str().unwrap(),
            "--out",
            figs.to_str().unwrap(),
        ],
        "line 3",
    );
    assert!(!figs.exists());
    refused(
        &[
            "merge",
            "--out",
            d.join("m.jsonl").to_str().unwrap(),
            p.to_str().unwrap(),
        ],
        "line 3",
    );
    assert!(!d.join("m.jsonl").exists());
}

#[test]
fn two_sweeps_sharing_a_file_both_survive_completion() {
    let d = dir("shared");
    let p = d.join("res.jsonl");
    let a = d.join("a.jsonl");
    let b = d.join("b.jsonl");
    small_sweep(&a, &["--theta-c", "0,10", "--seeds", "2"]);
    small_sweep(&b, &["--theta-c", "20", "--seeds", "3"]);
    // A, then B, then A again, on one file: each completes and rewrites it.
    small_sweep(&p, &["--theta-c", "0,10", "--seeds", "2"]);
    let err = small_sweep(&p, &["--theta-c", "20", "--seeds", "3"]);
    assert!(err.contains("4 runs of other sweeps kept"), "{err}");
    let err = small_sweep(&p, &["--theta-c", "0,10", "--seeds", "2"]);
    assert!(err.contains("4 already in"), "{err}");
    // A sweep of another size on the same file survives too.
    small_sweep(&p, &["--theta-c", "0", "--seeds", "1", "--particles", "30"]);
    let all = content(&p);
    assert_eq!(all.len(), 4 + 3 + 1);
    let mut want = content(&a);
    want.extend(content(&b));
    for v in &want {
        assert!(all.contains(v), "a run of A or B is missing: {}", v["key"]);
    }
    // The documented order: particles, width, substrate, method, θc, seed.
    let order: Vec<(i64, f64, i64)> = all
        .iter()
        .map(|v| {
            (
                v["particles"].as_i64().unwrap(),
                v["theta_c_deg"].as_f64().unwrap(),
                v["seed"].as_i64().unwrap(),
            )
        })
        .collect();
    let mut sorted = order.clone();
    sorted.sort_by(|x, y| x.partial_cmp(y).unwrap());
    assert_eq!(order, sorted);
    assert_eq!(order[0].0, 30, "the 30-disk run comes first");
}

/// A run recomputed with a statics verdict (`sweep --statics`) is the same
/// run: merge keeps one copy, the one with the verdict, whichever file
/// lists it first; figures count it once and read its verdict.
#[test]
fn a_copy_with_the_statics_verdict_is_the_same_run_and_is_kept() {
    let d = dir("richer");
    let a = d.join("a.jsonl");
    small_sweep(&a, &["--theta-c", "0,40", "--seeds", "2"]);
    let text = std::fs::read_to_string(&a).unwrap();
    let mut lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    lines[1]["statics"] = serde_json::json!("inadmissible");
    let key = lines[1]["key"].as_str().unwrap().to_string();
    let b = d.join("b.jsonl");
    std::fs::write(
        &b,
        lines
            .iter()
            .map(|v| v.to_string() + "\n")
            .collect::<String>(),
    )
    .unwrap();
    let out = d.join("merged.jsonl");
    let (ok, err) = granrec(&[
        "merge",
        "--out",
        out.to_str().unwrap(),
        a.to_str().unwrap(),
        b.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let merged = content(&out);
    assert_eq!(merged.len(), 4, "each run once");
    let kept = merged.iter().find(|r| r["key"] == key.as_str()).unwrap();
    assert_eq!(kept["statics"], "inadmissible", "the richer copy is kept");
    let figs = d.join("figs");
    let (ok, err) = granrec(&[
        "figures",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(figs.join("fig06_rho_theta.csv")).unwrap();
    assert!(
        csv.lines().skip(1).all(|l| l.ends_with(",2")),
        "two runs per group, not four:\n{csv}"
    );
}

#[test]
fn merge_refuses_two_different_runs_under_one_key() {
    let d = dir("conflict");
    let a = d.join("a.jsonl");
    small_sweep(&a, &["--theta-c", "0,40", "--seeds", "2"]);
    // The same runs with one metric changed in line 2 (key kept).
    let text = std::fs::read_to_string(&a).unwrap();
    let mut lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let key = lines[1]["key"].as_str().unwrap().to_string();
    lines[1]["rho"] = serde_json::json!(0.123);
    let b = d.join("b.jsonl");
    let changed: String = lines.iter().map(|v| v.to_string() + "\n").collect();
    std::fs::write(&b, &changed).unwrap();
    let out = d.join("merged.jsonl");
    let err = refused(
        &[
            "merge",
            "--out",
            out.to_str().unwrap(),
            a.to_str().unwrap(),
            b.to_str().unwrap(),
        ],
        "two different runs under key",
    );
    assert!(
        err.contains(&key) && err.contains("a.jsonl line 2") && err.contains("b.jsonl line 2"),
        "names the key and both files: {err}"
    );
    assert!(!out.exists(), "a refused merge writes nothing");
    // The same run twice (up to its wall time) is one run.
    let (ok, err) = granrec(&[
        "merge",
        "--out",
        out.to_str().unwrap(),
        a.to_str().unwrap(),
        a.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("4 runs") && err.contains("4 found twice"),
        "{err}"
    );
    same(&content(&out), &content(&a), "a file merged with itself");
    // An existing --out that is not an input is not overwritten.
    let before = std::fs::read(&b).unwrap();
    refused(
        &["merge", "--out", b.to_str().unwrap(), a.to_str().unwrap()],
        "exists",
    );
    assert_eq!(std::fs::read(&b).unwrap(), before);
}

#[test]
fn a_locked_results_file_is_refused_by_merge_and_sweep_and_left_byte_identical() {
    let d = dir("locked");
    let p = d.join("res.jsonl");
    let q = d.join("other.jsonl");
    small_sweep(&p, &["--theta-c", "0,40", "--seeds", "2"]);
    small_sweep(&q, &["--theta-c", "80", "--seeds", "2"]);
    let before = std::fs::read(&p).unwrap();
    let listing = names(&d);
    // The lock a running sweep holds on its --out (the same advisory lock,
    // taken here by the test instead).
    let held = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
    held.lock().unwrap();
    let (ps, qs) = (p.to_str().unwrap(), q.to_str().unwrap());
    refused(&["merge", "--out", ps, ps, qs], "is locked");
    assert_eq!(std::fs::read(&p).unwrap(), before, "merge changed the file");
    assert_eq!(names(&d), listing, "merge wrote something");
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(["--particles", "60", "--theta-c", "0,40,80", "--seeds", "2"]);
    args.extend(["--out", ps]);
    refused(&args, "is locked");
    assert_eq!(
        std::fs::read(&p).unwrap(),
        before,
        "the sweep changed the file"
    );
    assert_eq!(names(&d), listing, "the sweep wrote something");
    // Released, the merge goes through and keeps every run of both.
    drop(held);
    let (ok, err) = granrec(&["merge", "--out", ps, ps, qs]);
    assert!(ok, "{err}");
    assert_eq!(content(&p).len(), 4 + 2);
}

#[test]
fn a_sweep_whose_file_is_replaced_meanwhile_renames_over_nothing_and_keeps_its_runs() {
    // A sweep slow enough (30 000-disk CA beds, one worker) for its file to
    // be replaced while it runs, by a program that ignores the lock.
    let d = dir("replaced");
    let p = d.join("res.jsonl");
    let other = d.join("other.jsonl");
    small_sweep(&other, &["--theta-c", "80", "--seeds", "2"]);
    let theirs = std::fs::read(&other).unwrap();
    let mut child = bin()
        .args([
            "sweep",
            "--theta-c",
            "0:90:10",
            "--seeds",
            "3",
            "--particles",
            "30000",
            "-q",
            "--jobs",
            "1",
            "--out",
            p.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&p)
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < 2
    {
        assert!(t0.elapsed().as_secs() < 120, "no 2 lines in 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    std::fs::rename(&p, d.join("moved.jsonl")).unwrap();
    std::fs::write(&p, &theirs).unwrap();
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sweep finished before its file was replaced"
    );
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert_eq!(
        std::fs::read(&p).unwrap(),
        theirs,
        "the new file was replaced"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("was replaced by another process"), "{err}");
    // Every run of the sweep, in the file the error names.
    let keep = d.join(format!("res.jsonl.sweep-{pid}"));
    assert!(err.contains(keep.to_str().unwrap()), "{err}");
    assert_eq!(content(&keep).len(), 10 * 3);
}

#[test]
fn a_last_run_without_its_newline_is_kept_by_sweep_merge_and_figures() {
    let d = dir("no-newline");
    let full = d.join("full.jsonl");
    small_sweep(&full, &["--theta-c", "0,40", "--seeds", "2"]);
    let text = std::fs::read_to_string(&full).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    // The same file without its final newline (an editor, `head -c`).
    let bare = d.join("bare.jsonl");
    std::fs::write(&bare, text.strip_suffix('\n').unwrap()).unwrap();
    // Figures count the last run: the same tables as from the whole file.
    let figs = |res: &Path, out: &str| {
        let o = d.join(out);
        let (ok, err) = granrec(&[
            "figures",
            res.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        std::fs::read_to_string(o.join("fig06_rho_theta.csv")).unwrap()
    };
    assert_eq!(
        figs(&bare, "figs-bare"),
        figs(&full, "figs-full"),
        "figures left out the last run"
    );
    // Merge keeps it and ends it with a newline.
    let m = d.join("merged.jsonl");
    let (ok, err) = granrec(&[
        "merge",
        "--out",
        m.to_str().unwrap(),
        bare.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(err.contains("4 runs") && !err.contains("left out"), "{err}");
    assert_eq!(std::fs::read_to_string(&m).unwrap(), text);
    // A resumed sweep neither cuts nor recomputes it, and it survives the
    // canonical rewrite byte for byte (its wall time included).
    let err = small_sweep(&bare, &["--theta-c", "0,40,80", "--seeds", "2"]);
    assert!(!err.contains("cut"), "{err}");
    assert!(
        err.contains("4 already in") && err.contains("line 4) had no final newline"),
        "{err}"
    );
    let after = std::fs::read_to_string(&bare).unwrap();
    assert!(after.ends_with('\n'));
    let after: Vec<&str> = after.lines().collect();
    assert_eq!(after.len(), 6);
    for l in &lines {
        assert!(after.contains(l), "a run was lost or recomputed: {l}");
    }
}

/// `granrec ARGS` in a process that may write files of at most `limit`
/// bytes (RLIMIT_FSIZE, SIGXFSZ ignored): a write past it fails with EFBIG
/// after writing what fits, as on a full disk. Returns (success, stderr).
#[cfg(unix)]
fn granrec_with_file_size_limit(args: &[&str], limit: u64) -> (bool, String) {
    use std::os::unix::process::CommandExt;
    let mut cmd = bin();
    cmd.args(args);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            let lim = libc::rlimit {
                rlim_cur: limit as libc::rlim_t,
                rlim_max: limit as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let o = cmd.output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[cfg(unix)]
#[test]
fn a_write_that_fails_midway_leaves_the_results_file_as_it_was() {
    let d = dir("full-disk");
    let p = d.join("res.jsonl");
    let ps = p.to_str().unwrap();
    small_sweep(&p, &["--theta-c", "0,40", "--seeds", "2"]);
    let before = std::fs::read(&p).unwrap();
    let listing = names(&d);
    // Room for 100 more bytes: the next run's line (longer) is cut short.
    let limit = before.len() as u64 + 100;
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(["--particles", "60", "--theta-c", "0,40,80", "--seeds", "2"]);
    args.extend(["--out", ps]);
    let (ok, err) = granrec_with_file_size_limit(&args, limit);
    assert!(!ok, "the sweep succeeded past the limit: {err}");
    assert_eq!(
        std::fs::read(&p).unwrap().len(),
        before.len(),
        "the failed append left bytes behind"
    );
    assert_eq!(std::fs::read(&p).unwrap(), before);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("the partial line was removed"), "{err}");
    assert_eq!(names(&d), listing);
    // The file resumes as if nothing happened.
    let err = small_sweep(&p, &["--theta-c", "0,40,80", "--seeds", "2"]);
    assert!(
        err.contains("4 already in") && !err.contains("cut"),
        "{err}"
    );
    assert_eq!(content(&p).len(), 6);
    // The atomic rewrite of a merge that cannot write its temporary file
    // fails before its rename: the file it would replace is untouched.
    let before = std::fs::read(&p).unwrap();
    let listing = names(&d);
    let (ok, err) = granrec_with_file_size_limit(&["merge", "--out", ps, ps], 100);
    assert!(!ok, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert_eq!(std::fs::read(&p).unwrap(), before);
    assert_eq!(names(&d), listing, "a temporary file was left");
}

#[test]
fn figures_refuse_to_average_runs_of_different_sizes() {
    let d = dir("mixed");
    let p = d.join("res.jsonl");
    small_sweep(&p, &["--theta-c", "0,45,90", "--seeds", "2"]);
    small_sweep(
        &p,
        &["--theta-c", "0,45,90", "--seeds", "2", "--particles", "30"],
    );
    let figs = d.join("figs");
    let err = refused(
        &[
            "figures",
            p.to_str().unwrap(),
            "--out",
            figs.to_str().unwrap(),
        ],
        "mix runs of different configurations",
    );
    assert!(
        err.contains("30 disks, 8.0 d wide") && err.contains("60 disks, 8.0 d wide"),
        "{err}"
    );
    assert!(!figs.exists(), "nothing written");
    // Of one size but another substrate: kept apart, each its own series
    // (the steepest descent on a floor beside the row's lattice), never
    // averaged together.
    let q = d.join("sub.jsonl");
    small_sweep(&q, &["--theta-c", "0,45", "--seeds", "1"]);
    small_sweep(
        &q,
        &["--theta-c", "0,45", "--seeds", "1", "--substrate", "floor"],
    );
    let (ok, err) = granrec(&[
        "figures",
        q.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let runs = content(&q);
    let csv = std::fs::read_to_string(figs.join("fig06_rho_theta.csv")).unwrap();
    for (sub, name) in [("row", "ca"), ("floor", "ca floor")] {
        let rho0 = runs
            .iter()
            .find(|r| r["substrate"] == sub && r["theta_c_deg"] == 0.0)
            .unwrap()["rho"]
            .as_f64()
            .unwrap();
        let row = format!("{name},0,{rho0},");
        assert!(csv.contains(&row), "no row {row:?} in\n{csv}");
    }
}

#[test]
fn shards_merged_equal_the_unsharded_sweep() {
    let d = dir("shards");
    let whole = d.join("whole.jsonl");
    sweep(&whole, &[]);
    let mut shards = Vec::new();
    for i in 0..3 {
        let p = d.join(format!("shard{i}.jsonl"));
        sweep(&p, &["--shard", &format!("{i}/3")]);
        shards.push(p);
    }
    let merged = d.join("merged.jsonl");
    let o = bin()
        .args(["merge", "--out", merged.to_str().unwrap()])
        .args(&shards)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same(
        &content(&merged),
        &content(&whole),
        "merged shards against the unsharded sweep",
    );
    // Each shard holds a third of the runs, none twice.
    let sizes: Vec<usize> = shards.iter().map(|p| content(p).len()).collect();
    assert_eq!(sizes.iter().sum::<usize>(), 19 * 8);
}

#[test]
fn bad_sweep_arguments_fail_with_one_line() {
    let d = dir("bad");
    let out = d.join("x.jsonl");
    for (args, needle) in [
        (vec!["--theta-c", "50:10:5"], "empty range"),
        (vec!["--theta-c", "0:100:10"], "outside [0, 90]"),
        (vec!["--theta-c", "0:90:0"], "must be positive"),
        (vec!["--seeds", "0"], "no seed"),
        (vec!["--seeds", "5..5"], "no seed"),
        (vec!["--shard", "2/2"], "--shard"),
        (vec!["--shard", "one/two"], "--shard"),
        (vec!["--particles", "0"], "disks.count"),
        // Absurd sizes are refused before anything is allocated.
        (vec!["--theta-c", "0:90:1e-300"], "--theta-c"),
        (vec!["--seeds", "0..10000000000"], "--seeds"),
        (vec!["--seeds", "7..3"], "reversed"),
        (vec!["--theta-c", "10,10"], "twice"),
        (vec!["--methods", "ca,ca", "--theta-c", "10"], "twice"),
        (vec!["--jobs", "100000"], "--jobs"),
        (
            vec![
                "--methods",
                "cd",
                "--particles",
                "100000000",
                "--width",
                "10000000",
            ],
            "--particles",
        ),
    ] {
        let o = bin()
            .arg("sweep")
            .args(&args)
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!out.exists(), "a refused sweep writes nothing");
    let o = bin()
        .args([
            "merge",
            "--out",
            out.to_str().unwrap(),
            d.join("missing.jsonl").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such file"));
}

#[test]
fn figures_of_a_sweep_at_one_angle_write_every_file_and_say_where_no_curve_can_be_drawn() {
    // A sweep's first runs may all be at one angle: no curve along ρ exists
    // then. Fig. 14 stopped the whole command with "no data" after writing
    // the figures before it; it now says so in its picture, as Fig. 15 does.
    let d = dir("figures-one-angle");
    let res = d.join("res.jsonl");
    small_sweep(
        &res,
        &["--theta-c", "40", "--seeds", "2", "--particles", "40"],
    );
    let figs = d.join("figs");
    let (ok, err) = granrec(&[
        "figures",
        res.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
        "-q",
    ]);
    assert!(ok, "{err}");
    for n in ["fig06_rho_theta", "fig11_z_rho", "fig14_pq_rho"] {
        let png = std::fs::read(figs.join(format!("{n}.png")))
            .unwrap_or_else(|_| panic!("{n}.png missing"));
        assert!(png.starts_with(b"\x89PNG"), "{n}.png is not a PNG");
        let csv = std::fs::read_to_string(figs.join(format!("{n}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), 2, "{n}.csv: one group\n{csv}");
    }
    assert!(figs.join("comparison.md").exists());
}

#[test]
fn figures_of_a_small_sweep_writes_every_png_and_csv() {
    let d = dir("figures");
    let res = d.join("res.jsonl");
    let o = bin()
        .args([
            "sweep",
            "--methods",
            "ca,cd",
            "--theta-c",
            "0,45,90",
            "--seeds",
            "2",
            "--particles",
            "40",
            "--width",
            "8",
            "-q",
        ])
        .args(["--out", res.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let figs = d.join("figs");
    let o = bin()
        .args([
            "figures",
            res.to_str().unwrap(),
            "--out",
            figs.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let names = [
        "fig02_rho_theta_ca",
        "fig06_rho_theta",
        "fig07_z_theta",
        "fig08_a_theta",
        "fig09_p_theta_polar",
        "fig10_theta1_theta",
        "fig11_z_rho",
        "fig12_a_rho",
        "fig13_theta1_rho",
        "fig14_pq_rho",
        "fig15_connectivity_rho5",
        "fig15_connectivity_rho7",
        "fig15_connectivity_rho8",
    ];
    for n in names {
        let png = std::fs::read(figs.join(format!("{n}.png")))
            .unwrap_or_else(|_| panic!("{n}.png missing"));
        assert!(
            png.len() > 1000 && png.starts_with(b"\x89PNG"),
            "{n}.png is not a PNG"
        );
        let csv = std::fs::read_to_string(figs.join(format!("{n}.csv")))
            .unwrap_or_else(|_| panic!("{n}.csv missing"));
        if let Some(rho) = n.strip_prefix("fig15_connectivity_rho") {
            // A panel has a row per method whose ρ(θc) reaches its ρ, at
            // that ρ (none may: `fig15_interpolates_…` checks the values).
            let want: f64 = rho.parse::<f64>().unwrap() / 10.0;
            assert!(
                csv.starts_with("method,rho,theta_c_from,theta_c_to,"),
                "{n}.csv"
            );
            for row in csv.lines().skip(1) {
                let r: f64 = row.split(',').nth(1).unwrap().parse().unwrap();
                assert_eq!(r, want, "{n}.csv: {row}");
            }
        } else {
            assert!(csv.lines().count() >= 2, "{n}.csv has no data");
        }
    }
    // Both methods appear in the comparison figure's data.
    let f6 = std::fs::read_to_string(figs.join("fig06_rho_theta.csv")).unwrap();
    assert!(f6.lines().any(|l| l.starts_with("ca,")) && f6.lines().any(|l| l.starts_with("cd,")));
    // Each regime boundary is null or a ρ inside the range of the data.
    let rhos: Vec<f64> = f6
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let (lo, hi) = rhos
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &r| {
            (a.0.min(r), a.1.max(r))
        });
    // regimes.json holds one set per series, both methods' here.
    let regimes: Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("regimes.json")).unwrap()).unwrap();
    let series = regimes.as_object().expect("regimes.json is an object");
    assert_eq!(series.keys().collect::<Vec<_>>(), ["ca", "cd"], "{regimes}");
    for (name, set) in series {
        for k in [
            "chaining_to_branching",
            "branching_to_piling",
            "z_reaches_4",
        ] {
            match &set[k] {
                Value::Null => {}
                Value::Number(n) => {
                    let x = n.as_f64().unwrap();
                    assert!(
                        lo < x && x < hi,
                        "{name}: {k} = {x} outside the data's ρ [{lo}, {hi}]"
                    );
                }
                v => panic!("{name}: {k} = {v} is neither null nor a number"),
            }
        }
    }
    // A missing results file is one line and no output.
    let o = bin()
        .args([
            "figures",
            d.join("none.jsonl").to_str().unwrap(),
            "--out",
            d.join("x").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stderr)
            .trim_end()
            .lines()
            .count(),
        1
    );
    assert!(!d.join("x").exists());
}

/// A results file made by hand: CA groups `(θc, ρ, z, largest q, seeds)`.
fn regime_results(path: &Path, groups: &[(f64, f64, f64, usize, usize)]) {
    let mut text = String::new();
    let mut i = 0;
    for &(t, rho, z, q, seeds) in groups {
        for seed in 0..seeds {
            let mut p_q = vec![0.05; 7];
            p_q[q] = 0.7;
            let v = serde_json::json!({
                "key": format!("{i:032x}"),
                "granrec_version": "test",
                "scene": {},
                "index": i,
                "method": "ca",
                "particles": 100,
                "width_d": 10.0,
                "substrate": "row",
                "theta_c_deg": t,
                "seed": seed,
                // ±0.001 around the mean over two seeds.
                "rho": rho + if seed == 0 { 0.001 } else { -0.001 },
                "z": z,
                "anisotropy": 0.3,
                "theta1_deg": 30.0,
                "p_q": p_q,
                "p_theta": vec![0.5; 36],
            });
            text += &(v.to_string() + "\n");
            i += 1;
        }
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn regimes_are_read_off_where_the_largest_p_q_and_z_cross() {
    // Four angles 2° apart of known ρ, z and P_q: the largest P_q is at
    // q = 2, 3, 4, 4 and z crosses 4 between the last two, so the
    // boundaries are the midpoints 0.575, 0.7 and 0.8 (each could come out
    // null, misplaced or swapped).
    let d = dir("regimes");
    let p = d.join("res.jsonl");
    let mut groups = vec![
        (10.0, 0.85, 4.2, 4, 2),
        (12.0, 0.75, 3.9, 4, 2),
        (14.0, 0.65, 3.5, 3, 2),
        (16.0, 0.5, 3.0, 2, 2),
    ];
    let read = |groups: &[(f64, f64, f64, usize, usize)], name: &str| {
        regime_results(&p, groups);
        let figs = d.join(name);
        let (ok, err) = granrec(&[
            "figures",
            p.to_str().unwrap(),
            "--out",
            figs.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let r: Value =
            serde_json::from_str(&std::fs::read_to_string(figs.join("regimes.json")).unwrap())
                .unwrap();
        let md = std::fs::read_to_string(figs.join("comparison.md")).unwrap();
        (r, md)
    };
    let (r, _) = read(&groups, "full");
    for (k, want) in [
        ("chaining_to_branching", 0.575),
        ("branching_to_piling", 0.7),
        ("z_reaches_4", 0.8),
    ] {
        // regimes.json: one set per series, here the only one, "ca".
        let got = r["ca"][k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} = {}", r["ca"][k]));
        assert!((got - want).abs() < 1e-12, "{k} = {got}, want {want}");
    }
    // Without the 12° group, or with a single run there (no standard
    // error: no group), the last two crossings lie between 14° and 10°
    // with no runs between: they are absent from regimes.json, not placed
    // at a midpoint 0.2 wide, and comparison.md names the bracket and
    // waits. The first crossing is untouched.
    let line = |md: &str, what: &str| -> String {
        md.lines()
            .find(|l| l.contains(what))
            .unwrap_or_else(|| panic!("no row {what}: {md}"))
            .to_string()
    };
    let hole: Vec<_> = groups.iter().copied().filter(|g| g.0 != 12.0).collect();
    groups[1].4 = 1;
    for (gs, name) in [(hole, "hole"), (groups, "single")] {
        let (r, md) = read(&gs, name);
        assert_eq!(
            r["ca"]["chaining_to_branching"].as_f64(),
            Some(0.575),
            "{name}: {r}"
        );
        assert!(r["ca"]["branching_to_piling"].is_null(), "{name}: {r}");
        assert!(r["ca"]["z_reaches_4"].is_null(), "{name}: {r}");
        let row = line(&md, "CA: largest P_q passes from P3 to P4");
        assert!(
            row.contains("between ρ = 0.650 (14°) and 0.850 (10°), not located")
                && row.ends_with("| no data yet |"),
            "{name}: {row}"
        );
        let row = line(&md, "CA: z reaches 4");
        assert!(
            row.contains("not located") && row.ends_with("| no data yet |"),
            "{name}: {row}"
        );
        let row = line(&md, "CA: largest P_q passes from P2 to P3");
        assert!(row.contains("ρ = 0.575"), "{name}: {row}");
    }
}

/// Fig. 15 on a small CA sweep (30°, 45°, 60°: ρ about 0.63, 0.49, 0.40):
/// the panel at ρ = 0.5 is at ρ = 0.5 exactly, its P_q the linear
/// interpolation in ρ of the two groups that bracket 0.5 (recomputed here
/// from the results file); the panels at 0.7 and 0.8, which no curve
/// reaches, have no curve (not the nearest group); and a regime boundary no
/// curve crosses (z = 4, the largest P_q reaching q = 4) is null.
#[test]
fn fig15_interpolates_to_the_requested_rho_and_an_uncrossed_boundary_is_absent() {
    let d = dir("fig15");
    let res = d.join("res.jsonl");
    let (ok, err) = granrec(&[
        "sweep",
        "--methods",
        "ca",
        "--theta-c",
        "30,45,60",
        "--seeds",
        "3",
        "--particles",
        "300",
        "--width",
        "16",
        "-q",
        "--out",
        res.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // The groups, by θc: mean ρ, z and P_q over the seeds.
    // θc → the seeds' ρ, z and P_q.
    type Seeds = (Vec<f64>, Vec<f64>, Vec<[f64; 7]>);
    let mut groups: std::collections::BTreeMap<i64, Seeds> = Default::default();
    for line in std::fs::read_to_string(&res).unwrap().lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        let g = groups
            .entry(v["theta_c_deg"].as_f64().unwrap() as i64)
            .or_default();
        g.0.push(v["rho"].as_f64().unwrap());
        g.1.push(v["z"].as_f64().unwrap());
        g.2.push(std::array::from_fn(|q| v["p_q"][q].as_f64().unwrap()));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let summary: Vec<(i64, f64, f64, [f64; 7])> = groups
        .iter()
        .map(|(&t, (rho, z, pq))| {
            let p = std::array::from_fn(|q| mean(&pq.iter().map(|p| p[q]).collect::<Vec<_>>()));
            (t, mean(rho), mean(z), p)
        })
        .collect();
    let (lo, hi) = (summary[1], summary[0]); // ρ(45°) < 0.5 < ρ(30°)
    assert!(
        lo.1 < 0.5 && 0.5 < hi.1,
        "the sweep must bracket 0.5: {summary:?}"
    );
    assert!(summary.iter().all(|g| g.1 < 0.7), "{summary:?}");

    let figs = d.join("figs");
    let (ok, err) = granrec(&[
        "figures",
        res.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let rows = |name: &str| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(figs.join(name)).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let at5 = rows("fig15_connectivity_rho5.csv");
    assert_eq!(at5.len(), 1, "{at5:?}");
    let r = &at5[0];
    assert_eq!(r[0], "ca");
    assert_eq!(r[1].parse::<f64>().unwrap(), 0.5, "the panel's ρ");
    assert_eq!(
        (r[2].as_str(), r[3].as_str()),
        ("30", "45"),
        "the bracketing groups"
    );
    let t = (0.5 - hi.1) / (lo.1 - hi.1);
    for q in 0..7 {
        let want = (1.0 - t) * hi.3[q] + t * lo.3[q];
        let got: f64 = r[4 + q].parse().unwrap();
        assert!((got - want).abs() < 1e-12, "P_{q} = {got}, want {want}");
    }
    // The nearest group would have put a curve here: none reaches 0.7 or 0.8.
    for name in ["fig15_connectivity_rho7.csv", "fig15_connectivity_rho8.csv"] {
        assert!(rows(name).is_empty(), "{name}: {:?}", rows(name));
        let png = std::fs::read(figs.join(name.replace(".csv", ".png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{name}: the panel's picture");
    }
    // Uncrossed boundaries are absent.
    let regimes: Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("regimes.json")).unwrap()).unwrap();
    assert!(summary.iter().all(|g| g.2 < 4.0), "{summary:?}");
    assert!(regimes["ca"].is_object(), "{regimes}");
    assert!(regimes["ca"]["z_reaches_4"].is_null(), "{regimes}");
    let largest = |p: &[f64; 7]| (0..7).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
    assert!(summary.iter().all(|g| largest(&g.3) < 4), "{summary:?}");
    assert!(regimes["ca"]["branching_to_piling"].is_null(), "{regimes}");
}
