//! What a step and a run report: statistics, the law residual, the end
//! state's balance, the contact views observers get.

use super::Solver;
use super::law::{self};
use crate::observe::CdContactView;
use crate::world::bed::{Bed, Other};
use glam::DVec2;
use serde::{Deserialize, Serialize};
/// Thread CPU time of a step's stages, or of a run's (s): where a solver
/// spends its time (the solvers benchmark's shares). Not part of a run's
/// results (it differs between two runs of the same scene).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Detection, free velocities, warm start, targets and frictions, and
    /// the quiescence check.
    pub setup: f64,
    /// Gauss–Seidel's solve (`nlgs`).
    pub gauss_seidel: f64,
    /// The split at the bed at rest (`split.rs`), the attempts that failed
    /// included: the moving part's solves, the bed's correction (its
    /// factorizations and conjugate gradients), and the rest (finding the
    /// held bed, the acceptance pass).
    pub split_moving: f64,
    pub split_bed: f64,
    pub split_other: f64,
    /// The whole-step Newton solve (of the steps the split handed back, or
    /// of every solved step without the split) and, where it fails, the
    /// Gauss–Seidel fallback.
    pub whole_step: f64,
    /// `x += dt·v` and the gap projection.
    pub projection: f64,
    /// The rest of a step (kinetic energy, the observer's views).
    pub other: f64,
}

impl StageTimes {
    /// The stages, in the order of the fields, with their names.
    pub fn named(&self) -> [(&'static str, f64); 8] {
        [
            ("setup", self.setup),
            ("gauss_seidel", self.gauss_seidel),
            ("split_moving", self.split_moving),
            ("split_bed", self.split_bed),
            ("split_other", self.split_other),
            ("whole_step", self.whole_step),
            ("projection", self.projection),
            ("other", self.other),
        ]
    }

    /// The sum of the stages.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|x| x.1).sum()
    }

    fn add(&mut self, o: &StageTimes) {
        self.setup += o.setup;
        self.gauss_seidel += o.gauss_seidel;
        self.split_moving += o.split_moving;
        self.split_bed += o.split_bed;
        self.split_other += o.split_other;
        self.whole_step += o.whole_step;
        self.projection += o.projection;
        self.other += o.other;
    }
}

/// Per-step solver report.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepStats {
    pub sweeps: u32,
    /// Local problems solved in the step (contacts visited over all sweeps).
    pub visits: u64,
    /// Conjugate-gradient solves and their iterations in the step.
    pub cg_solves: u32,
    pub cg_iterations: u64,
    pub residual: f64,
    /// Largest violation of a contact law left by the step, in g·dt (see
    /// `Solver::law_residual`): what the stopping rule does not see.
    pub law_residual: f64,
    pub converged: bool,
    pub contacts: usize,
    pub kinetic_energy: f64,
    pub max_speed: f64,
    /// The warm start already satisfied every law: nothing was solved.
    pub quiescent: bool,
    /// Newton: iterations, numeric factorizations, whether the symbolic
    /// analysis was redone, and whether the step fell back to Gauss–Seidel.
    pub newton_iterations: u32,
    pub factorizations: u32,
    /// Newton: solves with a factor made for another system (`lowrank.rs`).
    pub factor_solves: u32,
    pub symbolic: bool,
    pub fallback: bool,
    /// Solved by the split at the bed at rest (`split.rs`); tried and not
    /// solved (then solved whole); factorizations of the bed's matrix.
    pub split: bool,
    pub split_failed: bool,
    pub bed_factorizations: u32,
    /// Largest position correction of the gap projection, in d; its
    /// sweeps, and whether it stopped at `CdParams::projection_sweeps`
    /// with a gap still off by more than `CdParams::projection_tolerance`.
    pub projection: f64,
    pub projection_sweeps: u32,
    pub projection_capped: bool,
    /// Direct phases of the gap projection (`projection.rs`).
    pub projection_direct: u32,
    /// Contacts whose friction the solver dropped for the step (the Newton
    /// solver's rule for a contact that re-closes after its friction was
    /// switched on; `newton.rs`, `close`).
    pub friction_drops: u32,
    /// Thread CPU time of the step's stages.
    pub stage: StageTimes,
}

