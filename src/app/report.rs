//! What a run tells its user: a readable table on stdout and a JSON record
//! for scripts (`--metrics-json`).

use crate::analysis::metrics::Metrics;
use crate::deposition::RunOutput;
use crate::observe::RecordingInfo;
use crate::scene::Scene;
use serde::Serialize;

/// The machine-readable record of one run. Field names are a stable interface.
#[derive(Serialize)]
pub struct RunRecord<'a> {
    pub granrec_version: &'static str,
    pub method: &'static str,
    pub theta_c_deg: f64,
    pub seed: u64,
    pub particles: usize,
    pub width_d: f64,
    pub substrate: &'static str,
    #[serde(flatten)]
    pub metrics: &'a Metrics,
    pub wall_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ca_steps: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cd: Option<&'a crate::cd::CdStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relaxation: Option<&'a crate::deposition::Relaxation>,
    /// What a recording holds (when the run was recorded).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<&'a RecordingInfo>,
    /// `--statics`: "admissible" or "inadmissible".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub statics: Option<crate::analysis::statics::Statics>,
    pub scene: &'a Scene,
}

/// A run as reported: its physics, plus what the command line adds to it
/// (what a recording of it holds, and the statics verdict).
pub struct Report {
    pub run: RunOutput,
    /// What a recording of the run holds, when it was recorded.
    pub recording: Option<RecordingInfo>,
    /// `--statics`: whether the packing admits static contact forces under
    /// the CD laws ([`crate::analysis::statics`]).
    pub statics: Option<crate::analysis::statics::Statics>,
}

impl From<RunOutput> for Report {
    fn from(run: RunOutput) -> Self {
        Report {
            run,
            recording: None,
            statics: None,
        }
    }
}

pub fn record<'a>(scene: &'a Scene, report: &'a Report) -> RunRecord<'a> {
    let out = &report.run;
    RunRecord {
        granrec_version: env!("CARGO_PKG_VERSION"),
        method: scene.method.name(),
        theta_c_deg: scene.theta_c_deg,
        seed: scene.seed(),
        particles: out.metrics.particles,
        width_d: scene.box_.width_d,
        substrate: scene.substrate.kind.name(),
        metrics: &out.metrics,
        wall_s: out.wall_s,
        ca_steps: out.ca.as_ref().map(|s| s.steps),
        cd: out.cd.as_ref(),
        relaxation: out.relax.as_ref(),
        recording: report.recording.as_ref(),
        statics: report.statics,
        scene,
    }
}

pub fn to_json(scene: &Scene, report: &Report) -> String {
    let mut s =
        serde_json::to_string_pretty(&record(scene, report)).expect("a record always serialises");
    s.push('\n');
    s
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(
        || "n/a (bed thinner than the band)".to_string(),
        |x| format!("{x:.prec$}"),
    )
}

