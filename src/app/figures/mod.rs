//! The paper's figures from one or more results files: PNG (plotters) and
//! CSV for Figs. 2 and 6–15, means over seeds with standard errors as error
//! bars, and `comparison.md`, the paper's claims against the results.
//!
//! Curves against θc group the runs by (method, substrate, θc): each
//! method and substrate is a series. Curves against ρ use the same groups,
//! one point per group at its mean ρ. The packing regimes are read off
//! each series' data (its groups sorted by ρ): the boundaries are where the
//! largest connectivity `P_q` changes from q = 2 to 3 and from 3 to 4
//! (paper §IV: 0.6 and 0.7), and where z reaches 4 (paper: ρ ≈ 0.8), each
//! placed only where the series has every angle group between the two
//! groups that bracket it ([`Crossing`]).

pub use crate::analysis::stats::Stat;
mod comparison;
#[cfg(feature = "rerun")]
mod curves;
mod plot;
mod write;

#[cfg(feature = "rerun")]
pub use curves::*;
pub(crate) use plot::*;
use write::*;

use anyhow::{Context, Result, bail, ensure};
use plotters::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The runs of one method at one critical angle.
#[derive(Clone, Debug, Default)]
pub struct Group {
    pub method: String,
    /// The substrate's name (`row`, `floor`).
    pub substrate: String,
    pub theta_c: f64,
    pub rho: Stat,
    pub z: Stat,
    pub a: Stat,
    pub theta1: Stat,
    pub p_q: [Stat; 7],
    /// The mean over seeds of `p(θ)`, where the records carry it.
    pub p_theta: Option<Vec<f64>>,
    /// Runs whose record carries the statics verdict, and how many of them
    /// are inadmissible (the packing must rearrange under the CD laws).
    pub statics: (usize, usize),
    /// The sum of the runs' `wall_s`: the solver's wall time for the group.
    pub wall_s: f64,
}

impl Group {
    /// The series' key: the method, then the substrate where it is not the
    /// paper's row (`ca`, `cd`, `ca floor`); [`label`] is how figures and
    /// tables print it.
    pub fn name(&self) -> String {
        if self.substrate == "row" {
            self.method.clone()
        } else {
            format!("{} {}", self.method, self.substrate)
        }
    }
}