/// Run-level statistics of contact dynamics.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CdStats {
    pub steps: u64,
    pub sweeps: u64,
    /// Local problems solved over the run (the active set skips the rest).
    pub visits: u64,
    /// Conjugate-gradient solves and iterations over the run (`krylov`).
    #[serde(default)]
    pub cg_solves: u64,
    #[serde(default)]
    pub cg_iterations: u64,
    pub mean_sweeps_per_step: f64,
    pub max_sweeps_in_a_step: u32,
    pub unconverged_steps: u64,
    /// Largest and mean law residual of the steps, in g·dt.
    #[serde(default)]
    pub max_law_residual: f64,
    #[serde(default)]
    pub mean_law_residual: f64,
    pub sim_time_s: f64,
    pub final_kinetic_energy: f64,
    pub final_max_speed: f64,
    pub mean_contacts: f64,
    /// Whether the final settle reached rest before its time cap.
    pub settled: bool,
    /// End state: largest net force on a disk (last step's impulses plus
    /// gravity) in units of m g, largest net torque in m g r, largest
    /// overlap in diameters.
    pub final_force_imbalance: f64,
    pub final_torque_imbalance: f64,
    pub final_max_overlap_d: f64,
    /// Steps accepted by the exact quiescence check (no solve).
    #[serde(default)]
    pub quiescent_steps: u64,
    /// Newton iterations, numeric factorizations and symbolic analyses over
    /// the run, and steps that fell back to Gauss–Seidel.
    #[serde(default)]
    pub newton_iterations: u64,
    #[serde(default)]
    pub factorizations: u64,
    /// Solves with a factor made for another system, corrected.
    #[serde(default)]
    pub factor_solves: u64,
    #[serde(default)]
    pub symbolic_analyses: u64,
    #[serde(default)]
    pub fallbacks: u64,
    /// Steps solved by the split at the bed at rest, steps where it was
    /// tried and the whole step had to be solved, and factorizations of the
    /// bed's matrix (`split.rs`).
    #[serde(default)]
    pub split_steps: u64,
    #[serde(default)]
    pub split_failures: u64,
    #[serde(default)]
    pub bed_factorizations: u64,
    /// Largest position correction of the gap projection in any step, in d.
    #[serde(default)]
    pub max_projection_d: f64,
    /// Sweeps of the gap projection over the run, and steps whose
    /// projection stopped at its sweep cap with a gap still off.
    #[serde(default)]
    pub projection_sweeps: u64,
    #[serde(default)]
    pub projection_capped_steps: u64,
    /// Direct phases of the gap projection over the run.
    #[serde(default)]
    pub projection_direct_phases: u64,
    /// Releases made because the bed was not at rest after `max_wait_s`.
    #[serde(default)]
    pub wait_cap_hits: u64,
    /// Contacts whose friction the solver dropped for their step, summed
    /// over the steps (`StepStats::friction_drops`), and the steps with one.
    #[serde(default)]
    pub friction_drops: u64,
    #[serde(default)]
    pub friction_drop_steps: u64,
    /// Thread CPU time of the run's stages where `clock::time_stages` is
    /// on, else zero (not written to the results: it differs between two
    /// runs of the same scene).
    #[serde(skip)]
    pub stage_cpu_s: StageTimes,
}

impl CdStats {
    pub(super) fn add(&mut self, s: &StepStats, dt: f64) {
        self.steps += 1;
        self.sweeps += s.sweeps as u64;
        self.visits += s.visits;
        self.cg_solves += s.cg_solves as u64;
        self.cg_iterations += s.cg_iterations;
        self.max_sweeps_in_a_step = self.max_sweeps_in_a_step.max(s.sweeps);
        if !s.converged {
            self.unconverged_steps += 1;
        }
        self.max_law_residual = self.max_law_residual.max(s.law_residual);
        self.mean_law_residual += s.law_residual;
        self.sim_time_s += dt;
        self.final_kinetic_energy = s.kinetic_energy;
        self.final_max_speed = s.max_speed;
        self.mean_contacts += s.contacts as f64;
        self.quiescent_steps += s.quiescent as u64;
        self.newton_iterations += s.newton_iterations as u64;
        self.factorizations += s.factorizations as u64;
        self.factor_solves += s.factor_solves as u64;
        self.symbolic_analyses += s.symbolic as u64;
        self.fallbacks += s.fallback as u64;
        self.split_steps += s.split as u64;
        self.split_failures += s.split_failed as u64;
        self.bed_factorizations += s.bed_factorizations as u64;
        self.max_projection_d = self.max_projection_d.max(s.projection);
        self.projection_sweeps += s.projection_sweeps as u64;
        self.projection_capped_steps += s.projection_capped as u64;
        self.projection_direct_phases += s.projection_direct as u64;
        self.friction_drops += s.friction_drops as u64;
        self.friction_drop_steps += (s.friction_drops > 0) as u64;
        self.stage_cpu_s.add(&s.stage);
    }

