//! `comparison.md`, the paper's claims against the results: regenerated
//! identically from the committed results, and its verdicts following the
//! rule it states (agree within the paper's precision plus two standard
//! errors, interpolated between angle groups, "no data yet" without runs).

use std::path::{Path, PathBuf};
use std::process::Command;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granrec-cmp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn figures(inputs: &[&Path], out: &Path) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_granrec"));
    c.arg("figures")
        .args(inputs)
        .arg("--out")
        .arg(out)
        .arg("-q");
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Writes the figures of `inputs` (in `root`) afresh and compares every
/// data file with the committed one in `committed`, byte for byte (the
/// PNGs are checked to be there). Returns the fresh `comparison.md`.
fn regenerates_identically(root: &Path, inputs: &[&str], committed: &Path, how: &str) -> String {
    let out = dir(&format!("committed-{}", inputs.len())).join("figures");
    let inputs: Vec<PathBuf> = inputs.iter().map(|f| root.join(f)).collect();
    figures(
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &out,
    );
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| {
                !inputs
                    .iter()
                    .any(|i| i.file_name().unwrap().to_string_lossy() == *n)
            })
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(committed), names(&out), "the same files");
    let mut compared = 0;
    for n in names(&out) {
        if n.ends_with(".png") {
            continue;
        }
        let (a, b) = (
            std::fs::read(committed.join(&n)).unwrap(),
            std::fs::read(out.join(&n)).unwrap(),
        );
        assert!(a == b, "{n} differs from the committed one: run {how}");
        compared += 1;
    }
    assert!(compared > 10, "only {compared} data files compared");
    std::fs::read_to_string(out.join("comparison.md")).unwrap()
}

/// The paper's protocols as committed (`docs/figures/paper/`): the figures'
/// data files and `comparison.md` written from them now are the committed
/// ones, byte for byte. A change to the results, the metrics or the
/// comparison that is not regenerated fails here.
#[test]
fn comparison_and_the_figures_data_regenerate_identically_from_the_committed_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures/paper");
    let md = regenerates_identically(
        &root,
        &["ca.jsonl", "cd.jsonl", "ca-floor.jsonl", "ca-statics.jsonl"],
        &root.join("figures"),
        "the command in docs/figures/paper/README.md",
    );
    assert!(
        md.contains("`ca.jsonl`, `cd.jsonl`, `ca-floor.jsonl`, `ca-statics.jsonl`"),
        "{md}"
    );
}

/// The reduced-size CD/CA figures of README (`docs/figures/cd-small/`), the
/// same way: they went stale once (a rule of the comparison changed and
/// they were not rewritten), and nothing noticed.
#[test]
fn the_reduced_size_figures_regenerate_identically_from_their_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures/cd-small");
    let md = regenerates_identically(
        &root,
        &["results.jsonl"],
        &root,
        "the granrec figures command of README's reduced-size section",
    );
    assert!(md.contains("`results.jsonl`"), "{md}");
}

/// A hand-made results file: `method` at the given (θc, ρ), two seeds each
/// ±0.001 around ρ.
fn results(path: &Path, groups: &[(&str, f64, f64)]) {
    let two: Vec<(&str, f64, f64, usize)> = groups.iter().map(|&(m, t, r)| (m, t, r, 2)).collect();
    results_of(path, &two);
}

/// [`results`] with the number of seeds of each group given.
fn results_of(path: &Path, groups: &[(&str, f64, f64, usize)]) {
    let mut text = String::new();
    let mut i = 0;
    for &(method, t, rho, seeds) in groups {
        for seed in 0..seeds {
            let v = serde_json::json!({
                "key": format!("{i:032x}"),
                "granrec_version": "test",
                "scene": {},
                "index": i,
                "method": method,
                "particles": 100,
                "width_d": 10.0,
                "substrate": "row",
                "theta_c_deg": t,
                "seed": seed,
                "rho": rho + if seed == 0 { 0.001 } else { -0.001 },
                "z": 2.5,
                "anisotropy": 0.5,
                "theta1_deg": 30.0,
                "p_q": [0.0, 0.1, 0.5, 0.3, 0.1, 0.0, 0.0],
            });
            text += &(v.to_string() + "\n");
            i += 1;
        }
    }
    std::fs::write(path, text).unwrap();
}

