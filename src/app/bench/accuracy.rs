//! The accuracy table: what each Gauss–Seidel knob costs in time and in
//! accuracy against a tight reference, and its Pareto front as a picture.

use super::*;

type Tweak = fn(&mut Scene, f64);

/// The accuracy knobs: name, scene field, values (the default among them).
pub(super) fn knobs() -> Vec<(&'static str, &'static str, Tweak, Vec<f64>)> {
    vec![
        (
            "tolerance",
            "cd.tolerance",
            |s, v| s.cd.tolerance = v,
            vec![1e-2, 1e-3, 1e-4, 1e-5, 1e-6],
        ),
        (
            "sweep cap",
            "cd.max_sweeps",
            |s, v| s.cd.max_sweeps = v as i64,
            vec![30.0, 100.0, 300.0, 1000.0, 3000.0],
        ),
        // At the paper's α = vmax/(g dt) = 1: the barrier scales with the
        // step (g·dt ≤ vmax is required, see Scene::validate).
        (
            "time step (s), α = 1",
            "cd.dt",
            |s, v| {
                s.cd.dt = v;
                s.cd.vmax = s.cd.gravity * v;
            },
            vec![0.006, 0.003, 0.0015],
        ),
        (
            "velocity barrier (m/s)",
            "cd.vmax",
            |s, v| s.cd.vmax = v,
            vec![0.3, 0.45, 0.6],
        ),
        (
            "relaxation",
            "cd.relaxation",
            |s, v| s.cd.relaxation = v,
            vec![0.6, 0.8, 1.0],
        ),
    ]
}

/// The most accurate setting: the tightest tolerance, the largest cap and
/// the smallest time step of the study, at the paper's α = 1.
pub(super) fn reference(s: &mut Scene) {
    s.cd.tolerance = 1e-6;
    s.cd.max_sweeps = 3000;
    s.cd.dt = 0.0015;
    s.cd.vmax = 0.15;
}

/// One row of the accuracy table.
#[derive(Clone, Debug)]
pub struct AccRow {
    pub knob: String,
    pub value: f64,
    pub is_default: bool,
    pub cpu_s: f64,
    pub steps: f64,
    pub sweeps_per_step: f64,
    pub unconverged: f64,
    pub law_residual: f64,
    pub force_residual: f64,
    pub overlap_d: f64,
    pub rho: f64,
    pub d_rho: f64,
    pub d_z: f64,
    pub d_a: f64,
}

pub(super) fn acc_row(
    knob: &str,
    value: f64,
    is_default: bool,
    runs: &[CdRun],
    refs: &[CdRun],
) -> AccRow {
    let f = |g: &dyn Fn(&CdRun) -> f64| mean(&runs.iter().map(g).collect::<Vec<_>>());
    let dev = |g: &dyn Fn(&Metrics) -> f64| {
        mean(
            &runs
                .iter()
                .zip(refs)
                .map(|(a, b)| (g(&a.metrics) - g(&b.metrics)).abs())
                .collect::<Vec<_>>(),
        )
    };
    AccRow {
        knob: knob.to_string(),
        value,
        is_default,
        cpu_s: f(&|r| r.cpu_s),
        steps: f(&|r| r.stats.steps as f64),
        sweeps_per_step: f(&|r| r.stats.mean_sweeps_per_step),
        unconverged: f(&|r| r.stats.unconverged_steps as f64 / r.stats.steps.max(1) as f64),
        law_residual: f(&|r| r.stats.mean_law_residual),
        force_residual: runs
            .iter()
            .map(|r| r.stats.final_force_imbalance)
            .fold(0.0, f64::max),
        overlap_d: runs.iter().map(|r| r.worst_overlap_d).fold(0.0, f64::max),
        rho: f(&|r| r.metrics.rho.unwrap_or(f64::NAN)),
        d_rho: dev(&|m| m.rho.unwrap_or(f64::NAN)),
        d_z: dev(&|m| m.z),
        d_a: dev(&|m| m.anisotropy),
    }
}

