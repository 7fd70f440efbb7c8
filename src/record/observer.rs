//! What the recorder logs for each event of a run.

use super::*;

impl Observer for Recorder {
    fn run_started(&mut self, scene: &Scene, bed: &Bed) {
        // A run starts at time zero on every timeline, also after another
        // run in the same stream (`granrec compare`).
        self.rec.reset_time();
        self.deposited_at.clone_from(&bed.pos);
        let w = (bed.width / self.d) as f32;
        let top = -((scene.count() as f64 / scene.box_.width_d) * 1.6 + 4.0) as f32;
        let walls = rerun::LineStrips2D::new([vec![[0.0, top], [0.0, 0.0], [w, 0.0], [w, top]]])
            .with_colors([rgb([80, 80, 90])])
            .with_radii([0.02f32]);
        let r = self.log_static("world/box", &walls);
        self.check(r);
        if bed.n_fixed > 0 {
            let subs: Vec<[f32; 2]> = (0..bed.n_fixed).map(|i| self.p(bed.pos[i])).collect();
            let r = self.log_static(
                "world/substrate",
                &rerun::Points2D::new(subs)
                    .with_radii([(bed.radius[0] / self.d) as f32])
                    .with_colors([rgb(SUBSTRATE)]),
            );
            self.check(r);
        }
        let text = format!(
            "granrec {}: method {}, θc = {}°, {} disks, width {} d, seed {}",
            env!("CARGO_PKG_VERSION"),
            scene.method.name(),
            scene.theta_c_deg,
            scene.count(),
            scene.box_.width_d,
            scene.seed()
        );
        let r = self.log_static("log/scene", &rerun::TextLog::new(text));
        self.check(r);
    }

    fn disk_released(&mut self, particle: usize, at: DVec2) {
        self.particle = particle;
        self.logged.particles += 1;
        self.rec.set_time_sequence("particle", particle as i64);
        self.path.clear();
        self.path.push(self.p(at));
        self.falling = true;
        if self.level >= Level::Steps {
            let r = self.log(
                "log/release",
                &rerun::TextLog::new(format!(
                    "disk {particle} released at x = {:.4} d, y = {:.4} d",
                    at.x / self.d,
                    at.y / self.d
                )),
            );
            self.check(r);
            self.log_falling(self.p(at), RELEASED);
        }
    }

    fn disk_landed(&mut self, _particle: usize, at: DVec2) {
        self.path.push(self.p(at));
    }

    fn ca_step(&mut self, particle: usize, rule: &CaRule, at: DVec2) {
        self.path.push(self.p(at));
        if self.level < Level::Steps {
            return;
        }
        self.time_step();
        let text = match rule {
            CaRule::Stick { on, theta } => format!(
                "disk {particle}: sticks on {on:?} at θ = {:.2}°",
                theta.to_degrees()
            ),
            CaRule::LocalMinimum { left, right } => {
                format!("disk {particle}: local minimum between {left:?} and {right:?}")
            }
            CaRule::Floor => format!("disk {particle}: rests on the floor"),
            CaRule::Rotate {
                pivot,
                from,
                to,
                hit,
            } => format!(
                "disk {particle}: rotates around {pivot} from {:.2}° to {:.2}°, {}",
                from.to_degrees(),
                to.to_degrees(),
                hit.map_or("reaching the horizontal".to_string(), |h| format!(
                    "meeting {h:?}"
                ))
            ),
            CaRule::FallAgain { .. } => {
                format!("disk {particle}: reached the horizontal, falls again")
            }
        };
        let color = if rule.is_freeze() { FROZEN } else { RELEASED };
        let p = self.p(at);
        self.log_falling(p, color);
        let r = self.log(
            "world/falling/path",
            &rerun::LineStrips2D::new([self.path.clone()])
                .with_radii([0.03f32])
                .with_colors([rgb(RELEASED)]),
        );
        self.check(r);
        let r = self.log(
            "log/ca",
            &rerun::TextLog::new(text).with_level(rule.label()),
        );
        self.check(r);
    }