/// The verdict of the row whose claim column is `claim`.
fn verdict(md: &str, claim: &str) -> String {
    let line = md
        .lines()
        .find(|l| l.split(" | ").nth(1) == Some(claim))
        .unwrap_or_else(|| panic!("no row {claim:?} in\n{md}"));
    line.trim_end_matches(" |")
        .rsplit(" | ")
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn a_claim_agrees_differs_or_waits_by_the_stated_rule() {
    let d = dir("rule");
    let p = d.join("res.jsonl");
    // CA at 49° and 51°: ρ(50°) interpolates to 0.45, the paper's value.
    // CD at 49.5° and 51.75° (the paper's grid): ρ(50°) = 0.61 − 0.02/9,
    // within 0.02 of the paper's 0.60.
    results(
        &p,
        &[
            ("ca", 49.0, 0.46),
            ("ca", 51.0, 0.44),
            ("cd", 49.5, 0.61),
            ("cd", 51.75, 0.59),
        ],
    );
    let out = d.join("a");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert_eq!(verdict(&md, "CA's ρ at θc = 50°"), "agrees", "{md}");
    assert!(md.contains("| 0.450 ± 0.001 |"), "{md}");
    assert_eq!(verdict(&md, "CD's ρ at θc = 50°"), "agrees", "{md}");
    // No run at θc = 0: the lattice claim waits, it is not judged.
    assert_eq!(
        verdict(
            &md,
            "CA at θc = 0 on the contiguous row: the triangular lattice"
        ),
        "no data yet"
    );
    // Fig. 2's monotone decrease is a claim over 0–90°: with two angles
    // it waits.
    assert_eq!(verdict(&md, "CA's ρ(θc) from 0° to 90°"), "no data yet");

    // CD 0.05 denser at 50° than the paper and its precision allow.
    results(
        &p,
        &[
            ("ca", 49.0, 0.46),
            ("ca", 51.0, 0.44),
            ("cd", 49.5, 0.66),
            ("cd", 51.75, 0.64),
        ],
    );
    let out = d.join("b");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    // A difference whose reason is known carries it after the verdict.
    let v = verdict(&md, "CD's ρ at θc = 50°");
    assert!(v.starts_with("**differs** ("), "{v}\n{md}");
    assert_eq!(verdict(&md, "CA's ρ at θc = 50°"), "agrees");

    // Groups 20° apart are not interpolated across: the claim waits.
    results(
        &p,
        &[
            ("ca", 40.0, 0.50),
            ("ca", 60.0, 0.40),
            ("cd", 49.5, 0.61),
            ("cd", 51.75, 0.59),
        ],
    );
    let out = d.join("c");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert_eq!(verdict(&md, "CA's ρ at θc = 50°"), "no data yet", "{md}");

    // A group of one run has no standard error: it enters no claim. CD's
    // 51.75° group, 0.05 too dense with two runs (the case above), waits
    // with one, and so does the claim it brackets.
    results_of(
        &p,
        &[
            ("ca", 49.0, 0.46, 2),
            ("ca", 51.0, 0.44, 2),
            ("cd", 49.5, 0.66, 2),
            ("cd", 51.75, 0.64, 1),
        ],
    );
    let out = d.join("single");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert_eq!(verdict(&md, "CD's ρ at θc = 50°"), "no data yet", "{md}");
    assert_eq!(verdict(&md, "CA's ρ at θc = 50°"), "agrees");
    // Its run still counts among the runs and their time.
    assert!(md.contains("- CD: 3 runs at 2 angles"), "{md}");

    // Without CD runs, every claim that involves CD waits.
    results(&p, &[("ca", 49.0, 0.46), ("ca", 51.0, 0.44)]);
    let out = d.join("d");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    let cd_rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| §") || l.starts_with("| Fig"))
        .filter(|l| l.split(" | ").nth(1).is_some_and(|c| c.contains("CD")))
        .collect();
    assert!(cd_rows.len() > 15, "{md}");
    for r in cd_rows {
        assert!(
            r.ends_with("| no data yet |"),
            "a CD claim judged without CD runs: {r}"
        );
    }
}

/// A sign claim is judged by its significant differences: CD denser than
/// CA by 0.02 (seeds ±0.001) at every angle over 0–90° agrees; one angle
/// where it is 0.02 lighter makes it differ; differences within two
/// standard errors at most angles leave it unresolved.
#[test]
fn a_sign_claim_agrees_only_on_significant_differences() {
    let d = dir("signs");
    let p = d.join("res.jsonl");
    let grid: Vec<f64> = (0..=40).map(|i| 2.25 * i as f64).collect();
    let ca_rho = |t: f64| 0.9 - 0.005 * t;
    let run = |cd_gap: &dyn Fn(f64) -> f64, name: &str| -> String {
        let mut g: Vec<(&str, f64, f64)> = Vec::new();
        for &t in &grid {
            g.push(("ca", t, ca_rho(t)));
            g.push(("cd", t, ca_rho(t) + cd_gap(t)));
        }
        results(&p, &g);
        let out = d.join(name);
        figures(&[&p], &out);
        std::fs::read_to_string(out.join("comparison.md")).unwrap()
    };
    let claim = "ρ_CD − ρ_CA for 0 < θc < 90°";
    let md = run(&|_| 0.02, "denser");
    assert_eq!(verdict(&md, claim), "agrees", "{md}");
    let md = run(&|t| if t == 45.0 { -0.02 } else { 0.02 }, "one-lighter");
    assert_eq!(verdict(&md, claim), "**differs**", "{md}");
    let md = run(&|t| if t < 80.0 { 0.0005 } else { 0.02 }, "unresolved");
    assert_eq!(verdict(&md, claim), "not resolved (within 2 sem)", "{md}");
}
