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

/// The paper's protocols as committed (`docs/figures/paper/`): the figures'
/// data files and `comparison.md` written from them now are the committed
/// ones, byte for byte. A change to the results, the metrics or the
/// comparison that is not regenerated fails here.
#[test]
fn comparison_and_the_figures_data_regenerate_identically_from_the_committed_results() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures/paper");
    let committed = root.join("figures");
    let out = dir("committed").join("figures");
    let inputs: Vec<PathBuf> = ["ca.jsonl", "cd.jsonl", "ca-floor.jsonl", "ca-statics.jsonl"]
        .iter()
        .map(|f| root.join(f))
        .collect();
    figures(
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &out,
    );
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&committed), names(&out), "the same files");
    let mut compared = 0;
    for n in names(&out) {
        if n.ends_with(".png") {
            continue;
        }
        let (a, b) = (
            std::fs::read(committed.join(&n)).unwrap(),
            std::fs::read(out.join(&n)).unwrap(),
        );
        assert!(
            a == b,
            "{n} differs from the committed one: run the command in docs/figures/paper/README.md"
        );
        compared += 1;
    }
    assert!(compared > 10, "only {compared} data files compared");
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert!(
        md.contains("`ca.jsonl`, `cd.jsonl`, `ca-floor.jsonl`, `ca-statics.jsonl`"),
        "{md}"
    );
}

/// A hand-made results file: `method` at the given (θc, ρ), two seeds each
/// ±0.001 around ρ.
fn results(path: &Path, groups: &[(&str, f64, f64)]) {
    let mut text = String::new();
    let mut i = 0;
    for &(method, t, rho) in groups {
        for seed in 0..2 {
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
    // CA at 40° and 60°: ρ(50°) interpolates to 0.45, the paper's value.
    // CD at 45° and 55°: ρ(50°) = 0.61, within 0.02 of the paper's 0.60.
    results(
        &p,
        &[
            ("ca", 40.0, 0.50),
            ("ca", 60.0, 0.40),
            ("cd", 45.0, 0.62),
            ("cd", 55.0, 0.60),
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
            ("ca", 40.0, 0.50),
            ("ca", 60.0, 0.40),
            ("cd", 45.0, 0.67),
            ("cd", 55.0, 0.65),
        ],
    );
    let out = d.join("b");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert_eq!(verdict(&md, "CD's ρ at θc = 50°"), "**differs**", "{md}");
    assert_eq!(verdict(&md, "CA's ρ at θc = 50°"), "agrees");

    // Without CD runs, every CD claim waits.
    results(&p, &[("ca", 40.0, 0.50), ("ca", 60.0, 0.40)]);
    let out = d.join("c");
    figures(&[&p], &out);
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    assert_eq!(verdict(&md, "CD's ρ at θc = 50°"), "no data yet");
    let waits = md
        .lines()
        .filter(|l| l.ends_with("| no data yet |"))
        .count();
    assert!(waits > 20, "{waits} claims wait:\n{md}");
}
