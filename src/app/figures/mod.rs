//! The paper's figures from a results file: PNG (plotters) and CSV for
//! Figs. 2 and 6–15, means over seeds with standard errors as error bars.
//!
//! Curves against θc group the runs by (method, θc). Curves against ρ use
//! the same groups, one point per group at its mean ρ. The packing regimes
//! are read off the data: along ρ (all methods pooled, groups sorted by ρ)
//! the boundaries are where the largest connectivity `P_q` changes from
//! q = 2 to 3 and from 3 to 4 (paper §IV: 0.6 and 0.7), and where z
//! reaches 4 (paper: ρ ≈ 0.8).

pub use crate::analysis::stats::Stat;
use anyhow::{Context, Result, bail};
use plotters::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// The runs of one method at one critical angle.
#[derive(Clone, Debug, Default)]
pub struct Group {
    pub method: String,
    pub theta_c: f64,
    pub rho: Stat,
    pub z: Stat,
    pub a: Stat,
    pub theta1: Stat,
    pub p_q: [Stat; 7],
    pub p_theta: Option<Vec<f64>>,
}

/// Groups the records of a results file by (method, θc).
pub fn groups(path: &Path) -> Result<Vec<Group>> {
    let found = crate::app::sweep::read_results(path)?;
    if found.runs.is_empty() {
        bail!("no complete run in {}", path.display());
    }
    // Figures average over seeds: every run must be of one configuration.
    let config = |v: &Value| {
        format!(
            "{} disks, {} d wide, {} substrate",
            v["particles"],
            v["width_d"],
            v["substrate"].as_str().unwrap_or("unknown")
        )
    };
    let first = &found.runs[0];
    if let Some(other) = found
        .runs
        .iter()
        .find(|r| config(&r.value) != config(&first.value))
    {
        bail!(
            "{} mixes runs of different configurations, which figures would average together: \
             {} (line {}) and {} (line {}); give each configuration its own results file",
            path.display(),
            config(&first.value),
            first.line,
            config(&other.value),
            other.line
        );
    }
    // The same run twice (a file concatenated with itself) counts once;
    // runs are taken in key order (sums over seeds in a fixed order,
    // whatever the order of the file).
    let mut by_key: BTreeMap<&str, &Value> = BTreeMap::new();
    for r in &found.runs {
        by_key.entry(r.key.as_str()).or_insert(&r.value);
    }
    let mut by: BTreeMap<(String, i64), Vec<&Value>> = BTreeMap::new();
    for &v in by_key.values() {
        let m = v["method"].as_str().unwrap_or("?").to_string();
        let t = v["theta_c_deg"]
            .as_f64()
            .context("a record without theta_c_deg")?;
        by.entry((m, (t * 1e6).round() as i64)).or_default().push(v);
    }
    let mut out = Vec::new();
    for ((method, t), runs) in by {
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
        let p_theta = runs.iter().find_map(|v| {
            v.get("p_theta")?
                .as_array()
                .map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<f64>>())
        });
        out.push(Group {
            method,
            theta_c: t as f64 / 1e6,
            rho: Stat::of(&col("rho")),
            z: Stat::of(&col("z")),
            a: Stat::of(&col("anisotropy")),
            theta1: Stat::of(&col("theta1_deg")),
            p_q,
            p_theta,
        });
    }
    Ok(out)
}

/// Regime boundaries found from the data.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Regimes {
    /// ρ where the largest P_q passes from q = 2 to q = 3 (chaining → branching).
    pub chaining_to_branching: Option<f64>,
    /// ρ where it passes from q = 3 to q = 4 (branching → piling).
    pub branching_to_piling: Option<f64>,
    /// ρ where z reaches 4 (piling → ordered).
    pub z_reaches_4: Option<f64>,
}

fn argmax_q(g: &Group) -> usize {
    (0..7)
        .max_by(|&a, &b| g.p_q[a].mean.total_cmp(&g.p_q[b].mean))
        .unwrap_or(0)
}