    /// Records the end state of `bed` as left by `solver`.
    pub fn end_state(&mut self, solver: &Solver, bed: &Bed) {
        let (f, t) = solver.imbalance(bed);
        self.final_force_imbalance = f;
        self.final_torque_imbalance = t;
        let d = 2.0 * bed.max_radius;
        self.final_max_overlap_d = bed
            .contacts(0.0)
            .iter()
            .map(|c| -c.gap / d)
            .fold(0.0, f64::max);
    }

    pub fn finish(&mut self) {
        let n = self.steps.max(1) as f64;
        self.mean_sweeps_per_step = self.sweeps as f64 / n;
        self.mean_contacts /= n;
        self.mean_law_residual /= n;
    }
}

impl Solver {
    /// How many of the step's contacts carry friction.
    pub(super) fn frictional_contacts(&self) -> usize {
        self.contacts.iter().filter(|c| c.frictional).count()
    }

    /// Largest violation of the contact laws by the current velocities and
    /// impulses (m/s): for each contact, the change of its relative velocity
    /// (normal, tangential, and rolling times the rolling radius) that its
    /// exact local solve would make now. Not the stopping rule, a report:
    /// Gauss–Seidel on a stiff chain changes the body velocities little over
    /// a sweep while each contact undoes its neighbour's correction, so the
    /// velocity-change rule stops where the laws are still violated
    /// (measured: a 30-disk leaning chain at θc = 90° toppled with every
    /// step "converged" and stick violated by 4e-3 g·dt). As the stopping
    /// rule at 1e-5, 78% of the steps of a 300-disk deposition ran to the cap
    /// (4× the time), so it is measured and reported instead.
    pub(crate) fn law_residual(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for c in &self.contacts {
            worst = worst.max(self.contact_residual(c));
        }
        worst
    }

    /// The law residual of one contact (see `law_residual`).
    pub(super) fn contact_residual(&self, c: &super::Interaction) -> f64 {
        let law = &self.params.law;
        let closing = &law.frictionless();
        {
            let [un, ut, wr] = self.local_velocity(c);
            let w = c.w;
            let uf = [
                un - w.nn * c.r[0],
                ut - w.tt * c.r[1] - w.tr * c.r[2],
                wr - w.tr * c.r[1] - w.rr * c.r[2],
            ];
            let l = law::solve(
                if c.frictional { law } else { closing },
                &w,
                uf,
                c.un_min,
                c.r_roll,
            );
            let d = [l.rn - c.r[0], l.rt - c.r[1], l.m - c.r[2]];
            let du = [
                w.nn * d[0],
                w.tt * d[1] + w.tr * d[2],
                (w.tr * d[1] + w.rr * d[2]) * c.r_roll,
            ];
            du[0].abs() + du[1].abs() + du[2].abs()
        }
    }

    /// Sweep views carry impulses and statuses only (positions are those of
    /// the step's start, so no contact point).
    pub(super) fn build_views_from_contacts(&mut self) {
        self.views.clear();
        self.views
            .extend(self.contacts.iter().map(|c| c.view(DVec2::ZERO)));
    }

    pub(super) fn build_views(&mut self, bed: &Bed, wanted: bool) {
        self.views.clear();
        if !wanted {
            return;
        }
        self.views.extend(self.contacts.iter().map(|c| {
            let p = bed.pos[c.a as usize] - c.n * (c.ra + 0.5 * c.gap);
            c.view(DVec2::new(
                crate::world::geometry::wrap_x(p.x, bed.width),
                p.y,
            ))
        }));
    }

    /// The contacts of the last step as views (built when `wants_cd_contacts`).
    pub fn contact_views(&mut self, bed: &Bed) -> &[CdContactView] {
        self.build_views(bed, true);
        &self.views
    }

    /// Per-disk net force and torque of the last step's impulses plus gravity,
    /// in units of m g and m g r: the static balance residual of each disk.
    pub fn imbalance(&self, bed: &Bed) -> (f64, f64) {
        let mut f = vec![DVec2::ZERO; bed.len()];
        let mut tq = vec![0.0; bed.len()];
        for c in &self.contacts {
            let a = c.a as usize;
            let p = c.n * c.r[0] + c.t * c.r[1];
            f[a] += p;
            tq[a] += c.ra * c.r[1] + c.r[2];
            if let Other::Body(j) = c.b {
                f[j] -= p;
                tq[j] += c.rb * c.r[1] - c.r[2];
            }
        }
        let (mut fmax, mut tmax) = (0.0f64, 0.0f64);
        for i in bed.n_fixed..bed.len() {
            let w = 1.0 / self.inv_m[i] * self.params.gravity * self.params.dt;
            let net = f[i] - DVec2::new(0.0, w);
            fmax = fmax.max(net.length() / w);
            tmax = tmax.max(tq[i].abs() / (w * bed.radius[i]));
        }
        (fmax, tmax)
    }
}