    fn disk_deposited(&mut self, particle: usize, bed: &Bed) {
        self.falling = false;
        for i in self.deposited_at.len()..bed.len() {
            self.deposited_at.push(bed.pos[i]);
        }
        self.rec.set_time_sequence("particle", particle as i64);
        if self.level >= Level::Steps {
            // The disk now belongs to the bed: no falling disk until the next.
            let r = self.log("world/falling", &rerun::Clear::recursive());
            self.check(r);
        }
        let colors = (self.colors.len() == bed.n_deposited()).then(|| self.colors.clone());
        self.log_bed(bed, colors);
        if !self.contacts.is_empty() {
            let contacts = std::mem::take(&mut self.contacts);
            self.log_contacts(bed, &contacts);
            self.contacts = contacts;
        }
        if particle.is_multiple_of(self.metrics_every) {
            let m = crate::analysis::metrics::measure(bed, self.d, self.contact_tol);
            if let Some(rho) = m.rho {
                let r = self.log("metrics/rho", &rerun::Scalars::new([rho]));
                self.check(r);
            }
            let r = self.log("metrics/z", &rerun::Scalars::new([m.z]));
            self.check(r);
            let r = self.log("metrics/anisotropy", &rerun::Scalars::new([m.anisotropy]));
            self.check(r);
        }
    }

    fn wants_cd_contacts(&self) -> bool {
        true
    }

    fn cd_step(&mut self, v: &CdStepView) {
        let bed = v.bed;
        // Keep the state of this step: the frame logged when the disk is
        // deposited shows it.
        self.colors = state_colors(v, self.rest_speed, &self.deposited_at, self.d);
        self.contacts.clear();
        self.contacts.extend_from_slice(v.contacts);
        if self.level < Level::Steps {
            return;
        }
        self.time_step();
        self.rec.set_duration_secs("sim_time", v.sim_time);
        for (name, x) in [
            ("solver/sweeps", v.sweeps as f64),
            ("solver/residual", v.residual),
            ("solver/law_residual", v.law_residual),
            ("solver/kinetic_energy", v.kinetic_energy),
            ("solver/max_speed", v.max_speed),
        ] {
            let r = self.log(name, &rerun::Scalars::new([x]));
            self.check(r);
        }
        let newest = bed.len() - 1;
        if self.falling {
            let p = self.p(bed.pos[newest]);
            self.path.push(p);
            self.log_falling(p, RELEASED);
        }
        // The whole bed is logged again only once some disk has moved by
        // BED_FRAME_MOVE since the last frame (every step at `iterations`):
        // a creeping bed does not cost a frame per step.
        let moved = (bed.n_fixed..bed.len()).any(|i| {
            self.framed
                .get(i)
                .is_none_or(|q| (bed.pos[i] - *q).length() > BED_FRAME_MOVE * self.d)
        });
        if moved || self.level >= Level::Iterations {
            let colors = self.colors.clone();
            self.log_bed(bed, Some(colors));
        }
        if self.level >= Level::Iterations {
            let contacts = std::mem::take(&mut self.contacts);
            self.log_contacts(bed, &contacts);
            self.contacts = contacts;
        }
    }

    fn wants_cd_sweeps(&self) -> bool {
        self.level >= Level::Iterations
    }

    fn cd_sweep(&mut self, v: &CdSweepView) {
        self.sweep += 1;
        self.logged.sweeps += 1;
        self.rec.set_time_sequence("sweep", self.sweep as i64);
        let r = self.log("solver/gs_residual", &rerun::Scalars::new([v.residual]));
        self.check(r);
    }

    fn cd_newton_iteration(&mut self, _step: u64, it: &crate::observe::NewtonIteration) {
        if self.level < Level::Iterations {
            return;
        }
        self.logged.newton_iterations += 1;
        self.rec
            .set_time_sequence("newton_iteration", self.logged.newton_iterations as i64);
        let r = self.log(
            "solver/newton/residual",
            &rerun::Scalars::new([it.residual]),
        );
        self.check(r);
        let r = self.log(
            "solver/newton/status_changes",
            &rerun::Scalars::new([it.status_changes as f64]),
        );
        self.check(r);
        let r = self.log(
            "solver/newton/step_length",
            &rerun::Scalars::new([it.step_length]),
        );
        self.check(r);
    }

    fn phase(&mut self, name: &str, _bed: &Bed) {
        let r = self.log("log/events", &rerun::TextLog::new(name.to_string()));
        self.check(r);
    }

    fn run_finished(&mut self, bed: &Bed) {
        // The final bed at rest, each disk shaded by how far it moved since
        // its deposition (all grey for CA; the rearrangements for CD).
        let colors = (bed.n_fixed..bed.len())
            .map(|i| {
                rgb(shifted(
                    &self.deposited_at,
                    i,
                    bed.pos[i],
                    self.d,
                    bed.width,
                ))
            })
            .collect();
        self.log_bed(bed, Some(colors));
        let r = self.log("log/events", &rerun::TextLog::new("run finished"));
        self.check(r);
    }

    fn should_stop(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }
}
