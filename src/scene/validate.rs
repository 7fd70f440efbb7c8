//! Reading a scene file and checking a scene before any work: every value
//! in its range, the run within the machine's memory.

use super::*;

pub(super) fn check(
    ok: bool,
    field: &str,
    range: &str,
    value: impl std::fmt::Display,
) -> Result<()> {
    if ok {
        Ok(())
    } else {
        bail!("{field} = {value} is out of range: must be {range}")
    }
}

impl Scene {
    /// Reads a scene file. Errors name the file, the line and the key.
    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        Self::from_toml(&text).with_context(|| format!("scene file {}", path.display()))
    }

    pub fn from_toml(text: &str) -> Result<Scene> {
        toml::from_str::<Scene>(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e.message().replace('\n', " ");
            match line {
                Some(l) => anyhow::anyhow!("line {l}: {msg}"),
                None => anyhow::anyhow!("{msg}"),
            }
        })
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    /// Checks every value against its documented range.
    pub fn validate(&self) -> Result<()> {
        let t = self.theta_c_deg;
        check(
            t.is_finite() && (0.0..=90.0).contains(&t),
            "theta_c_deg (--theta-c)",
            "in [0, 90] degrees",
            t,
        )?;
        let w = self.box_.width_d;
        check(
            w.is_finite() && (2.0..=1e7).contains(&w),
            "box.width_d (--width)",
            "in [2, 1e7] diameters",
            w,
        )?;
        let n = self.disks.count;
        check(
            (1..=100_000_000).contains(&n),
            "disks.count (--particles)",
            "in [1, 1e8]",
            n,
        )?;
        let d = self.disks.diameter_m;
        check(
            d.is_finite() && d > 0.0 && d <= 1e3,
            "disks.diameter_m",
            "in (0, 1000] m",
            d,
        )?;
        let rho = self.disks.density;
        check(
            rho.is_finite() && rho > 0.0,
            "disks.density",
            "positive and finite",
            rho,
        )?;
        let s = self.release.seed;
        check(s >= 0, "release.seed (--seed)", "a non-negative integer", s)?;
        let h = self.release.height_d;
        check(
            h.is_finite() && (0.0..=1e3).contains(&h),
            "release.height_d",
            "in [0, 1000] diameters",
            h,
        )?;
        let v = self.release.rest_speed;
        check(
            v.is_finite() && v > 0.0,
            "release.rest_speed",
            "positive and finite (m/s)",
            v,
        )?;
        let mw = self.release.max_wait_s;
        check(
            mw.is_finite() && mw > 0.0,
            "release.max_wait_s",
            "positive and finite (s)",
            mw,
        )?;
        let sc = self.release.settle_cap_s;
        check(
            sc.is_finite() && sc >= 0.0,
            "release.settle_cap_s",
            "non-negative and finite (s)",
            sc,
        )?;
        if let Some(mu) = self.effects.sliding_friction {
            check(
                mu.is_finite() && mu >= 0.0,
                "effects.sliding_friction",
                "non-negative and finite (omit it for no sliding)",
                mu,
            )?;
        }
        let e = self.effects.restitution;
        check(
            e.is_finite() && (0.0..=1.0).contains(&e),
            "effects.restitution",
            "in [0, 1]",
            e,
        )?;
        let c = &self.cd;
        check(
            c.dt.is_finite() && c.dt > 0.0 && c.dt <= 1.0,
            "cd.dt",
            "in (0, 1] s",
            c.dt,
        )?;
        check(
            c.gravity.is_finite() && c.gravity > 0.0,
            "cd.gravity",
            "positive and finite (m/s²)",
            c.gravity,
        )?;
        check(
            c.vmax.is_finite() && c.vmax > 0.0,
            "cd.vmax",
            "positive and finite (m/s)",
            c.vmax,
        )?;
        // One step may move a disk by at most half a diameter, or contacts
        // would be missed (the alert distance must cover a step).
        check(
            c.vmax * c.dt <= 0.5 * d,
            "cd.vmax",
            &format!("at most 0.5 d / dt = {} m/s", 0.5 * d / c.dt),
            c.vmax,
        )?;
        // The barrier caps the free velocity, gravity's increment included: a
        // disk at rest must receive its whole weight g·dt from its contacts,
        // so the barrier must not cut it (α = vmax/(g dt) ≥ 1, the paper's
        // α = 1 is the limit). With g·dt > vmax every disk at rest is short
        // of 1 − α of its weight and no static balance exists (measured: a
        // force imbalance of 0.82 m g at dt = 0.0167 s).
        check(
            c.gravity * c.dt <= c.vmax * (1.0 + 1e-9),
            "cd.dt",
            &format!(
                "at most vmax / g = {} s (the velocity barrier would cut gravity)",
                c.vmax / c.gravity
            ),
            c.dt,
        )?;
        check(
            c.tolerance.is_finite() && c.tolerance > 0.0 && c.tolerance < 1.0,
            "cd.tolerance",
            "in (0, 1)",
            c.tolerance,
        )?;
        check(
            c.relaxation.is_finite() && c.relaxation > 0.0 && c.relaxation <= 1.0,
            "cd.relaxation",
            "in (0, 1]",
            c.relaxation,
        )?;
        check(
            (1..=1_000_000).contains(&c.max_sweeps),
            "cd.max_sweeps",
            "in [1, 1e6]",
            c.max_sweeps,
        )?;
        check(
            c.alert_d.is_finite() && c.alert_d > 0.0 && c.alert_d <= 1.0,
            "cd.alert_d",
            "in (0, 1] diameters",
            c.alert_d,
        )?;
        check(
            c.law_tolerance.is_finite() && c.law_tolerance >= 1e-13 && c.law_tolerance < 1.0,
            "cd.law_tolerance",
            "in [1e-13, 1) g·dt",
            c.law_tolerance,
        )?;
        check(
            c.regularization.is_finite() && c.regularization >= 1e-14 && c.regularization <= 1e-3,
            "cd.regularization",
            "in [1e-14, 1e-3]",
            c.regularization,
        )?;
        check(
            (1..=10_000).contains(&c.newton_max_iterations),
            "cd.newton_max_iterations",
            "in [1, 1e4]",
            c.newton_max_iterations,
        )?;
        check(
            (1..=10_000).contains(&c.newton_first_round),
            "cd.newton_first_round",
            "in [1, 1e4]",
            c.newton_first_round,
        )?;
        Ok(())
    }

    /// A rough upper estimate of the memory one run of this scene takes,
    /// in bytes: per body (deposited and substrate disks) 250 B for CA and
    /// 2 kB with the CD solver's velocities, contacts and rows (measured
    /// peaks: 160 MB for 10⁶ CA disks, 6.6 MB for a 3000-disk CA-relax),
    /// and 32 B per grid cell of a bed at least 0.3 dense.
    pub fn memory_estimate(&self) -> f64 {
        let n = self.disks.count as f64;
        let w = self.box_.width_d;
        let fixed = match self.substrate.kind {
            SubstrateKind::Row => w.floor(),
            SubstrateKind::Floor => 0.0,
        };
        let per_body = match self.method {
            Method::Ca => 250.0,
            Method::Cd | Method::CaRelax => 2000.0,
        };
        let height_d = n * std::f64::consts::FRAC_PI_4 / (0.3 * w) + 2.0;
        per_body * (n + fixed) + 32.0 * w * (height_d + 1.0)
    }

    /// Refuses, before any allocation, a scene whose runs (`parallel` of
    /// them at once) would need more memory than the machine has available
    /// (`MemAvailable` of /proc/meminfo; no check where it cannot be read).
    pub fn check_memory(&self, parallel: usize) -> Result<()> {
        let need = self.memory_estimate() * parallel.max(1) as f64;
        let Some(avail) = available_memory() else {
            return Ok(());
        };
        if need > avail {
            bail!(
                "disks.count (--particles) = {} with box.width_d (--width) = {}: {}{} need \
                 about {:.1} GB of memory, more than the {:.1} GB available",
                self.disks.count,
                self.box_.width_d,
                if parallel > 1 {
                    format!("{parallel} {} runs at once", self.method.name())
                } else {
                    format!("a {} run would", self.method.name())
                },
                if parallel > 1 { " would" } else { "" },
                need / 1e9,
                avail / 1e9
            );
        }
        Ok(())
    }

    pub fn diameter(&self) -> f64 {
        self.disks.diameter_m
    }
    pub fn radius(&self) -> f64 {
        0.5 * self.disks.diameter_m
    }
    pub fn width(&self) -> f64 {
        self.box_.width_d * self.disks.diameter_m
    }
    pub fn theta_c(&self) -> f64 {
        self.theta_c_deg.to_radians()
    }
    pub fn count(&self) -> usize {
        self.disks.count as usize
    }
    pub fn seed(&self) -> u64 {
        self.release.seed as u64
    }
}

/// Memory this process may still take, in bytes, if known: the machine's
/// available memory (`MemAvailable`, Linux), or the process's address-space
/// limit (`ulimit -v`) when that is lower.
pub(super) fn available_memory() -> Option<f64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024.0)
        });
    let limit = address_space_limit();
    match (meminfo, limit) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

#[cfg(unix)]
pub(super) fn address_space_limit() -> Option<f64> {
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes one rlimit through a valid pointer.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut r) } == 0;
    (ok && r.rlim_cur != libc::RLIM_INFINITY).then_some(r.rlim_cur as f64)
}

#[cfg(not(unix))]
pub(super) fn address_space_limit() -> Option<f64> {
    None
}
