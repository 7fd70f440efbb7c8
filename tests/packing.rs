//! Packings in and out (`--packing-out`, `--contacts-out`, `--packing-in`):
//! a packing read back is the packing written, bit for bit; the written
//! impulses balance every disk; a malformed packing file is a one-line
//! error naming its line.

mod common;

use common::{fails_with, granrec, tmpdir};
use std::path::Path;

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Runs granrec with `common` then `more` and asserts it succeeded.
fn run_ok(common: &[&str], more: &[&str]) {
    let args = [common, more].concat();
    let out = granrec(&args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Everything but wall times and the CA relaxation steps (a packing read in
/// was not deposited).
fn physics(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("ca_steps");
    v
}

fn csv_rows(p: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn a_packing_read_back_relaxes_as_the_one_deposited_in_the_run() {
    let d = tmpdir("packing-roundtrip");
    let bed = d.join("bed.csv");
    let common = [
        "--particles",
        "150",
        "--width",
        "16",
        "--seed",
        "3",
        "--theta-c",
        "40",
        "-q",
    ];
    let (direct, read) = (d.join("direct.json"), d.join("read.json"));
    let (bed_s, direct_s, read_s) = (
        bed.to_str().unwrap(),
        direct.to_str().unwrap(),
        read.to_str().unwrap(),
    );
    run_ok(&common, &["--method", "ca", "--packing-out", bed_s]);
    // ca-relax of the same seed deposits that packing itself, then relaxes it.
    run_ok(
        &common,
        &["--method", "ca-relax", "--metrics-json", direct_s],
    );
    run_ok(
        &common,
        &[
            "--method",
            "ca-relax",
            "--packing-in",
            bed_s,
            "--metrics-json",
            read_s,
        ],
    );
    let (direct, read) = (json(&direct), json(&read));
    assert!(read["cd"]["steps"].as_u64().unwrap() > 0);
    assert_eq!(physics(direct), physics(read));
}

/// With the exact (Newton) step solver: Gauss–Seidel's inexact steps let
/// the same bed creep (by millidiameters) before it counts as at rest.
#[test]
fn relaxing_a_ca_bed_at_90_degrees_moves_nothing_and_keeps_its_metrics() {
    let d = tmpdir("packing-90");
    let (bed, ca, relaxed) = (d.join("bed.csv"), d.join("ca.json"), d.join("relaxed.json"));
    let scene = d.join("newton.toml");
    std::fs::write(&scene, "[cd]\nsolver = \"newton\"\n").unwrap();
    let common = [
        "--scene",
        scene.to_str().unwrap(),
        "--particles",
        "120",
        "--width",
        "12",
        "--seed",
        "1",
        "--theta-c",
        "90",
        "-q",
    ];
    let (bed_s, ca_s, relaxed_s) = (
        bed.to_str().unwrap(),
        ca.to_str().unwrap(),
        relaxed.to_str().unwrap(),
    );
    run_ok(
        &common,
        &[
            "--method",
            "ca",
            "--packing-out",
            bed_s,
            "--metrics-json",
            ca_s,
        ],
    );
    run_ok(
        &common,
        &[
            "--method",
            "ca-relax",
            "--packing-in",
            bed_s,
            "--metrics-json",
            relaxed_s,
        ],
    );
    let (ca, relaxed) = (json(&ca), json(&relaxed));
    let r = &relaxed["relaxation"];
    assert!(
        // The gap projection's tolerance.
        r["max_displacement_d"].as_f64().unwrap() < 1e-9,
        "a disk moved {} d",
        r["max_displacement_d"]
    );
    // The packing read in is the CA packing: the same metrics, measured
    // with CA's contact tolerance before relaxation.
    for k in ["rho", "z", "anisotropy", "contacts", "p_q", "p_theta"] {
        assert_eq!(r["before"][k], ca[k], "{k}");
    }
    // After: the same packing to the displacements (≤ 1e-9 d).
    let drho = relaxed["rho"].as_f64().unwrap() - ca["rho"].as_f64().unwrap();
    assert!(drho.abs() < 1e-8, "ρ changed by {drho}");
}

#[test]
fn the_xyz_file_holds_the_csv_packing_in_its_box() {
    let d = tmpdir("packing-xyz");
    let (csv, xyz) = (d.join("bed.csv"), d.join("bed.xyz"));
    run_ok(
        &[],
        &[
            "--particles",
            "40",
            "--width",
            "8",
            "-q",
            "--packing-out",
            csv.to_str().unwrap(),
            "--packing-out",
            xyz.to_str().unwrap(),
        ],
    );
    let rows = csv_rows(&csv);
    let text = std::fs::read_to_string(&xyz).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0].parse::<usize>().unwrap(), rows.len());
    assert_eq!(rows.len(), 48, "8 substrate disks and 40 deposited");
    assert!(
        lines[1].starts_with("Lattice=\"0.08 0 0 0 "),
        "{}",
        lines[1]
    );
    assert!(lines[1].contains("Properties=id:I:1:pos:R:3:radius:R:1:fixed:I:1"));
    assert_eq!(lines.len(), rows.len() + 2);
    for (l, row) in lines[2..].iter().zip(&rows) {
        let f: Vec<&str> = l.split(' ').collect();
        assert_eq!(f, [&row[0], &row[1], &row[2], "0", &row[3], &row[4]]);
    }
}

/// The impulses written for a CD bed balance each deposited disk's weight
/// impulse `m g dt` and keep it from turning, as the run's own end-state
/// check says they do.
#[test]
fn written_contact_impulses_balance_every_deposited_disk() {
    let d = tmpdir("packing-contacts");
    let (bed, contacts, out) = (
        d.join("bed.csv"),
        d.join("contacts.csv"),
        d.join("out.json"),
    );
    run_ok(
        &[],
        &[
            "--method",
            "cd",
            "--particles",
            "40",
            "--width",
            "8",
            "--theta-c",
            "40",
            "-q",
            "--packing-out",
            bed.to_str().unwrap(),
            "--contacts-out",
            contacts.to_str().unwrap(),
            "--metrics-json",
            out.to_str().unwrap(),
        ],
    );
    let out = json(&out);
    let scene = &out["scene"];
    let r = scene["disks"]["diameter_m"].as_f64().unwrap() / 2.0;
    let m = scene["disks"]["density"].as_f64().unwrap() * std::f64::consts::PI * r * r;
    let (g, dt) = (
        scene["cd"]["gravity"].as_f64().unwrap(),
        scene["cd"]["dt"].as_f64().unwrap(),
    );
    let disks = csv_rows(&bed);
    let n = disks.len();
    let num = |s: &str| s.parse::<f64>().unwrap();
    // Net impulse (x, y) and torque on each body.
    let mut net = vec![[0.0f64; 3]; n];
    let rows = csv_rows(&contacts);
    let loaded = rows.iter().filter(|c| num(&c[5]) > 0.0).count();
    assert!(loaded >= 40, "{loaded} loaded contacts hold 40 disks");
    for c in &rows {
        let a: usize = c[0].parse().unwrap();
        let (nx, ny) = (num(&c[2]), num(&c[3]));
        let (rn, rt, mm) = (num(&c[5]), num(&c[6]), num(&c[7]));
        assert!(rn >= 0.0, "a tensile contact");
        // t = (n_y, −n_x); on a: Rn n + Rt t and torque ra Rt + M.
        let (fx, fy) = (rn * nx + rt * ny, rn * ny - rt * nx);
        let ra = num(&disks[a][3]);
        net[a][0] += fx;
        net[a][1] += fy;
        net[a][2] += ra * rt + mm;
        if c[1] != "floor" {
            let b: usize = c[1].parse().unwrap();
            net[b][0] -= fx;
            net[b][1] -= fy;
            net[b][2] += num(&disks[b][3]) * rt - mm;
        }
    }
    let w = m * g * dt;
    let mut worst: f64 = 0.0;
    for (i, disk) in disks.iter().enumerate() {
        if disk[4] == "1" {
            continue;
        }
        let f = (net[i][0].powi(2) + (net[i][1] - w).powi(2)).sqrt() / w;
        worst = worst.max(f).max((net[i][2] / (w * r)).abs());
    }
    let reported = out["cd"]["final_force_imbalance"]
        .as_f64()
        .unwrap()
        .max(out["cd"]["final_torque_imbalance"].as_f64().unwrap());
    assert!(reported < 1e-2, "the run's own end state: {reported}");
    assert!(
        worst <= 1.01 * reported + 1e-9,
        "imbalance {worst} m g, the run reports {reported}"
    );
}

#[test]
fn malformed_packing_files_are_one_line_errors_naming_the_line() {
    let d = tmpdir("packing-bad");
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let relax = |file: &str, needle: &str| {
        fails_with(
            &["--method", "ca-relax", "--width", "4", "--packing-in", file],
            needle,
        )
    };
    let ok = "x,y,r,fixed\n0.005,0.005,0.005,1\n0.015,0.005,0.005,1\n";
    // A good substrate, then one bad disk on line 4.
    for (file, line4, needle) in [
        (
            "nan.csv",
            "0.01,abc,0.005,0",
            "line 4: y `abc` is not a finite number",
        ),
        (
            "neg.csv",
            "0.01,0.02,-0.005,0",
            "line 4: radius -0.005 is not positive",
        ),
        (
            "out.csv",
            "0.5,0.02,0.005,0",
            "line 4: x = 0.5 m is outside the box",
        ),
        (
            "fields.csv",
            "0.01,0.02",
            "line 4: r `` is not a finite number",
        ),
        (
            "size.csv",
            "0.01,0.02,0.004,0",
            "line 4: radius 0.004 m is not the scene's disk radius 0.005 m",
        ),
        (
            "far.csv",
            "0.01,1e300,0.005,0",
            "line 4: y = 1e300 m is more than 1e5 diameters",
        ),
        (
            "fixed.csv",
            "0.01,0.02,0.005,maybe",
            "line 4: fixed `maybe`",
        ),
        (
            "overlap.csv",
            "0.01,0.012,0.005,0",
            "line 4: the disk overlaps the disk of line",
        ),
    ] {
        relax(&write(file, &format!("{ok}{line4}\n")), needle);
    }
    relax(
        &write("nocol.csv", "x,y,fixed\n0.005,0.005,1\n"),
        "no column `r`",
    );
    relax(
        &write("nofixed.csv", "x,y,r\n0.01,0.02,0.005\n"),
        "no fixed disk",
    );
    relax(&write("nofree.csv", ok), "no free disk");
    relax(
        d.join("missing.csv").to_str().unwrap(),
        "cannot read packing file",
    );
    let good = write("good.csv", &format!("{ok}0.01,0.0137,0.005,0\n"));
    fails_with(
        &["--method", "cd", "--packing-in", &good],
        "--packing-in needs --method ca-relax",
    );
    fails_with(
        &["--packing-out", d.join("bed.txt").to_str().unwrap()],
        "name it .csv",
    );
    let same = d.join("same.csv");
    let same = same.to_str().unwrap();
    fails_with(
        &["--packing-out", same, "--contacts-out", same],
        "is given as two outputs",
    );
}

/// Another tool's CSV: a byte-order mark, its own column order and extra
/// columns, quoted fields, comments, blank and blank-looking lines, and
/// `radius`/`true`/`false` for granrec's `r`/`1`/`0` — read as the same
/// packing as granrec's own file of those disks.
#[test]
fn another_tools_packing_csv_is_read_as_granrecs_own() {
    let d = tmpdir("packing-foreign");
    let own = d.join("own.csv");
    std::fs::write(
        &own,
        "id,x,y,r,fixed\n0,0.005,0.005,0.005,1\n1,0.015,0.005,0.005,1\n\
         2,0.025,0.005,0.005,1\n3,0.035,0.005,0.005,1\n4,0.01,0.0137,0.005,0\n",
    )
    .unwrap();
    let foreign = d.join("foreign.csv");
    std::fs::write(
        &foreign,
        "\u{feff}# exported by another tool\nRadius,Y,X,Fixed,Label\n\
         0.005,0.005,0.005,true,\"substrate, left\"\n0.005,0.005,0.015,TRUE,b\n\n   \n\
         0.005,0.005,0.025,true,c\n\"0.005\",0.005,0.035,True,d\n0.005,0.0137,0.01,false,grain\n",
    )
    .unwrap();
    let (a, b) = (d.join("a.json"), d.join("b.json"));
    for (inp, out) in [(&own, &a), (&foreign, &b)] {
        run_ok(
            &[],
            &[
                "--method",
                "ca-relax",
                "--width",
                "4",
                "-q",
                "--packing-in",
                inp.to_str().unwrap(),
                "--metrics-json",
                out.to_str().unwrap(),
            ],
        );
    }
    let (a, b) = (json(&a), json(&b));
    assert_eq!(a["contacts"], 2, "the free disk comes to rest on two");
    assert_eq!(physics(a), physics(b));
}
