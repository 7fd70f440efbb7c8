//! How cost grows with size: CA depositions, and CD steps on beds of
//! growing size.

use super::*;

/// CA cost per disk against N and θc.
pub(super) fn ca_scaling(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CA: cost per disk\n\nMedian CPU time of a whole CA deposition over repeats, per \
         disk. Two shapes: a fixed 32 d box (the bed grows tall) and a box widened with N \
         (32 d per 1000 disks, so the bed keeps the height of a 1000-disk bed).\n\n\
         | N | box | θc | CPU (s) | ns / disk | relaxation steps / disk |\n|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "n",
        "width_d",
        "theta_c",
        "cpu_s",
        "ns_per_disk",
        "steps_per_disk",
    ])?;
    let mut cases = Vec::new();
    let mut n = 1000;
    while n <= size.ca_max {
        if n <= 100_000 {
            cases.push((n, 32.0, 40.0));
        }
        cases.push((n, 32.0 * n as f64 / 1000.0, 40.0));
        n *= 10;
    }
    for tc in [0.0, 15.0, 30.0, 60.0, 75.0, 90.0] {
        cases.push((10_000.min(size.ca_max), 32.0 * 10.0, tc));
    }
    cases.dedup();
    for (n, w, tc) in cases {
        progress(&format!("CA: {n} disks, width {w} d, θc = {tc}"));
        let mut s = gauss_seidel_scene();
        s.disks.count = n;
        s.box_.width_d = w;
        s.theta_c_deg = tc;
        s.validate()?;
        let reps = if n >= 1_000_000 {
            1
        } else if n >= 100_000 {
            size.repeats.min(3)
        } else {
            size.repeats.max(3)
        };
        let mut t = Vec::new();
        let mut steps = 0;
        for _ in 0..reps {
            let (res, cpu) = timed(|| deposition::deposit_ca(&s, &mut ()));
            let (bed, st) = res?;
            steps = st.steps;
            std::hint::black_box(bed);
            t.push(cpu);
        }
        let cpu = median(&t);
        let _ = writeln!(
            md,
            "| {n} | {w} d | {tc}° | {cpu:.4} | {:.0} | {:.2} |",
            cpu / n as f64 * 1e9,
            steps as f64 / n as f64
        );
        csv.row([
            n.to_string(),
            w.to_string(),
            tc.to_string(),
            cpu.to_string(),
            (cpu / n as f64 * 1e9).to_string(),
            (steps as f64 / n as f64).to_string(),
        ])?;
    }
    write_file(&out.join("bench/ca_scaling.csv"), csv)?;
    Ok(())
}

/// Per-step cost of CD on a bed of `n` disks: a CA bed relaxed by CD for
/// `steps` steps (whatever it does in them).
pub(super) fn cd_step_cost(n: i64, steps: u32) -> Result<(f64, CdStats)> {
    let mut s = gauss_seidel_scene();
    s.method = Method::CaRelax;
    s.theta_c_deg = 40.0;
    s.disks.count = n;
    s.validate()?;
    let (mut bed, _) = deposition::deposit_ca(&s, &mut ())?;
    let mut solver = Solver::new(&s, &bed);
    let mut stats = CdStats::default();
    let cap = steps as f64 * s.cd.dt - 0.5 * s.cd.dt;
    let (res, cpu) = timed(|| cd::settle(&mut solver, &mut bed, &mut stats, -1.0, cap, &mut ()));
    res.map_err(anyhow::Error::from)?;
    stats.finish();
    Ok((cpu, stats))
}

pub(super) fn cd_scaling(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CD: cost against N and box width\n\nFull CD depositions (θc = 40°, width 32 d, \
         defaults):\n\n| N | CPU (s) | steps | steps / disk | sweeps / step | contacts | visits / \
         sweep | ns / visit | CPU / step (ms) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "kind",
        "n",
        "width_d",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "contacts",
        "visits",
    ])?;
    let row =
        |md: &mut String, csv: &mut Csv, kind: &str, n: i64, w: f64, cpu: f64, st: &CdStats| {
            let visits_per_sweep = st.visits as f64 / st.sweeps.max(1) as f64;
            let _ = writeln!(
                md,
                "| {n}{} | {cpu:.2} | {} | {} | {:.0} | {:.0} | {:.0} | {:.1} | {:.3} |",
                if kind == "width" {
                    format!(" (width {w} d)")
                } else {
                    String::new()
                },
                st.steps,
                if kind == "relax-40-steps" {
                    "—".to_string()
                } else {
                    format!("{:.1}", st.steps as f64 / n as f64)
                },
                st.mean_sweeps_per_step,
                st.mean_contacts,
                visits_per_sweep,
                cpu / st.visits.max(1) as f64 * 1e9,
                cpu / st.steps.max(1) as f64 * 1e3
            );
            csv.row([
                kind.to_string(),
                n.to_string(),
                w.to_string(),
                cpu.to_string(),
                st.steps.to_string(),
                st.mean_sweeps_per_step.to_string(),
                st.mean_contacts.to_string(),
                st.visits.to_string(),
            ])
        };
    for &n in size.cd_full {
        progress(&format!("CD deposition: {n} disks"));
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.disks.count = n;
        let r = cd_run(&s)?;
        row(md, &mut csv, "deposition", n, 32.0, r.cpu_s, &r.stats)?;
    }
    let _ = writeln!(
        md,
        "\nPer-step cost on larger beds: a CA bed (θc = 40°, width 32 d) relaxed by CD for 40 \
         steps (it collapses, so most steps run to the sweep cap: this isolates the work of a \
         sweep):\n\n| N | CPU (s) | steps | steps / disk | sweeps / step | contacts | visits / \
         sweep | ns / visit | CPU / step (ms) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &n in size.cd_step_beds {
        progress(&format!("CD steps on a {n}-disk bed"));
        let (cpu, st) = cd_step_cost(n, 40)?;
        row(md, &mut csv, "relax-40-steps", n, 32.0, cpu, &st)?;
    }
    let _ = writeln!(
        md,
        "\nBox width at fixed N (full CD depositions):\n\n| N | CPU (s) | steps | steps / disk | \
         sweeps / step | contacts | visits / sweep | ns / visit | CPU / step (ms) \
         |\n|---|---|---|---|---|---|---|---|---|"
    );
    for &w in size.cd_widths {
        progress(&format!("CD deposition: width {w} d"));
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.disks.count = size.cd_width_disks;
        s.box_.width_d = w;
        let r = cd_run(&s)?;
        row(
            md,
            &mut csv,
            "width",
            size.cd_width_disks,
            w,
            r.cpu_s,
            &r.stats,
        )?;
    }
    write_file(&out.join("bench/cd_scaling.csv"), csv)?;
    Ok(())
}