/// The CD accuracy-versus-time study. Returns its Markdown and rows.
pub(super) fn accuracy(size: &Size, out: &Path, md: &mut String) -> Result<Vec<AccRow>> {
    let base = {
        let mut s = gauss_seidel_scene();
        s.method = Method::Cd;
        s.theta_c_deg = 40.0;
        s.disks.count = size.acc_disks;
        s.box_.width_d = size.acc_width_d;
        s
    };
    let seeds: Vec<i64> = (1..=size.seeds).collect();
    let with_seed = |mut s: Scene, seed: i64| {
        s.release.seed = seed;
        s
    };
    progress("CD accuracy: reference runs");
    let mut refs = Vec::new();
    for &seed in &seeds {
        let mut s = with_seed(base.clone(), seed);
        reference(&mut s);
        refs.push(cd_run(&s)?);
    }
    let ref_rho: Vec<f64> = refs
        .iter()
        .map(|r| r.metrics.rho.unwrap_or(f64::NAN))
        .collect();
    let sigma = std_dev(&ref_rho);
    let mut rows = Vec::new();
    let default = gauss_seidel_scene();
    for (name, field, tweak, values) in knobs() {
        for v in values {
            progress(&format!("CD accuracy: {field} = {v}"));
            let mut probe = default.clone();
            tweak(&mut probe, v);
            let is_default = probe == default;
            let mut runs = Vec::new();
            for &seed in &seeds {
                let mut s = with_seed(base.clone(), seed);
                tweak(&mut s, v);
                runs.push(cd_run(&s)?);
            }
            rows.push(acc_row(name, v, is_default, &runs, &refs));
        }
    }
    let r = acc_row("reference", f64::NAN, false, &refs, &refs);
    let _ = writeln!(
        md,
        "## CD accuracy against time\n\n{} disks, width {} d, θc = 40°, seeds 1–{}; one knob \
         varied at a time around the defaults (**bold**). Reference: tolerance 1e-6, cap 3000, \
         dt 0.0015 s (vmax 0.15 m/s, α = 1): CPU {:.2} s, ρ = {:.4} (seed-to-seed σ = {:.4}: two runs whose \
         trajectories have decorrelated differ by 2σ/√π = {:.4} on average, the floor under \
         every |Δ| below). |Δ| are paired with the reference run of the same seed; law \
         residual is the mean over steps of the largest contact-law violation (g·dt), force \
         residual the largest end-state imbalance of any disk (m g); overlap the largest at \
         any release or at the end.\n",
        size.acc_disks,
        size.acc_width_d,
        size.seeds,
        r.cpu_s,
        r.rho,
        sigma,
        2.0 * sigma / std::f64::consts::PI.sqrt()
    );
    let _ = writeln!(
        md,
        "| knob | value | CPU (s) | steps | sweeps/step | unconverged steps | law residual | force residual | overlap (d) | ρ | \\|Δρ\\| | \\|Δz\\| | \\|Δa\\| |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut csv = Csv::new(&[
        "knob",
        "value",
        "default",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "unconverged_fraction",
        "law_residual",
        "force_residual",
        "overlap_d",
        "rho",
        "d_rho",
        "d_z",
        "d_a",
    ])?;
    for a in &rows {
        let b = |s: String| if a.is_default { format!("**{s}**") } else { s };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} | {:.0} | {:.1}% | {:.1e} | {:.1e} | {:.1e} | {:.4} | {:.4} | {:.3} | {:.3} |",
            a.knob,
            b(format!("{}", a.value)),
            b(format!("{:.2}", a.cpu_s)),
            a.steps,
            a.sweeps_per_step,
            100.0 * a.unconverged,
            a.law_residual,
            a.force_residual,
            a.overlap_d,
            a.rho,
            a.d_rho,
            a.d_z,
            a.d_a
        );
        csv.row([
            a.knob.to_string(),
            a.value.to_string(),
            a.is_default.to_string(),
            a.cpu_s.to_string(),
            a.steps.to_string(),
            a.sweeps_per_step.to_string(),
            a.unconverged.to_string(),
            a.law_residual.to_string(),
            a.force_residual.to_string(),
            a.overlap_d.to_string(),
            a.rho.to_string(),
            a.d_rho.to_string(),
            a.d_z.to_string(),
            a.d_a.to_string(),
        ])?;
    }
    write_file(&out.join("bench/accuracy.csv"), csv)?;
    pareto(
        &out.join("bench/pareto.png"),
        &rows,
        r.cpu_s,
        2.0 * sigma / std::f64::consts::PI.sqrt(),
    )?;
    let front = pareto_front(&rows);
    let _ = writeln!(
        md,
        "\n![CPU time against |Δρ|](bench/pareto.png)\n\nOn the Pareto front (no other setting \
         both cheaper and closer to the reference in ρ): {}.\n",
        front
            .iter()
            .map(|&i| format!("{} = {}", rows[i].knob, rows[i].value))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(rows)
}