/// Reads the regime boundaries off the groups (midpoints between the last
/// group of one regime and the first of the next, along ρ).
pub fn regimes(groups: &[Group]) -> Regimes {
    let mut g: Vec<&Group> = groups.iter().filter(|g| g.rho.mean.is_finite()).collect();
    g.sort_by(|a, b| a.rho.mean.total_cmp(&b.rho.mean));
    let cross = |pred: &dyn Fn(&Group) -> bool| -> Option<f64> {
        g.windows(2)
            .find(|w| !pred(w[0]) && pred(w[1]))
            .map(|w| 0.5 * (w[0].rho.mean + w[1].rho.mean))
    };
    Regimes {
        chaining_to_branching: cross(&|x| argmax_q(x) >= 3),
        branching_to_piling: cross(&|x| argmax_q(x) >= 4),
        z_reaches_4: cross(&|x| x.z.mean >= 4.0),
    }
}

pub(crate) const COLORS: [RGBColor; 6] = [
    RGBColor(200, 60, 40),
    RGBColor(40, 90, 200),
    RGBColor(40, 150, 70),
    RGBColor(150, 60, 170),
    RGBColor(220, 140, 20),
    RGBColor(60, 60, 60),
];

pub(crate) fn register_font() {
    // A font embedded in the binary: figures need no system fonts.
    let _ =
        plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
}

type Series = (String, Vec<(f64, Stat)>);

