//! The CD solver table: Gauss–Seidel alone against its conjugate-gradient
//! steps, by critical angle.

use super::*;

/// Gauss–Seidel alone against Gauss–Seidel with conjugate-gradient steps,
/// over θc: cost, and ρ of CD against CA for the same release sequences.
pub(super) fn solver_choice(size: &Size, out: &Path, md: &mut String) -> Result<()> {
    let _ = writeln!(
        md,
        "\n## CD solver: Gauss–Seidel alone or with conjugate-gradient steps\n\n{} disks, width \
         {} d, seeds 1–{}, paired: the CA packing and the CD deposition of the same release \
         sequence. Gap = ρ CD − ρ CA (mean ± seed-to-seed σ). Where CA packings are statically \
         admissible (θc ≥ 89°, `granrec::analysis::statics`) an exact solver gives a gap near zero; \
         **bold**: the default for that θc (CG steps from θc = 70°).\n\n| θc | solver | CPU \
         per run (s) | steps | sweeps / step | unconverged steps | ρ CA | ρ CD | gap \
         |\n|---|---|---|---|---|---|---|---|---|",
        size.solver_disks, size.acc_width_d, size.seeds
    );
    let mut csv = Csv::new(&[
        "theta_c",
        "krylov",
        "default",
        "seed",
        "cpu_s",
        "steps",
        "sweeps_per_step",
        "unconverged_steps",
        "rho_ca",
        "rho_cd",
    ])?;
    for &tc in size.solver_angles {
        for krylov in [false, true] {
            progress(&format!("CD solver: θc = {tc}°, CG steps {krylov}"));
            let (mut cpu, mut steps, mut sweeps, mut capped) = (0.0, 0.0, 0.0, 0.0);
            let (mut ca, mut cdr, mut gaps) = (Vec::new(), Vec::new(), Vec::new());
            let mut is_default = false;
            for seed in 1..=size.seeds {
                let mut s = gauss_seidel_scene();
                s.disks.count = size.solver_disks;
                s.box_.width_d = size.acc_width_d;
                s.theta_c_deg = tc;
                s.release.seed = seed;
                s.method = Method::Ca;
                let rho_ca = deposition::run(&s, &mut ())?
                    .metrics
                    .rho
                    .unwrap_or(f64::NAN);
                s.method = Method::Cd;
                is_default = cd::CdParams::from_scene(&s).krylov == krylov;
                s.cd.krylov = Some(krylov);
                let r = cd_run(&s)?;
                let rho_cd = r.metrics.rho.unwrap_or(f64::NAN);
                let st = &r.stats;
                csv.row([
                    tc.to_string(),
                    krylov.to_string(),
                    is_default.to_string(),
                    seed.to_string(),
                    r.cpu_s.to_string(),
                    st.steps.to_string(),
                    st.mean_sweeps_per_step.to_string(),
                    st.unconverged_steps.to_string(),
                    rho_ca.to_string(),
                    rho_cd.to_string(),
                ])?;
                let n = size.seeds as f64;
                cpu += r.cpu_s / n;
                steps += st.steps as f64 / n;
                sweeps += st.mean_sweeps_per_step / n;
                capped += st.unconverged_steps as f64 / st.steps.max(1) as f64 / n;
                ca.push(rho_ca);
                cdr.push(rho_cd);
                gaps.push(rho_cd - rho_ca);
            }
            let b = |t: String| if is_default { format!("**{t}**") } else { t };
            let _ = writeln!(
                md,
                "| {tc}° | {} | {} | {steps:.0} | {sweeps:.0} | {:.1}% | {:.4} | {:.4} | {} |",
                b(if krylov {
                    "GS + CG".into()
                } else {
                    "GS".into()
                }),
                b(format!("{cpu:.2}")),
                100.0 * capped,
                mean(&ca),
                mean(&cdr),
                b(format!(
                    "{:+.4} ± {:.4}",
                    mean(&gaps),
                    if gaps.len() > 1 { std_dev(&gaps) } else { 0.0 }
                )),
            );
        }
    }
    write_file(&out.join("bench/solver.csv"), csv)?;
    Ok(())
}
