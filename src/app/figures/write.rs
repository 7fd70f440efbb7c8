//! Every figure of the paper from the groups: which curve goes in which
//! figure, with its axes, ranges and regime lines.

use super::*;

pub(super) fn write_into(
    gs: &[Group],
    out: &Path,
    bar: &indicatif::ProgressBar,
) -> Result<Vec<String>> {
    let gs = gs.to_vec();
    // The series: the paper's substrate first (so CA and CD keep their
    // colours whatever else the results hold), then by name.
    let methods: Vec<String> = {
        let mut m: Vec<(bool, String)> = gs
            .iter()
            .map(|g| (g.substrate != "row", g.name()))
            .collect();
        m.sort();
        m.dedup();
        m.into_iter().map(|(_, n)| n).collect()
    };
    let mut written = Vec::new();
    let by_theta = |f: &dyn Fn(&Group) -> Stat| -> Vec<Series> {
        methods
            .iter()
            .map(|m| {
                (
                    super::label(m),
                    gs.iter()
                        .filter(|g| &g.name() == m)
                        .map(|g| Point {
                            x: g.theta_c,
                            y: f(g),
                            theta_c: g.theta_c,
                        })
                        .collect(),
                )
            })
            .collect()
    };
    let by_rho = |f: &dyn Fn(&Group) -> Stat| -> Vec<Series> {
        methods
            .iter()
            .map(|m| {
                let mut v: Vec<Point> = gs
                    .iter()
                    .filter(|g| &g.name() == m && g.rho.mean.is_finite())
                    .map(|g| Point {
                        x: g.rho.mean,
                        y: f(g),
                        theta_c: g.theta_c,
                    })
                    .collect();
                v.sort_by(|a, b| a.x.total_cmp(&b.x));
                (super::label(m), v)
            })
            .collect()
    };
    // The curves (series of more than one group), two at most where they
    // share a figure by families (solid, dashed: Fig. 14).
    let curves: Vec<&String> = methods
        .iter()
        .filter(|m| gs.iter().filter(|g| &&g.name() == m).count() > 1)
        .collect();
    let families: Vec<&String> = curves.iter().take(2).copied().collect();
    // Regimes are read off each method's own groups (pooling CA and CD
    // along ρ would mix two noisy sequences). Lines are drawn for the
    // curves, named by method where there are several.
    let regimes: BTreeMap<String, Regimes> = methods
        .iter()
        .map(|m| {
            let own: Vec<Group> = gs.iter().filter(|g| &g.name() == m).cloned().collect();
            (m.clone(), regimes(&own))
        })
        .collect();
    let vlabels: Vec<(f64, String)> = curves
        .iter()
        .flat_map(|m| {
            let r = &regimes[*m];
            let who = if curves.len() > 1 {
                format!("{}: ", super::label(m))
            } else {
                String::new()
            };
            [
                (r.chaining_to_branching, "P2→P3 largest"),
                (r.branching_to_piling, "P3→P4 largest"),
                (r.z_reaches_4, "z = 4"),
            ]
            .into_iter()
            .filter_map(move |(x, l)| x.map(|x| (x, format!("{who}{l}"))))
            .collect::<Vec<_>>()
        })
        .collect();
    let vlines: Vec<(f64, &str)> = vlabels.iter().map(|(x, l)| (*x, l.as_str())).collect();
    let mut emit = |name: &str,
                    title: &str,
                    (xl, yl): (&str, &str),
                    axes: Axes,
                    series: Vec<Series>,
                    v: &[(f64, &str)]|
     -> Result<()> {
        bar.set_message(name.to_string());
        bar.inc(1);
        let png = out.join(format!("{name}.png"));
        chart(&png, title, (xl, yl), axes, &series, v)?;
        // Along ρ, each row also names its angle group.
        let x_name = xl.split(' ').next().unwrap_or("x");
        let along_theta = x_name == "theta_c";
        let mut rows = Vec::new();
        for (s, pts) in &series {
            for p in pts {
                let mut row = vec![super::key(s), p.x.to_string()];
                if !along_theta {
                    row.push(p.theta_c.to_string());
                }
                row.extend([p.y.mean.to_string(), p.y.sem.to_string(), p.y.n.to_string()]);
                rows.push(row);
            }
        }
        let mut header = vec!["method", x_name];
        if !along_theta {
            header.push("theta_c");
        }
        header.extend(["mean", "sem", "runs"]);
        csv(&out.join(format!("{name}.csv")), &header, &rows)?;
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
            ("theta_c (deg)", "rho"),
            Axes {
                x: Some((0.0, 90.0)),
                y: None,
            },
            ca_only,
            &[],
        )?;
    }
    emit(
        "fig06_rho_theta",
        "Fig. 6: solid fraction",
        ("theta_c (deg)", "rho"),
        Axes {
            x: Some((0.0, 90.0)),
            y: None,
        },
        by_theta(&|g| g.rho),
        &[],
    )?;
    emit(
        "fig07_z_theta",
        "Fig. 7: coordination",
        ("theta_c (deg)", "z"),
        Axes {
            x: Some((0.0, 90.0)),
            y: Some((2.0, 6.0)),
        },
        by_theta(&|g| g.z),
        &[],
    )?;
    emit(
        "fig08_a_theta",
        "Fig. 8: anisotropy",
        ("theta_c (deg)", "a"),
        Axes {
            x: Some((0.0, 90.0)),
            y: None,
        },
        by_theta(&|g| g.a),
        &[],
    )?;
    emit(
        "fig10_theta1_theta",
        "Fig. 10: major direction on [0, 90]",
        ("theta_c (deg)", "theta1 (deg)"),
        Axes {
            x: Some((0.0, 90.0)),
            y: None,
        },
        by_theta(&|g| g.theta1),
        &[],
    )?;
    emit(
        "fig11_z_rho",
        "Fig. 11: coordination against solid fraction",
        ("rho", "z"),
        Axes {
            x: Some((0.2, 1.0)),
            y: Some((2.0, 6.0)),
        },
        by_rho(&|g| g.z),
        &vlines,
    )?;
    emit(
        "fig12_a_rho",
        "Fig. 12: anisotropy against solid fraction",
        ("rho", "a"),
        Axes {
            x: Some((0.2, 1.0)),
            y: None,
        },
        by_rho(&|g| g.a),
        &vlines,
    )?;
    emit(
        "fig13_theta1_rho",
        "Fig. 13: theta1 against solid fraction",
        ("rho", "theta1 (deg)"),
        Axes {
            x: Some((0.2, 1.0)),
            y: None,
        },
        by_rho(&|g| g.theta1),
        &vlines,
    )?;
    // Fig. 14: P_q(ρ), one series per method and q (a second method's
    // dashed), each method's groups sorted by ρ.
    // Two families at most (solid, dashed); a single group, or a third
    // series, is in the CSV.
    let pq: Vec<Series> = families
        .iter()
        .flat_map(|&m| {
            let mut own: Vec<&Group> = gs
                .iter()
                .filter(|g| &g.name() == m && g.rho.mean.is_finite())
                .collect();
            own.sort_by(|a, b| a.rho.mean.total_cmp(&b.rho.mean));
            let prefix = if families.len() > 1 {
                format!("{} ", super::label(m))
            } else {
                String::new()
            };
            (1..=6)
                .map(|q| {
                    (
                        format!("{prefix}P{q}"),
                        own.iter()
                            .map(|g| Point {
                                x: g.rho.mean,
                                y: g.p_q[q],
                                theta_c: g.theta_c,
                            })
                            .collect(),
                    )
                })
                .collect::<Vec<Series>>()
        })
        .collect();
    {
        let png = out.join("fig14_pq_rho.png");
        let title = "Fig. 14: connectivity against solid fraction";
        if pq.is_empty() {
            // A results file with one angle group per method (a sweep's
            // first runs) has no curve along ρ: say so, as Fig. 15 does.
            notice(
                &png,
                title,
                "no method has two angle groups in these results: no curve along rho (the CSV has the groups)",
            )?;
        } else {
            chart(
                &png,
                title,
                ("rho", "P_q"),
                Axes {
                    x: Some((0.2, 1.0)),
                    y: Some((0.0, 1.0)),
                },
                &pq,
                &vlines,
            )?;
        }
        let mut pooled: Vec<&Group> = gs.iter().filter(|g| g.rho.mean.is_finite()).collect();
        pooled.sort_by(|a, b| {
            a.name()
                .cmp(&b.name())
                .then(a.rho.mean.total_cmp(&b.rho.mean))
        });
        let rows: Vec<Vec<String>> = pooled
            .iter()
            .map(|g| {
                [g.name(), g.rho.mean.to_string()]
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
    // Fig. 15: connectivity diagrams at ρ = 0.5, 0.7, 0.8, each method's
    // P_q interpolated to that ρ between its two bracketing groups; a method
    // whose ρ(θc) does not reach it has no curve (never an extrapolation).
    for target in [0.5, 0.7, 0.8] {
        let picks: Vec<ConnectivityAt> = methods
            .iter()
            .filter_map(|m| connectivity_at(&gs, m, target))
            .collect();
        let label = |c: &ConnectivityAt| {
            if c.theta_c[0] == c.theta_c[1] {
                format!("{} (θc = {}°)", super::label(&c.method), c.theta_c[0])
            } else {
                format!(
                    "{} (between θc = {}° and {}°)",
                    super::label(&c.method),
                    c.theta_c[0],
                    c.theta_c[1]
                )
            }
        };
        let series: Vec<Series> = picks
            .iter()
            // One interpolation, one bracket: the line is never broken.
            .map(|c| {
                let points = (0..7)
                    .map(|q| Point {
                        x: q as f64,
                        y: c.p_q[q],
                        theta_c: c.theta_c[0],
                    })
                    .collect();
                (label(c), points)
            })
            .collect();
        let name = format!("fig15_connectivity_rho{}", (target * 10.0).round() as i64);
        let png = out.join(format!("{name}.png"));
        let title = format!("Fig. 15: P_q at rho = {target}");
        if series.is_empty() {
            notice(
                &png,
                &title,
                &format!("no method's rho(theta_c) reaches rho = {target} in these results"),
            )?;
        } else {
            // The paper's panels: q = 0…6, P_q up to 0.7.
            let axes = Axes {
                x: Some((0.0, 6.0)),
                y: Some((0.0, 0.7)),
            };
            chart(&png, &title, ("q", "P_q"), axes, &series, &[])?;
        }
        let rows: Vec<Vec<String>> = picks
            .iter()
            .map(|c| {
                [
                    c.method.clone(),
                    c.rho.to_string(),
                    c.theta_c[0].to_string(),
                    c.theta_c[1].to_string(),
                ]
                .into_iter()
                .chain((0..7).map(|q| c.p_q[q].mean.to_string()))
                .chain((0..7).map(|q| c.p_q[q].sem.to_string()))
                .collect()
            })
            .collect();
        csv(
            &out.join(format!("{name}.csv")),
            &[
                "method",
                "rho",
                "theta_c_from",
                "theta_c_to",
                "p0",
                "p1",
                "p2",
                "p3",
                "p4",
                "p5",
                "p6",
                "p0_sem",
                "p1_sem",
                "p2_sem",
                "p3_sem",
                "p4_sem",
                "p5_sem",
                "p6_sem",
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
        .filter_map(|g| g.p_theta.clone().map(|h| (super::label(&g.name()), h)))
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
                    super::key(m),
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