/// One line chart with error bars: series of (x, y ± sem).
fn chart(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    vlines: &[(f64, &str)],
) -> Result<()> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|(_, s)| s.iter().map(|(x, y)| (*x, y.mean)))
        .filter(|p| p.1.is_finite())
        .collect();
    if pts.is_empty() {
        bail!("{title}: no data");
    }
    let (x0, x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (y0, y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    let (dx, dy) = ((x1 - x0).max(1e-6) * 0.05, (y1 - y0).max(1e-6) * 0.1);
    let root = BitMapBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d((x0 - dx)..(x1 + dx), (y0 - dy)..(y1 + dy))?;
    c.configure_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .label_style(("sans-serif", 14))
        .draw()?;
    for &(x, label) in vlines {
        c.draw_series(LineSeries::new(
            [(x, y0 - dy), (x, y1 + dy)],
            BLACK.mix(0.35),
        ))?
        .label(label.to_string());
    }
    for (k, (name, s)) in series.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        let line: Vec<(f64, f64)> = s
            .iter()
            .map(|(x, y)| (*x, y.mean))
            .filter(|p| p.1.is_finite())
            .collect();
        c.draw_series(LineSeries::new(line.clone(), col.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        c.draw_series(line.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
        c.draw_series(
            s.iter()
                .filter(|(_, y)| y.sem.is_finite() && y.sem > 0.0)
                .map(|(x, y)| {
                    PathElement::new(
                        vec![(*x, y.mean - y.sem), (*x, y.mean + y.sem)],
                        col.stroke_width(1),
                    )
                }),
        )?;
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The seven mean P_q of a group as CSV fields.
fn pq_fields(g: &Group) -> impl Iterator<Item = String> + '_ {
    (0..7).map(|q| g.p_q[q].mean.to_string())
}

/// Writes a CSV file through the CSV writer (quoting where needed).
fn csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut t = crate::app::output::Csv::new(header)?;
    for r in rows {
        t.row(r)?;
    }
    crate::app::output::Sink::create(path)?.commit(&t.into_bytes()?)
}

/// The polar diagram of p(θ) (Fig. 9): the folded histogram drawn on the
/// upper half and mirrored (a normal and its opposite are one direction).
fn polar(path: &Path, title: &str, series: &[(String, Vec<f64>)]) -> Result<()> {
    let rmax = series
        .iter()
        .flat_map(|(_, h)| h.iter().cloned())
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1;
    let root = BitMapBackend::new(path, (560, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .build_cartesian_2d(-rmax..rmax, -rmax..rmax)?;
    for k in 1..=4 {
        let r = rmax * k as f64 / 4.0;
        c.draw_series(LineSeries::new(
            (0..=120).map(|i| {
                let t = i as f64 / 120.0 * std::f64::consts::TAU;
                (r * t.sin(), r * t.cos())
            }),
            BLACK.mix(0.15),
        ))?;
    }
    let bin = std::f64::consts::PI / series.first().map_or(36, |s| s.1.len()) as f64;
    for (k, (name, h)) in series.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        let mut pts = Vec::new();
        for half in [0.0, std::f64::consts::PI] {
            for (i, &p) in h.iter().enumerate() {
                let t = -std::f64::consts::FRAC_PI_2 + (i as f64 + 1.0) * bin + half;
                pts.push((p * t.sin(), p * t.cos()));
            }
        }
        if let Some(&first) = pts.first() {
            pts.push(first);
        }
        c.draw_series(LineSeries::new(pts, col.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}

/// Logs the curves against θc as Rerun time series: one entity per
/// (quantity, method), on a `theta_c` timeline in hundredths of a degree,
/// with the standard error as its own series.
#[cfg(feature = "rerun")]
pub fn log_curves(groups: &[Group], rec: &rerun::RecordingStream) -> Result<()> {
    let qs: [(&str, fn(&Group) -> Stat); 4] = [
        ("rho", |g| g.rho),
        ("z", |g| g.z),
        ("anisotropy", |g| g.a),
        ("theta1_deg", |g| g.theta1),
    ];
    for g in groups {
        rec.set_time_sequence("theta_c", (g.theta_c * 100.0).round() as i64);
        for (name, f) in qs {
            let st = f(g);
            if st.mean.is_finite() {
                rec.log(
                    format!("curves/{name}/{}", g.method),
                    &rerun::Scalars::new([st.mean]),
                )?;
                rec.log(
                    format!("curves/{name}/{}_sem", g.method),
                    &rerun::Scalars::new([st.sem]),
                )?;
            }
        }
    }
    Ok(())
}

/// Writes every figure and its CSV into `out`; returns the files written.
/// All or nothing: the files are made in a temporary directory beside
/// `out` and moved into `out` only once every one of them is written, so a
/// failure leaves `out` as it was (not even created). `progress` draws a
/// count of the figures written.
pub fn write_all(results: &Path, final_out: &Path, progress: bool) -> Result<Vec<String>> {
    register_font();
    // Read and check the results before creating anything.
    let gs = groups(results)?;
    let parent = match final_out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let stage = tempfile::Builder::new()
        .prefix(".granrec-figures-")
        .tempdir_in(&parent)
        .with_context(|| format!("cannot write into {}", parent.display()))?;
    let bar = crate::app::progress::counter("figures", progress);
    let written = write_into(&gs, stage.path(), &bar)?;
    bar.finish_and_clear();
    std::fs::create_dir_all(final_out)
        .with_context(|| format!("cannot create {}", final_out.display()))?;
    for name in &written {
        std::fs::rename(stage.path().join(name), final_out.join(name))
            .with_context(|| format!("cannot write {}", final_out.join(name).display()))?;
    }
    Ok(written)
}

fn write_into(gs: &[Group], out: &Path, bar: &indicatif::ProgressBar) -> Result<Vec<String>> {
    let gs = gs.to_vec();
    let methods: Vec<String> = {
        let mut m: Vec<String> = gs.iter().map(|g| g.method.clone()).collect();
        m.dedup();
        m.sort();
        m.dedup();
        m
    };
    let mut written = Vec::new();
    let by_theta = |f: &dyn Fn(&Group) -> Stat| -> Vec<Series> {
        methods
            .iter()
            .map(|m| {
                (
                    m.to_uppercase(),
                    gs.iter()
                        .filter(|g| &g.method == m)
                        .map(|g| (g.theta_c, f(g)))
                        .collect(),
                )
            })
            .collect()
    };
    let by_rho = |f: &dyn Fn(&Group) -> Stat| -> Vec<Series> {
        methods
            .iter()
            .map(|m| {
                let mut v: Vec<(f64, Stat)> = gs
                    .iter()
                    .filter(|g| &g.method == m && g.rho.mean.is_finite())
                    .map(|g| (g.rho.mean, f(g)))
                    .collect();
                v.sort_by(|a, b| a.0.total_cmp(&b.0));
                (m.to_uppercase(), v)
            })
            .collect()
    };
    let regimes = regimes(&gs);
    let vlines: Vec<(f64, &str)> = [
        (regimes.chaining_to_branching, "P2→P3 largest"),
        (regimes.branching_to_piling, "P3→P4 largest"),
        (regimes.z_reaches_4, "z = 4"),
    ]
    .into_iter()
    .filter_map(|(x, l)| x.map(|x| (x, l)))
    .collect();
    let mut emit = |name: &str,
                    title: &str,
                    xl: &str,
                    yl: &str,
                    series: Vec<Series>,
                    v: &[(f64, &str)]|
     -> Result<()> {
        bar.set_message(name.to_string());
        bar.inc(1);
        let png = out.join(format!("{name}.png"));
        chart(&png, title, xl, yl, &series, v)?;
        let mut rows = Vec::new();
        for (s, pts) in &series {
            for (x, y) in pts {
                rows.push(vec![
                    s.to_lowercase(),
                    x.to_string(),
                    y.mean.to_string(),
                    y.sem.to_string(),
                    y.n.to_string(),
                ]);
            }
        }
        csv(
            &out.join(format!("{name}.csv")),
            &[
                "method",
                xl.split(' ').next().unwrap_or("x"),
                "mean",
                "sem",
                "runs",
            ],
            &rows,
        )?;
        written.push(format!("{name}.png"));
        written.push(format!("{name}.csv"));
        Ok(())
    };
    let ca_only: Vec<Series> = by_theta(&|g| g.rho)
        .into_iter()
        .filter(|s| s.0 == "CA")
        .collect();
    if !ca_only.is_empty() {
        emit(
            "fig02_rho_theta_ca",
            "Fig. 2: solid fraction, CA",
            "theta_c (deg)",
            "rho",
            ca_only,
            &[],
        )?;
    }
    emit(
        "fig06_rho_theta",
        "Fig. 6: solid fraction",
        "theta_c (deg)",
        "rho",
        by_theta(&|g| g.rho),
        &[],
    )?;
    emit(
        "fig07_z_theta",
        "Fig. 7: coordination",
        "theta_c (deg)",
        "z",
        by_theta(&|g| g.z),
        &[],
    )?;
    emit(
        "fig08_a_theta",
        "Fig. 8: anisotropy",
        "theta_c (deg)",
        "a",
        by_theta(&|g| g.a),
        &[],
    )?;
    emit(
        "fig10_theta1_theta",
        "Fig. 10: major direction on [0, 90]",
        "theta_c (deg)",
        "theta1 (deg)",
        by_theta(&|g| g.theta1),
        &[],
    )?;
    emit(
        "fig11_z_rho",
        "Fig. 11: coordination against solid fraction",
        "rho",
        "z",
        by_rho(&|g| g.z),
        &vlines,
    )?;
    emit(
        "fig12_a_rho",
        "Fig. 12: anisotropy against solid fraction",
        "rho",
        "a",
        by_rho(&|g| g.a),
        &vlines,
    )?;
    emit(
        "fig13_theta1_rho",
        "Fig. 13: theta1 against solid fraction",
        "rho",
        "theta1 (deg)",
        by_rho(&|g| g.theta1),
        &vlines,
    )?;
    // Fig. 14: P_q(ρ), all methods pooled, one series per q.
    let mut pooled: Vec<&Group> = gs.iter().filter(|g| g.rho.mean.is_finite()).collect();
    pooled.sort_by(|a, b| a.rho.mean.total_cmp(&b.rho.mean));
    let pq: Vec<Series> = (1..=6)
        .map(|q| {
            (
                format!("P{q}"),
                pooled.iter().map(|g| (g.rho.mean, g.p_q[q])).collect(),
            )
        })
        .collect();
    {
        let png = out.join("fig14_pq_rho.png");
        chart(
            &png,
            "Fig. 14: connectivity against solid fraction",
            "rho",
            "P_q",
            &pq,
            &vlines,
        )?;
        let rows: Vec<Vec<String>> = pooled
            .iter()
            .map(|g| {
                [g.method.clone(), g.rho.mean.to_string()]
                    .into_iter()
                    .chain(pq_fields(g))
                    .collect()
            })
            .collect();
        csv(
            &out.join("fig14_pq_rho.csv"),
            &["method", "rho", "p0", "p1", "p2", "p3", "p4", "p5", "p6"],
            &rows,
        )?;
        written.push("fig14_pq_rho.png".into());
        written.push("fig14_pq_rho.csv".into());
    }
    // Fig. 15: connectivity diagrams at ρ = 0.5, 0.7, 0.8 (nearest group per method).
    for target in [0.5, 0.7, 0.8] {
        let picks: Vec<(String, &Group)> = methods
            .iter()
            .filter_map(|m| {
                gs.iter()
                    .filter(|g| &g.method == m && g.rho.mean.is_finite())
                    .min_by(|a, b| {
                        (a.rho.mean - target)
                            .abs()
                            .total_cmp(&(b.rho.mean - target).abs())
                    })
                    .map(|g| {
                        (
                            format!(
                                "{} (θc = {}°, ρ = {:.3})",
                                m.to_uppercase(),
                                g.theta_c,
                                g.rho.mean
                            ),
                            g,
                        )
                    })
            })
            .collect();
        let series: Vec<Series> = picks
            .iter()
            .map(|(n, g)| (n.clone(), (0..7).map(|q| (q as f64, g.p_q[q])).collect()))
            .collect();
        let name = format!("fig15_connectivity_rho{}", (target * 10.0).round() as i64);
        let png = out.join(format!("{name}.png"));
        chart(
            &png,
            &format!("Fig. 15: P_q near rho = {target}"),
            "q",
            "P_q",
            &series,
            &[],
        )?;
        let rows: Vec<Vec<String>> = picks
            .iter()
            .map(|(_, g)| {
                [
                    g.method.clone(),
                    g.theta_c.to_string(),
                    g.rho.mean.to_string(),
                ]
                .into_iter()
                .chain(pq_fields(g))
                .collect()
            })
            .collect();
        csv(
            &out.join(format!("{name}.csv")),
            &[
                "method", "theta_c", "rho", "p0", "p1", "p2", "p3", "p4", "p5", "p6",
            ],
            &rows,
        )?;
        written.push(format!("{name}.png"));
        written.push(format!("{name}.csv"));
    }
    // Fig. 9: p(θ) at θc = 0.
    let polar_series: Vec<(String, Vec<f64>)> = gs
        .iter()
        .filter(|g| g.theta_c == 0.0)
        .filter_map(|g| g.p_theta.clone().map(|h| (g.method.to_uppercase(), h)))
        .collect();
    if !polar_series.is_empty() {
        polar(
            &out.join("fig09_p_theta_polar.png"),
            "Fig. 9: p(theta) at theta_c = 0",
            &polar_series,
        )?;
        let mut rows = Vec::new();
        for (m, h) in &polar_series {
            for (i, p) in h.iter().enumerate() {
                rows.push(vec![
                    m.to_lowercase(),
                    (-85.0 + 5.0 * i as f64).to_string(),
                    p.to_string(),
                ]);
            }
        }
        csv(
            &out.join("fig09_p_theta_polar.csv"),
            &["method", "theta_deg", "p_per_rad"],
            &rows,
        )?;
        written.push("fig09_p_theta_polar.png".into());
        written.push("fig09_p_theta_polar.csv".into());
    }
    let json = serde_json::to_string_pretty(&regimes)? + "\n";
    crate::app::output::Sink::create(&out.join("regimes.json"))?.commit(json.as_bytes())?;
    written.push("regimes.json".into());
    Ok(written)
}
