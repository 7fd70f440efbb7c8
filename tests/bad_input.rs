//! Bad input never panics: generated command lines, scene files and
//! results files, run through the real binary. granrec either runs, or
//! exits non-zero with exactly one line on stderr; never a panic, a crash
//! or a hang, and a file it was given is never changed by a failed run.
//!
//! Every child runs under an address-space limit of 4 GiB (`ulimit -v`),
//! which granrec's memory check reads: absurd sizes must be refused by that
//! check with one line, and any allocation that slipped past it would abort
//! the child, which fails the test. Valid inputs are kept tiny (a few disks
//! for CD) so a few thousand cases take well under a minute.
//! `GRANREC_FUZZ_CASES=N` changes the number of cases of each property.

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use std::io::Read;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const LIMIT_BYTES: u64 = 4 << 30;
const TIMEOUT: Duration = Duration::from_secs(60);

fn cases(default: u32) -> Config {
    let n = std::env::var("GRANREC_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    Config {
        cases: n,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..Config::default()
    }
}

/// Runs granrec with `args` in `dir`; returns (exit code, stderr), failing
/// on a signal (a crash), an exit code of 101 (a panic) or a hang.
fn run(args: &[String], dir: &Path) -> Result<(i32, String), TestCaseError> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_granrec"));
    cmd.args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child.
    unsafe {
        cmd.pre_exec(|| {
            let r = libc::rlimit {
                rlim_cur: LIMIT_BYTES as libc::rlim_t,
                rlim_max: LIMIT_BYTES as libc::rlim_t,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &r) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        stderr.read_to_end(&mut s).ok();
        String::from_utf8_lossy(&s).into_owned()
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > TIMEOUT {
            child.kill().ok();
            child.wait().ok();
            return Err(TestCaseError::fail(format!(
                "{args:?}: still running after {TIMEOUT:?}"
            )));
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let err = reader.join().unwrap();
    let Some(code) = status.code() else {
        return Err(TestCaseError::fail(format!(
            "{args:?}: killed by signal {:?}: {err}",
            status.signal()
        )));
    };
    prop_assert!(!err.contains("panicked"), "{args:?}: {err}");
    prop_assert_ne!(code, 101, "{:?}: exit 101 (a panic): {}", args, err);
    if code != 0 {
        prop_assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{:?} exited {} without exactly one line: {:?}",
            args,
            code,
            err
        );
    }
    Ok((code, err))
}

fn pick(pool: &'static [&'static str]) -> impl Strategy<Value = String> {
    proptest::sample::select(pool).prop_map(String::from)
}

fn flag(name: &'static str, pool: &'static [&'static str]) -> impl Strategy<Value = Vec<String>> {
    proptest::option::of(pick(pool)).prop_map(move |v| match v {
        Some(v) => vec![name.to_string(), v],
        None => vec![],
    })
}

const THETA: &[&str] = &[
    "0", "40", "90", "90.0001", "-1", "nan", "inf", "1e-300", "abc", "",
];
// Valid counts are tiny; 100000000 is absurd for the 4 GiB limit.
const PARTICLES: &[&str] = &[
    "1",
    "3",
    "30",
    "0",
    "-5",
    "1e8",
    "100000000",
    "1000000000",
    "99999999999999999999",
    "x",
];
const WIDTH: &[&str] = &[
    "2", "8", "1.5", "0", "-1", "nan", "inf", "1e300", "10000000", "20000000", "x",
];
const SEED: &[&str] = &["0", "1", "-1", "9223372036854775807", "x"];
const METHOD: &[&str] = &["ca", "cd", "ca-relax", "bogus", ""];
const SUBSTRATE: &[&str] = &["row", "floor", "bogus"];
const JSON_OUT: &[&str] = &["m.json", "-", ".", "no/such/dir/m.json", "foreign.md"];
const SCENE_PATH: &[&str] = &["missing.toml", ".", "foreign.md"];
const JUNK: &[&str] = &["--bogus", "-q", "--statics", "extra", "--seed"];

/// CD and CA-relax get at most 3 disks (or the absurd count, refused);
/// a width of 10⁷ d only with the absurd count (a 10⁷-disk substrate is
/// valid but takes seconds).
fn tame(mut args: Vec<String>) -> Vec<String> {
    let get = |args: &[String], f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let method = get(&args, "--method").or(get(&args, "--methods"));
    let slow = method.is_some_and(|m| m.contains("cd") || m.contains("ca-relax"));
    let absurd = get(&args, "--particles").as_deref() == Some("100000000");
    for i in 0..args.len() {
        if args[i] == "--particles" && i + 1 < args.len() && slow && args[i + 1] == "30" {
            args[i + 1] = "3".into();
        }
        if args[i] == "--width" && i + 1 < args.len() && args[i + 1] == "10000000" && !absurd {
            args[i + 1] = "8".into();
        }
    }
    if !args.iter().any(|a| a == "--particles") {
        args.extend(["--particles".into(), "3".into()]);
    }
    args
}

fn run_args() -> impl Strategy<Value = Vec<String>> {
    (
        flag("--method", METHOD),
        flag("--theta-c", THETA),
        flag("--particles", PARTICLES),
        flag("--width", WIDTH),
        flag("--seed", SEED),
        flag("--substrate", SUBSTRATE),
        flag("--metrics-json", JSON_OUT),
        flag("--scene", SCENE_PATH),
        proptest::collection::vec(pick(JUNK), 0..2),
    )
        .prop_map(|(a, b, c, d, e, f, g, h, junk)| {
            let mut v: Vec<String> = [a, b, c, d, e, f, g, h].concat();
            v.extend(junk);
            tame(v)
        })
}

const ANGLES: &[&str] = &[
    "0:90:1e-300",
    "40",
    "0:90:45",
    "90:0:10",
    "0:90:0",
    "0:90",
    "a:b:c",
    "nan",
    "10,10",
    "",
    "0,,90",
];
const SEEDS: &[&str] = &[
    "1",
    "0..2",
    "0",
    "5..3",
    "0..10000000000",
    "-1",
    "x",
    "2..3",
    "..",
];
const METHODS: &[&str] = &["ca", "cd", "ca,cd", "ca,ca", "ca-relax", "x", ""];
const SHARD: &[&str] = &["0/1", "1/2", "2/2", "0/0", "x", "1/"];
const JOBS: &[&str] = &["1", "2", "0", "100000", "x"];
const OUT: &[&str] = &[
    "res.jsonl",
    "foreign.md",
    "results.jsonl",
    ".",
    "no/such/dir/r.jsonl",
];

fn sweep_args() -> impl Strategy<Value = Vec<String>> {
    (
        flag("--methods", METHODS),
        flag("--theta-c", ANGLES),
        flag("--seeds", SEEDS),
        flag("--particles", PARTICLES),
        flag("--width", WIDTH),
        flag("--shard", SHARD),
        flag("--jobs", JOBS),
        flag("--out", OUT),
    )
        .prop_map(|(a, b, c, d, e, f, g, h)| {
            // Defaults of 0:90:10 × 10 seeds are too many runs here.
            let mut v = vec!["sweep".to_string(), "-q".to_string()];
            v.extend([a, d, e, f, g, h].concat());
            v.extend(if b.is_empty() {
                vec!["--theta-c".into(), "40".into()]
            } else {
                b
            });
            v.extend(if c.is_empty() {
                vec!["--seeds".into(), "1".into()]
            } else {
                c
            });
            tame(v)
        })
}

/// A results line: valid (a hand-made record), or one of the ways a file
/// goes wrong.
const RESULT_LINES: &[&str] = &[
    r#"{"key":"0123456789abcdef0123456789abcdef","granrec_version":"t","scene":{},"method":"ca","particles":10,"width_d":8.0,"substrate":"row","theta_c_deg":40.0,"seed":0,"rho":0.5,"z":3.0,"anisotropy":0.1,"theta1_deg":30.0,"p_q":[0,0,1,0,0,0,0]}"#,
    r#"{"key":"fedcba9876543210fedcba9876543210","granrec_version":"t","scene":{},"method":"cd","particles":10,"width_d":8.0,"substrate":"row","theta_c_deg":0.0,"seed":1,"rho":0.8,"z":4.5,"anisotropy":0.1,"theta1_deg":45.0,"p_q":[0,0,0,0,1,0,0],"p_theta":[1,2,3]}"#,
    r#"{"key":"0123456789abcdef0123456789abcdef","granrec_version":"t","scene":{},"method":"ca","particles":20,"width_d":8.0,"substrate":"row","theta_c_deg":40.0,"seed":0,"rho":0.6}"#,
    r#"{"key":"0123456789abcdef0123456789abcdef","granrec_version":"t","scene":{},"theta_c_deg":"forty"}"#,
    r#"{"key":"short","granrec_version":"t","scene":{}}"#,
    r#"{"id":1}"#,
    "[1,2,3]",
    "not json",
    "",
    r#"{"anisotropy":0.5,"ba"#,
];

fn results_file() -> impl Strategy<Value = (Vec<String>, bool)> {
    (
        proptest::collection::vec(pick(RESULT_LINES), 0..5),
        any::<bool>(),
    )
}

fn write_lines(p: &Path, (lines, last_newline): &(Vec<String>, bool)) {
    let mut s = lines.join("\n");
    if *last_newline && !lines.is_empty() {
        s.push('\n');
    }
    std::fs::write(p, s).unwrap();
}

/// A scene file from valid and invalid values of every key, unknown keys
/// and plain garbage.
fn scene_file() -> impl Strategy<Value = String> {
    let top = (
        proptest::option::of(pick(&[
            "method = \"ca\"",
            "method = \"cd\"",
            "method = \"ca-relax\"",
            "method = \"bogus\"",
            "method = 1",
        ])),
        proptest::option::of(pick(&[
            "theta_c_deg = 0",
            "theta_c_deg = 40.0",
            "theta_c_deg = 90",
            "theta_c_deg = 91",
            "theta_c_deg = nan",
            "theta_c_deg = -inf",
            "theta_c_deg = \"40\"",
        ])),
    );
    let sections = proptest::collection::vec(
        pick(&[
            "[box]\nwidth_d = 8",
            "[box]\nwidth_d = 2.0",
            "[box]\nwidth_d = 1.5",
            "[box]\nwidth_d = 1e300",
            "[box]\nwidth = 8",
            "[substrate]\nkind = \"floor\"",
            "[substrate]\nkind = \"sand\"",
            "[disks]\ncount = 3",
            "[disks]\ncount = 1",
            "[disks]\ncount = 0",
            "[disks]\ncount = 100000000",
            "[disks]\ncount = 1e8",
            "[disks]\ncount = 99999999999999999999",
            "[disks]\ncount = 3\ndiameter_m = 0",
            "[disks]\ncount = 3\ndiameter_m = 1e4",
            "[disks]\ncount = 3\ndensity = nan",
            "[release]\nseed = 7",
            "[release]\nseed = -1",
            "[release]\nnext_when = \"disk-at-rest\"",
            "[release]\nnext_when = \"never\"",
            "[release]\nrest_speed = 0",
            "[release]\nmax_wait_s = -1",
            "[release]\nsettle_cap_s = 1",
            "[release]\nheight_d = 2000",
            "[effects]\nrolling_friction = false",
            "[effects]\nsliding_friction = 0.5",
            "[effects]\nsliding_friction = -1",
            "[effects]\nrestitution = 0.5",
            "[effects]\nrestitution = 2",
            "[cd]\ndt = 0.0015",
            "[cd]\ndt = 0",
            "[cd]\ndt = 0.006",
            "[cd]\ntolerance = 0.01",
            "[cd]\ntolerance = 1",
            "[cd]\nnorm = \"l2\"",
            "[cd]\nnorm = \"l7\"",
            "[cd]\nmax_sweeps = 100",
            "[cd]\nmax_sweeps = 0",
            "[cd]\nmax_sweeps = 10000000",
            "[cd]\nrelaxation = 1.5",
            "[cd]\nalert_d = 0",
            "[cd]\nkrylov = true",
            "[cd]\nshuffle = true",
            "[cd]\nvmax = 10",
            "[unknown]\nx = 1",
            "bogus_key = 1",
            "[[[",
            "= 5",
            "\u{0}\u{1}\u{ff}",
        ]),
        0..5,
    );
    (top, sections).prop_map(|((m, t), secs)| {
        let mut s = String::new();
        for l in [m, t].into_iter().flatten() {
            s += &l;
            s.push('\n');
        }
        // CD and CA-relax: at most 3 disks, whatever the file says.
        let slow = s.contains("\"cd\"") || s.contains("\"ca-relax\"");
        let mut has_count = false;
        for sec in secs {
            has_count |= sec.contains("count =");
            s += &sec;
            s.push('\n');
        }
        if !has_count {
            s += "[disks]\ncount = 3\n";
        }
        if slow {
            s = s.replace("count = 1\n", "count = 3\n");
        }
        s
    })
}

fn workdir() -> tempfile::TempDir {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("foreign.md"),
        "# Not a results file\n\nText.\n",
    )
    .unwrap();
    d
}

/// The bytes of the files a case starts with, to check a failed run left
/// them alone.
fn snapshot(d: &Path, names: &[&str]) -> Vec<(PathBuf, Option<Vec<u8>>)> {
    names
        .iter()
        .map(|n| {
            let p = d.join(n);
            let b = std::fs::read(&p).ok();
            (p, b)
        })
        .collect()
}

fn unchanged(before: &[(PathBuf, Option<Vec<u8>>)]) -> Result<(), TestCaseError> {
    for (p, b) in before {
        prop_assert_eq!(
            &std::fs::read(p).ok(),
            b,
            "{} was changed by a failed run",
            p.display()
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(cases(1200))]

    #[test]
    fn command_lines_run_or_fail_with_one_line(args in run_args()) {
        let d = workdir();
        let before = snapshot(d.path(), &["foreign.md"]);
        run(&args, d.path())?;
        // No run, failed or not, writes into a file that is not its output
        // (`--metrics-json foreign.md` names it as the output: replaced).
        let is_output = args.windows(2).any(|w| w[0] == "--metrics-json" && w[1] == "foreign.md");
        if !is_output {
            unchanged(&before)?;
        }
    }

    #[test]
    fn sweeps_run_or_fail_with_one_line(args in sweep_args(), res in results_file()) {
        let d = workdir();
        write_lines(&d.path().join("results.jsonl"), &res);
        let before = snapshot(d.path(), &["foreign.md", "results.jsonl"]);
        let (code, _) = run(&args, d.path())?;
        unchanged(&before[..1])?;
        if code != 0 {
            unchanged(&before)?;
        }
    }
}

proptest! {
    #![proptest_config(cases(600))]

    #[test]
    fn scene_files_run_or_fail_with_one_line(text in scene_file(), quiet in any::<bool>()) {
        let d = workdir();
        std::fs::write(d.path().join("s.toml"), &text).unwrap();
        let mut args = vec!["--scene".to_string(), "s.toml".to_string()];
        if quiet {
            args.push("-q".into());
        }
        let before = snapshot(d.path(), &["s.toml", "foreign.md"]);
        run(&args, d.path())?;
        unchanged(&before)?;
    }

    #[test]
    fn results_files_for_figures_and_merge_fail_with_one_line(
        a in results_file(),
        b in results_file(),
        merge in any::<bool>(),
    ) {
        let d = workdir();
        write_lines(&d.path().join("a.jsonl"), &a);
        write_lines(&d.path().join("b.jsonl"), &b);
        let before = snapshot(d.path(), &["a.jsonl", "b.jsonl", "foreign.md"]);
        let args: Vec<String> = if merge {
            ["merge", "--out", "m.jsonl", "a.jsonl", "b.jsonl"].map(String::from).to_vec()
        } else {
            ["figures", "a.jsonl", "--out", "figs"].map(String::from).to_vec()
        };
        let (code, _) = run(&args, d.path())?;
        unchanged(&before)?;
        if code != 0 {
            prop_assert!(!d.path().join("m.jsonl").exists(), "a failed merge wrote its output");
            prop_assert!(!d.path().join("figs").exists(), "failed figures wrote output");
        }
    }
}

#[test]
fn absurd_sizes_fail_fast_naming_the_flag() {
    // The issue's cases, each refused in well under a second with one line.
    let d = workdir();
    for (args, needle) in [
        (vec!["--particles", "1e8", "--width", "1e7"], "--particles"),
        (
            vec!["--particles", "100000000", "--width", "10000000"],
            "--particles",
        ),
        (
            vec![
                "--method",
                "cd",
                "--particles",
                "100000000",
                "--width",
                "10000000",
            ],
            "--particles",
        ),
        (
            vec!["sweep", "--theta-c", "0:90:1e-300", "--out", "r.jsonl"],
            "--theta-c",
        ),
        (
            vec!["sweep", "--seeds", "0..10000000000", "--out", "r.jsonl"],
            "--seeds",
        ),
        (
            vec![
                "sweep",
                "--particles",
                "100000000",
                "--width",
                "10000000",
                "--seeds",
                "1",
                "--out",
                "r.jsonl",
            ],
            "--particles",
        ),
    ] {
        let args: Vec<String> = args.into_iter().map(String::from).collect();
        let t0 = Instant::now();
        let (code, err) = run(&args, d.path()).unwrap();
        assert_ne!(code, 0, "{args:?} ran");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "{args:?} took {:?}",
            t0.elapsed()
        );
        assert!(!d.path().join("r.jsonl").exists());
    }
}