/// Groups the records of one or more results files by (method, substrate,
/// θc). Runs on different substrates stay apart (each its own series); runs
/// of different sizes are refused, since a curve against θc or ρ would mix
/// them. The same run in two files (or twice in one) counts once; where one
/// copy carries the statics verdict, that verdict is kept.
pub fn groups(paths: &[std::path::PathBuf]) -> Result<Vec<Group>> {
    let mut runs: Vec<(String, crate::app::sweep::Run)> = Vec::new();
    for path in paths {
        let found = crate::app::sweep::read_results(path)?;
        if found.runs.is_empty() {
            bail!("no complete run in {}", path.display());
        }
        let name = path.display().to_string();
        runs.extend(found.runs.into_iter().map(|r| (name.clone(), r)));
    }
    // Figures average over seeds: every run must be of one size.
    let config = |v: &Value| format!("{} disks, {} d wide", v["particles"], v["width_d"]);
    let (first_file, first) = &runs[0];
    if let Some((file, other)) = runs
        .iter()
        .find(|(_, r)| config(&r.value) != config(&first.value))
    {
        bail!(
            "the results mix runs of different configurations, which figures would average \
             together: {} ({} line {}) and {} ({} line {}); draw each configuration's figures \
             with its own granrec figures command",
            config(&first.value),
            first_file,
            first.line,
            config(&other.value),
            file,
            other.line
        );
    }
    // Runs are taken in key order (sums over seeds in a fixed order,
    // whatever the order of the files).
    // The same key twice must be the same run (as `granrec merge` asks);
    // the copy that carries more (a statics verdict, p(θ)) is kept.
    let mut by_key: BTreeMap<&str, (&str, &crate::app::sweep::Run)> = BTreeMap::new();
    for (file, r) in &runs {
        use crate::app::sweep::{fields, physics};
        match by_key.get_mut(r.key.as_str()) {
            None => {
                by_key.insert(r.key.as_str(), (file, r));
            }
            Some((kept_file, kept)) => {
                ensure!(
                    physics(&kept.value) == physics(&r.value),
                    "two different runs under key {}: {} line {} and {} line {}",
                    r.key,
                    kept_file,
                    kept.line,
                    file,
                    r.line
                );
                if fields(&r.value) > fields(&kept.value) {
                    *kept_file = file;
                    *kept = r;
                }
            }
        }
    }
    let by_key: BTreeMap<&str, &Value> = by_key.iter().map(|(k, (_, r))| (*k, &r.value)).collect();
    let mut by: BTreeMap<(String, String, i64), Vec<&Value>> = BTreeMap::new();
    for &v in by_key.values() {
        let m = v["method"].as_str().unwrap_or("?").to_string();
        let sub = v["substrate"].as_str().unwrap_or("row").to_string();
        let t = v["theta_c_deg"]
            .as_f64()
            .context("a record without theta_c_deg")?;
        by.entry((m, sub, (t * 1e6).round() as i64))
            .or_default()
            .push(v);
    }
    let mut out = Vec::new();
    for ((method, substrate, t), runs) in by {
        let col = |k: &str| -> Vec<f64> { runs.iter().filter_map(|v| v[k].as_f64()).collect() };
        let mut p_q = [Stat::default(); 7];
        for (q, s) in p_q.iter_mut().enumerate() {
            *s = Stat::of(
                &runs
                    .iter()
                    .filter_map(|v| v["p_q"][q].as_f64())
                    .collect::<Vec<_>>(),
            );
        }
        let hists: Vec<Vec<f64>> = runs
            .iter()
            .filter_map(|v| {
                v.get("p_theta")?
                    .as_array()
                    .map(|a| a.iter().filter_map(Value::as_f64).collect())
            })
            .collect();
        let p_theta = hists.first().map(|h0| {
            (0..h0.len())
                .map(|i| {
                    crate::analysis::stats::mean(
                        &hists
                            .iter()
                            .filter_map(|h| h.get(i).copied())
                            .collect::<Vec<_>>(),
                    )
                })
                .collect()
        });
        let verdicts: Vec<&str> = runs.iter().filter_map(|v| v["statics"].as_str()).collect();
        out.push(Group {
            method,
            substrate,
            theta_c: t as f64 / 1e6,
            rho: Stat::of(&col("rho")),
            z: Stat::of(&col("z")),
            a: Stat::of(&col("anisotropy")),
            theta1: Stat::of(&col("theta1_deg")),
            p_q,
            p_theta,
            statics: (
                verdicts.len(),
                verdicts.iter().filter(|&&s| s == "inadmissible").count(),
            ),
            wall_s: col("wall_s").iter().sum(),
        });
    }
    Ok(out)
}

/// `P_q` of one method at a requested ρ (Fig. 15), interpolated linearly in
/// ρ between two groups adjacent in θc whose mean ρ bracket it: the first
/// such pair in θc order (ρ(θc) is monotone in the paper's data; where
/// noise makes it not, the lowest θc bracket is taken). `None` where the
/// method's groups do not reach that ρ: a panel is never extrapolated.
#[derive(Clone, Debug, PartialEq)]
pub struct ConnectivityAt {
    pub method: String,
    /// The requested ρ.
    pub rho: f64,
    /// θc of the two groups interpolated between (equal for an exact hit).
    pub theta_c: [f64; 2],
    /// Interpolated means; the standard error combines the two groups'
    /// (independent runs) with the interpolation weights.
    pub p_q: [Stat; 7],
}

/// Linear interpolation between two groups' statistics at weight `t` of
/// `b`; the standard error combines the two as independent.
pub(super) fn lerp(a: Stat, b: Stat, t: f64) -> Stat {
    Stat {
        mean: (1.0 - t) * a.mean + t * b.mean,
        sem: (((1.0 - t) * a.sem).powi(2) + (t * b.sem).powi(2)).sqrt(),
        n: a.n.min(b.n),
    }
}