/// Indices of the rows no other row dominates in (CPU, |Δρ|).
pub(super) fn pareto_front(rows: &[AccRow]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| {
            !rows.iter().enumerate().any(|(j, b)| {
                j != i
                    && b.cpu_s <= rows[i].cpu_s
                    && b.d_rho <= rows[i].d_rho
                    && (b.cpu_s < rows[i].cpu_s || b.d_rho < rows[i].d_rho)
            })
        })
        .collect()
}

pub(super) fn pareto(path: &Path, rows: &[AccRow], ref_cpu: f64, floor: f64) -> Result<()> {
    crate::app::figures::register_font();
    let xs = rows.iter().map(|r| r.cpu_s).chain([ref_cpu]);
    let (x0, x1) = xs.fold((f64::INFINITY, 0.0f64), |a, x| (a.0.min(x), a.1.max(x)));
    let y1 = rows.iter().map(|r| r.d_rho).fold(floor, f64::max) * 1.15 + 1e-6;
    let root = BitMapBackend::new(path, (800, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption("CD accuracy against CPU time", ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(64)
        .build_cartesian_2d(((x0 * 0.7).max(1e-4)..(x1 * 1.4)).log_scale(), 0.0..y1)?;
    c.configure_mesh()
        .x_desc("CPU time of one run (s, log)")
        .y_desc("|Δρ| from the reference")
        .label_style(("sans-serif", 14))
        .draw()?;
    c.draw_series(LineSeries::new(
        [((x0 * 0.7).max(1e-4), floor), (x1 * 1.4, floor)],
        BLACK.mix(0.4),
    ))?
    .label("decorrelated-seed floor 2σ/√π")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.4)));
    let knobs: Vec<String> = {
        let mut k: Vec<String> = rows.iter().map(|r| r.knob.clone()).collect();
        k.dedup();
        k
    };
    for (ki, k) in knobs.iter().enumerate() {
        let col = crate::app::figures::COLORS[ki % crate::app::figures::COLORS.len()];
        let pts: Vec<&AccRow> = rows.iter().filter(|r| &r.knob == k).collect();
        c.draw_series(LineSeries::new(
            pts.iter().map(|r| (r.cpu_s, r.d_rho)),
            col.stroke_width(2),
        ))?
        .label(k.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        for r in pts {
            let size = if r.is_default { 7 } else { 4 };
            c.draw_series([Circle::new((r.cpu_s, r.d_rho), size, col.filled())])?;
            c.draw_series([Text::new(
                format!("{}", r.value),
                (r.cpu_s, r.d_rho),
                ("sans-serif", 12).into_font().color(&col),
            )])?;
        }
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
