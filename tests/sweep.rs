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
    let d = dir("resume");
    let whole = d.join("whole.jsonl");
    sweep(&whole, &["--jobs", "2"]);
    let want = content(&whole);
    assert_eq!(want.len(), 19 * 8);
    // Kill a sweep once it has written some lines (SIGKILL: no clean-up).
    let part = d.join("part.jsonl");
    let mut child = bin()
        .args(ARGS)
        .args(["--out", part.to_str().unwrap(), "--jobs", "1"])
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&part)
        .map(|s| s.lines().count())
        .unwrap_or(0)
        < 20
    {
        assert!(t0.elapsed().as_secs() < 60);
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = std::fs::read_to_string(&part).unwrap();
    let n_before = before.lines().count();
    assert!(
        n_before >= 20 && n_before < want.len(),
        "killed midway: {n_before} lines"
    );
    // And tear its last line, as a kill during a write would.
    std::fs::write(&part, format!("{before}{{\"anisotropy\":0.5,\"band")).unwrap();
    sweep(&part, &[]);
    same(
        &content(&part),
        &want,
        "resumed sweep against the uninterrupted one",
    );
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
        assert!(csv.lines().count() >= 2, "{n}.csv has no data");
    }
    // Both methods appear in the comparison figure's data.
    let f6 = std::fs::read_to_string(figs.join("fig06_rho_theta.csv")).unwrap();
    assert!(f6.lines().any(|l| l.starts_with("ca,")) && f6.lines().any(|l| l.starts_with("cd,")));
    let regimes: Value =
        serde_json::from_str(&std::fs::read_to_string(figs.join("regimes.json")).unwrap()).unwrap();
    assert!(regimes.get("chaining_to_branching").is_some());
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