pub fn connectivity_at(groups: &[Group], name: &str, rho: f64) -> Option<ConnectivityAt> {
    let mut g: Vec<&Group> = groups
        .iter()
        .filter(|g| g.name() == name && g.rho.mean.is_finite())
        .collect();
    g.sort_by(|a, b| a.theta_c.total_cmp(&b.theta_c));
    if let Some(hit) = g.iter().find(|x| x.rho.mean == rho) {
        return Some(ConnectivityAt {
            method: name.to_string(),
            rho,
            theta_c: [hit.theta_c; 2],
            p_q: hit.p_q,
        });
    }
    let w = g.windows(2).find(|w| {
        let (r0, r1) = (w[0].rho.mean, w[1].rho.mean);
        (r0 - rho) * (r1 - rho) < 0.0
    })?;
    let (g0, g1) = (w[0], w[1]);
    let t = (rho - g0.rho.mean) / (g1.rho.mean - g0.rho.mean);
    let p_q = std::array::from_fn(|q| lerp(g0.p_q[q], g1.p_q[q], t));
    Some(ConnectivityAt {
        method: name.to_string(),
        rho,
        theta_c: [g0.theta_c, g1.theta_c],
        p_q,
    })
}

/// The widest step between angle groups that a claim or a regime boundary
/// accepts: the paper's CD grid is 2.25°, CA's 1°. Wider brackets are not
/// interpolated across and do not count as covering a range.
pub const GRID: f64 = 2.5;

/// The fewest runs a group needs to enter a claim or place a regime
/// boundary: one run has no standard error (its sem reads 0), and would be
/// judged as if exact.
pub const MIN_RUNS: usize = 2;

/// Whether a series covers `[lo, hi]`: groups within `gap` of both ends
/// and no step between its groups inside the range wider than `gap`.
pub(crate) fn covers(s: &[&Group], lo: f64, hi: f64, gap: f64) -> bool {
    let mut inside: Vec<f64> = s
        .iter()
        .map(|g| g.theta_c)
        .filter(|&t| t >= lo && t <= hi)
        .collect();
    inside.sort_by(f64::total_cmp);
    match (inside.first(), inside.last()) {
        (Some(&a), Some(&b)) => {
            a <= lo + gap && b >= hi - gap && inside.windows(2).all(|w| w[1] - w[0] <= gap)
        }
        _ => false,
    }
}

/// Regime boundaries found from the data: the ρ of each [`Crossing`] that
/// is located, `None` where no curve crosses or where the data cannot place
/// the crossing.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Regimes {
    /// ρ where the largest P_q passes from q = 2 to q = 3 (chaining → branching).
    pub chaining_to_branching: Option<f64>,
    /// ρ where it passes from q = 3 to q = 4 (branching → piling).
    pub branching_to_piling: Option<f64>,
    /// ρ where z reaches 4 (piling → ordered).
    pub z_reaches_4: Option<f64>,
}

/// Where a series crosses a regime boundary: the last group (along ρ) of
/// one regime and the first of the next, as (θc, mean ρ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    pub below: (f64, f64),
    pub above: (f64, f64),
    /// Whether the series has every angle group between the two (no step
    /// wider than [`GRID`] in θc between them): only then is the midpoint a
    /// measurement. Across a hole in the sweep the crossing is known to lie
    /// between the two ρ, not where.
    pub located: bool,
}

impl Crossing {
    /// The boundary: the midpoint of the two groups' ρ.
    pub fn rho(&self) -> f64 {
        0.5 * (self.below.1 + self.above.1)
    }
}

/// The three crossings of one series, in the order of [`Regimes`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Crossings {
    pub chaining_to_branching: Option<Crossing>,
    pub branching_to_piling: Option<Crossing>,
    pub z_reaches_4: Option<Crossing>,
}

