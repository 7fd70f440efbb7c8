//! How the contact count depends on the gap below which a pair counts as a
//! contact: z and P1…P5 (mean ± standard error over seeds) of one method at
//! one critical angle, for each tolerance given in diameters. It checks the
//! metrics' tolerances (docs/choices.md, "Contact tolerances of the
//! metrics") against the packings, and the CD–CA differences at equal ρ
//! against them (docs/physics.md, "Contacts that a time step leaves open").
//! Each packing is built once and measured at every tolerance. A second
//! table splits each contact count q into supports (contacts below the
//! disk's centre) and loads (above), at the metrics' own tolerance for the
//! method.
//!   cargo run --release --example contact_tolerance -- ca|cd DISKS WIDTH_D THETA_C SEED0 SEEDS TOL_D...
use granrec::analysis::metrics::{measure, metric_contact_tol};
use granrec::analysis::stats::Stat;
use granrec::deposition::run;
use granrec::scene::{Method, Scene};
use granrec::world::bed::{Bed, Other};

/// Per deposited disk: (supports, loads), contacts below and above its
/// centre (a horizontal contact, |n_y| ≤ 1e-9, is neither).
fn supports_and_loads(bed: &Bed, tol: f64) -> Vec<(usize, usize)> {
    let mut sl = vec![(0, 0); bed.len()];
    for c in bed.contacts(tol) {
        // The normal points from b to a: b below a when it points up.
        let up = c.normal.y > 1e-9;
        let down = c.normal.y < -1e-9;
        if up {
            sl[c.a].0 += 1;
        } else if down {
            sl[c.a].1 += 1;
        }
        if let Other::Body(b) = c.b {
            if up {
                sl[b].1 += 1;
            } else if down {
                sl[b].0 += 1;
            }
        }
    }
    sl.split_off(bed.n_fixed)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: contact_tolerance ca|cd DISKS WIDTH_D THETA_C SEED0 SEEDS TOL_D...";
    anyhow::ensure!(args.len() >= 7, "{usage}");
    let method = match args[0].as_str() {
        "ca" => Method::Ca,
        "cd" => Method::Cd,
        other => anyhow::bail!("method: ca or cd, not `{other}`; {usage}"),
    };
    let a = args[1..]
        .iter()
        .map(|s| s.parse::<f64>())
        .collect::<Result<Vec<f64>, _>>()?;
    let tols = &a[5..];
    let mut s = Scene::default();
    s.method = method;
    s.disks.count = a[0] as i64;
    s.box_.width_d = a[1];
    s.theta_c_deg = a[2];
    let d = s.diameter();
    // Per tolerance, per seed: [z, P1, …, P5].
    let mut rows = vec![Vec::<[f64; 6]>::new(); tols.len()];
    let mut rho = Vec::new();
    // Per seed: the share of disks with s supports and l loads, s, l < 4.
    let mut kinds = Vec::<[[f64; 4]; 4]>::new();
    for seed in a[3] as i64..(a[3] + a[4]) as i64 {
        s.release.seed = seed;
        let out = run(&s, &mut ())?;
        rho.push(out.metrics.rho.unwrap_or(f64::NAN));
        let sl = supports_and_loads(&out.bed, metric_contact_tol(&s));
        let mut k = [[0.0; 4]; 4];
        for &(s, l) in &sl {
            k[s.min(3)][l.min(3)] += 1.0 / sl.len() as f64;
        }
        kinds.push(k);
        for (k, &tol) in tols.iter().enumerate() {
            let m = measure(&out.bed, d, tol * d);
            let p = m.p_q;
            rows[k].push([m.z, p[1], p[2], p[3], p[4], p[5]]);
        }
    }
    let rho = Stat::of(&rho);
    println!(
        "{} at θc = {}°, {} disks, {} d wide, seeds {}–{}: ρ = {:.4} ± {:.4}",
        method.name(),
        a[2],
        a[0],
        a[1],
        a[3],
        a[3] + a[4] - 1.0,
        rho.mean,
        rho.sem
    );
    if method == Method::Cd {
        // The gap a contact opens in one step of a disk rolling over it at
        // the velocity barrier: x += dt·v leaves the circle by (v dt)²/2d.
        let step = s.cd.vmax * s.cd.dt;
        println!(
            "curvature gap of one step at the barrier, (vmax dt)²/2d = {:.1e} d",
            step * step / (2.0 * d) / d
        );
    }
    println!();
    println!("| tolerance (d) | z | P1 | P2 | P3 | P4 | P5 |");
    println!("|---|---|---|---|---|---|---|");
    for (k, &tol) in tols.iter().enumerate() {
        let mut line = format!("| {tol:e} |");
        for c in 0..6 {
            let v: Vec<f64> = rows[k].iter().map(|r| r[c]).collect();
            let st = Stat::of(&v);
            line += &format!(" {:.3} ± {:.3} |", st.mean, st.sem);
        }
        println!("{line}");
    }
    println!();
    println!(
        "Share of disks by supports (rows) and loads (columns; 3: three or more), at the metrics' {:e} d:",
        metric_contact_tol(&s) / d
    );
    println!();
    println!("| supports | 0 loads | 1 | 2 | 3+ |");
    println!("|---|---|---|---|---|");
    for s in 0..4 {
        let mut line = format!("| {s}{} |", if s == 3 { "+" } else { "" });
        for l in 0..4 {
            let v: Vec<f64> = kinds.iter().map(|k| k[s][l]).collect();
            let st = Stat::of(&v);
            line += &format!(" {:.3} ± {:.3} |", st.mean, st.sem);
        }
        println!("{line}");
    }
    Ok(())
}