/// The table printed after a run.
pub fn table(scene: &Scene, report: &Report) -> String {
    let out = &report.run;
    let m = &out.metrics;
    let mut s = String::new();
    s += &format!(
        "granrec {}: method {}, θc = {}°, {} disks, width {} d, {} substrate, seed {}\n",
        env!("CARGO_PKG_VERSION"),
        scene.method.name(),
        scene.theta_c_deg,
        m.particles,
        scene.box_.width_d,
        scene.substrate.kind.name(),
        scene.seed()
    );
    s += &format!(
        "  solid fraction ρ        {}   (band {:.2}–{:.2} d)\n",
        opt(m.rho, 4),
        m.band_d[0],
        m.band_d[1]
    );
    s += &format!("  coordination z          {:.4}\n", m.z);
    s += &format!("  contacts                {}\n", m.contacts);
    s += &format!(
        "  anisotropy a            {:.4}   (major direction {:.1}°)\n",
        m.anisotropy, m.fabric_major_deg
    );
    s += &format!("  θ1 on [0°, 90°]         {:.2}°\n", m.theta1_deg);
    s += "  P_q  q = 0 … 6         ";
    for p in m.p_q {
        s += &format!(" {p:.3}");
    }
    s += "\n";
    s += &format!("  mean surface            {:.2} d\n", m.surface_d);
    if let Some(v) = report.statics {
        s += &format!(
            "  statics                 {} under the CD laws (θc = {}°)\n",
            match v {
                crate::analysis::statics::Statics::Admissible => "admissible: static forces exist",
                crate::analysis::statics::Statics::Inadmissible =>
                    "inadmissible: it must rearrange",
            },
            scene.theta_c_deg
        );
    }
    if let Some(ca) = &out.ca {
        s += &format!("  CA relaxation steps     {}\n", ca.steps);
    }
    if let Some(cd) = &out.cd {
        let p = crate::cd::CdParams::from_scene(scene);
        s += &format!(
            "  CD step solver          {}\n",
            match p.solver {
                crate::cd::SolverKind::Newton if p.projection_stall > 0 => {
                    "newton, the gap projection with its direct phase"
                }
                crate::cd::SolverKind::Newton => "newton, the gap projection's sweeps alone",
                crate::cd::SolverKind::Nlgs if p.krylov => "nlgs (Gauss–Seidel), with CG steps",
                crate::cd::SolverKind::Nlgs => "nlgs (Gauss–Seidel), without CG steps",
            }
        );
        s += &format!(
            "  CD steps                {} ({:.2} s simulated), sweeps/step {:.2} mean, {} max, {} unconverged\n",
            cd.steps,
            cd.sim_time_s,
            cd.mean_sweeps_per_step,
            cd.max_sweeps_in_a_step,
            cd.unconverged_steps
        );
        s += &format!(
            "  CD contacts             {:.1} per step, {:.1} local solves per sweep (active set)\n",
            cd.mean_contacts,
            cd.visits as f64 / cd.sweeps.max(1) as f64
        );
        s += &format!(
            "  CD gap projection       {:.1} sweeps/step mean, {} direct phases, {} steps stopped at the sweep cap, largest correction {:.1e} d\n",
            cd.projection_sweeps as f64 / cd.steps.max(1) as f64,
            cd.projection_direct_phases,
            cd.projection_capped_steps,
            cd.max_projection_d
        );
        if cd.newton_iterations > 0 || cd.quiescent_steps > 0 {
            s += &format!(
                "  CD Newton               {} quiescent steps, {} iterations, {} factorizations, {} corrected solves, {} symbolic analyses, {} fallbacks to Gauss–Seidel\n",
                cd.quiescent_steps,
                cd.newton_iterations,
                cd.factorizations,
                cd.factor_solves,
                cd.symbolic_analyses,
                cd.fallbacks
            );
        }
        if cd.friction_drops > 0 {
            s += &format!(
                "  CD friction dropped     {} contacts in {} steps (a contact that re-closes after its friction was switched on is frictionless for its step)\n",
                cd.friction_drops, cd.friction_drop_steps
            );
        }
        if cd.wait_cap_hits > 0 {
            s += &format!(
                "  CD releases at the cap  {} (the bed was not at rest after release.max_wait_s)\n",
                cd.wait_cap_hits
            );
        }
        if cd.cg_solves > 0 {
            s += &format!(
                "  CD conjugate gradients  {} solves, {:.1} iterations each\n",
                cd.cg_solves,
                cd.cg_iterations as f64 / cd.cg_solves as f64
            );
        }
        s += &format!(
            "  CD final state          max speed {:.2e} m/s, kinetic energy {:.2e} J, {}\n",
            cd.final_max_speed,
            cd.final_kinetic_energy,
            if cd.settled {
                "static"
            } else {
                "NOT static at the settle cap"
            }
        );
        s += &format!(
            "  CD final balance        force {:.1e} m g, torque {:.1e} m g r, overlap {:.1e} d\n",
            cd.final_force_imbalance, cd.final_torque_imbalance, cd.final_max_overlap_d
        );
    }
    if let Some(r) = &out.relax {
        s += &format!(
            "  CA before relaxation    ρ {}, z {:.4}; displacement mean {:.3} d, max {:.3} d, {:.1}% moved > 0.01 d\n",
            opt(r.before.rho, 4),
            r.before.z,
            r.mean_displacement_d,
            r.max_displacement_d,
            100.0 * r.moved_fraction
        );
    }
    s += &format!("  solver wall time        {:.3} ms\n", out.wall_s * 1e3);
    s
}