fn argmax_q(g: &Group) -> usize {
    (0..7)
        .max_by(|&a, &b| g.p_q[a].mean.total_cmp(&g.p_q[b].mean))
        .unwrap_or(0)
}

/// Reads the crossings off one series' groups (those of at least
/// [`MIN_RUNS`] runs) sorted along ρ: the first pair of neighbours whose
/// first is before a boundary and whose second is past it.
pub fn crossings(groups: &[Group]) -> Crossings {
    let mut g: Vec<&Group> = groups
        .iter()
        .filter(|g| g.rho.mean.is_finite() && g.z.n >= MIN_RUNS)
        .collect();
    g.sort_by(|a, b| a.rho.mean.total_cmp(&b.rho.mean));
    let cross = |pred: &dyn Fn(&Group) -> bool| -> Option<Crossing> {
        let w = g.windows(2).find(|w| !pred(w[0]) && pred(w[1]))?;
        let (lo, hi) = (
            w[0].theta_c.min(w[1].theta_c),
            w[0].theta_c.max(w[1].theta_c),
        );
        Some(Crossing {
            below: (w[0].theta_c, w[0].rho.mean),
            above: (w[1].theta_c, w[1].rho.mean),
            located: covers(&g, lo, hi, GRID),
        })
    };
    Crossings {
        chaining_to_branching: cross(&|x| argmax_q(x) >= 3),
        branching_to_piling: cross(&|x| argmax_q(x) >= 4),
        z_reaches_4: cross(&|x| x.z.mean >= 4.0),
    }
}

/// The regime boundaries of one series: its located [`crossings`].
pub fn regimes(groups: &[Group]) -> Regimes {
    let c = crossings(groups);
    let at = |x: Option<Crossing>| x.filter(|x| x.located).map(|x| x.rho());
    Regimes {
        chaining_to_branching: at(c.chaining_to_branching),
        branching_to_piling: at(c.branching_to_piling),
        z_reaches_4: at(c.z_reaches_4),
    }
}

/// Writes every figure and its CSV into `out`; returns the files written.
/// All or nothing: the files are made in a temporary directory beside
/// `out` and moved into `out` only once every one of them is written, so a
/// failure leaves `out` as it was (not even created). `progress` draws a
/// count of the figures written.
pub fn write_all(
    results: &[std::path::PathBuf],
    final_out: &Path,
    progress: bool,
) -> Result<Vec<String>> {
    register_font();
    // Read and check the results before creating anything.
    let gs = groups(results)?;
    let stage = crate::app::output::Staged::beside(final_out, "figures")?;
    let bar = crate::app::progress::counter("figures", progress);
    let mut written = write_into(&gs, stage.path(), &bar)?;
    let inputs: Vec<String> = results
        .iter()
        .map(|p| {
            p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            )
        })
        .collect();
    crate::app::output::Sink::create(&stage.path().join("comparison.md"))?
        .commit(comparison::markdown(&gs, &inputs).as_bytes())?;
    written.push("comparison.md".into());
    bar.finish_and_clear();
    stage.commit(final_out, &written)?;
    Ok(written)
}

/// A series as figures and tables name it: the method in capitals, the
/// substrate in parentheses (`ca floor` → `CA (floor)`).
pub fn label(name: &str) -> String {
    match name.split_once(' ') {
        Some((method, substrate)) => format!("{} ({substrate})", method.to_uppercase()),
        None => name.to_uppercase(),
    }
}

/// The inverse of [`label`], for the CSV files' method column: the series'
/// key (`CA (floor)` → `ca floor`).
pub fn key(label: &str) -> String {
    label.to_lowercase().replace(['(', ')'], "")
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_series_label_prints_the_substrate_apart_and_maps_back_to_its_key() {
        assert_eq!(super::label("ca"), "CA");
        assert_eq!(super::label("ca floor"), "CA (floor)");
        for name in ["ca", "cd", "ca floor", "cd floor"] {
            assert_eq!(super::key(&super::label(name)), name);
        }
    }
}
