//! `granrec picture` (Fig. 5 as pictures): the three beds, the relaxation's
//! displacement field and its profile against depth, all or nothing.

mod common;

use common::{fails_with, granrec, tmpdir};

const FILES: [&str; 6] = [
    "fig05a_ca.png",
    "fig05b_ca_relaxed.png",
    "fig05c_cd.png",
    "fig05b_displacement.png",
    "fig05b_displacement_profile.png",
    "fig05b_displacement_profile.csv",
];

/// The profile's rows: (depth band, disks, mean, largest, moved fraction).
fn profile(dir: &std::path::Path) -> Vec<(f64, usize, f64, f64, f64)> {
    let mut r = csv::Reader::from_path(dir.join("fig05b_displacement_profile.csv")).unwrap();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let f = |k: usize| rec[k].parse::<f64>().unwrap();
            (f(0), rec[1].parse().unwrap(), f(2), f(3), f(4))
        })
        .collect()
}

/// The statics verdict of the CA packing of a scene (`--statics`).
fn ca_statics(scene: &[&str], dir: &std::path::Path) -> String {
    let json = dir.join("ca.json");
    let mut args = vec!["--method", "ca", "--statics", "-q", "--metrics-json"];
    args.push(json.to_str().unwrap());
    args.extend_from_slice(scene);
    let o = granrec(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    v["statics"].as_str().unwrap().to_string()
}

/// Draws the pictures of `scene` into `dir/fig5`; returns that directory.
fn pictures(scene: &[&str], dir: &std::path::Path) -> std::path::PathBuf {
    let out = dir.join("fig5");
    let mut args = vec!["picture", "--out", out.to_str().unwrap(), "-q"];
    args.extend_from_slice(scene);
    let o = granrec(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn pictures_of_the_three_methods_and_the_relaxation_profile() {
    let d = tmpdir("picture");
    let scene = ["--particles", "100", "--width", "8", "--theta-c", "40"];
    // The statics LP says this CA packing cannot stand under the CD laws.
    assert_eq!(ca_statics(&scene, &d), "inadmissible");
    let out = pictures(&scene, &d);
    for f in FILES {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        if f.ends_with(".png") {
            assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 1000, "{f}");
        }
    }
    let p = profile(&out);
    // Every deposited disk is in one band, bands from the surface down.
    assert_eq!(p.iter().map(|b| b.1).sum::<usize>(), 100, "{p:?}");
    assert!(p.windows(2).all(|w| w[0].0 < w[1].0), "{p:?}");
    assert!(
        p.iter().all(|b| b.2 <= b.3 && (0.0..=1.0).contains(&b.4)),
        "{p:?}"
    );
    // So the relaxation must move disks.
    assert!(p.iter().any(|b| b.4 > 0.0), "nothing moved: {p:?}");
}

/// A CA packing the statics LP finds admissible (at θc = 90°, rigid
/// rolling holds every contact where CA froze it) is left where it is.
#[test]
fn a_static_ca_packing_is_not_moved_by_the_relaxation() {
    let d = tmpdir("picture90");
    let scene = ["--particles", "60", "--width", "8", "--theta-c", "90"];
    assert_eq!(ca_statics(&scene, &d), "admissible");
    let p = profile(&pictures(&scene, &d));
    assert!(p.iter().all(|b| b.3 < 1e-3), "{p:?}");
}

#[test]
fn an_unwritable_out_is_one_line_and_writes_nothing() {
    let d = tmpdir("picture-bad");
    let file = d.join("a-file");
    std::fs::write(&file, "keep").unwrap();
    let out = file.join("fig5");
    fails_with(
        &[
            "picture",
            "--particles",
            "10",
            "--width",
            "4",
            "--out",
            out.to_str().unwrap(),
        ],
        "cannot",
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}
