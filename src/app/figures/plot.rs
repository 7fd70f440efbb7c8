//! Drawing one figure: a chart of curves with error bars, a polar plot,
//! and the CSV beside each PNG.

use super::*;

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

/// One point of a curve: its abscissa, the value with its standard error,
/// and the critical angle of the group it comes from (which decides where
/// the curve is broken, [`segments`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct Point {
    pub x: f64,
    pub y: Stat,
    pub theta_c: f64,
}

/// A named curve, its points in drawing order.
pub(super) type Series = (String, Vec<Point>);

/// The pieces of a curve that are drawn as lines: its finite points in
/// order, broken between two consecutive points wherever the curve's own
/// angle groups between their two θc have a hole: a step wider than
/// [`GRID`] and than 1.5× the curve's finest step (one angle missing from
/// a regular grid doubles a step; a sweep every 10° is not a hole every
/// 10°). CD's 0° to 9° while the runs between are not done is one. A line
/// across a hole would draw values no run measured; `comparison.md` does
/// not interpolate across one either. Along ρ, neighbours need not be
/// neighbours in θc (ρ(θc) is noisy), so the test is on the angles between
/// them, not on their difference.
pub(super) fn segments(points: &[Point]) -> Vec<Vec<(f64, f64)>> {
    // The sweep's grid is every group's angle; the holes are in the angles
    // with a value.
    let sorted = |valued: bool| {
        let mut v: Vec<f64> = points
            .iter()
            .filter(|p| !valued || p.y.mean.is_finite())
            .map(|p| p.theta_c)
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (all, grid) = (sorted(false), sorted(true));
    let finest = all
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let wide = GRID.max(1.5 * finest);
    let joined = |a: f64, b: f64| {
        let (lo, hi) = (a.min(b), a.max(b));
        let inside: Vec<f64> = grid
            .iter()
            .copied()
            .filter(|&t| t >= lo && t <= hi)
            .collect();
        inside.windows(2).all(|w| w[1] - w[0] <= wide)
    };
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut last: Option<f64> = None;
    for p in points.iter().filter(|p| p.y.mean.is_finite()) {
        match (last, out.last_mut()) {
            (Some(t), Some(seg)) if joined(t, p.theta_c) => seg.push((p.x, p.y.mean)),
            _ => out.push(vec![(p.x, p.y.mean)]),
        }
        last = Some(p.theta_c);
    }
    out
}

/// A figure with no curve to draw: its title and why, so the file a user
/// expects is there and says what is missing instead of inventing data.
pub(super) fn notice(path: &Path, title: &str, why: &str) -> Result<()> {
    let root = BitMapBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    root.titled(&pretty(title), ("sans-serif", 20))?;
    root.draw(&Text::new(
        pretty(why),
        (60, 220),
        ("sans-serif", 18).into_font().color(&BLACK),
    ))?;
    root.present()?;
    Ok(())
}

/// A label as the paper writes it: the ASCII names of the CSV columns
/// (`theta_c`, `theta1`, `rho`, `deg`) in their symbols.
pub(super) fn pretty(s: &str) -> String {
    s.replace("theta_c", "θc")
        .replace("theta1", "θ1")
        .replace("theta", "θ")
        .replace("rho", "ρ")
        .replace("(deg)", "(°)")
}

/// A figure's axis ranges as the paper draws them, where it is known
/// (from its tick labels or text); a range grows to hold data beyond it,
/// so nothing is clipped. `None`: the data's range.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Axes {
    pub x: Option<(f64, f64)>,
    pub y: Option<(f64, f64)>,
}

/// One line chart with error bars: series of (x, y ± sem).
pub(super) fn chart(
    path: &Path,
    title: &str,
    (xlabel, ylabel): (&str, &str),
    axes: Axes,
    series: &[Series],
    vlines: &[(f64, &str)],
) -> Result<()> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|(_, s)| s.iter().map(|p| (p.x, p.y.mean)))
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
    // The legend goes in the corner that covers none of the data; where
    // every corner covers some, it goes beside the plot (the picture grows
    // by its width), so it never hides a curve and the axes keep their range.
    let labels: Vec<&str> = series.iter().map(|s| s.0.as_str()).collect();
    let (bw, bh) = legend_box(&labels);
    // The paper's range, grown (with the usual padding) where data lie
    // beyond it.
    let fit = |paper: Option<(f64, f64)>, lo: f64, hi: f64, pad: f64| match paper {
        Some((a, b)) => (
            if lo < a { lo - pad } else { a },
            if hi > b { hi + pad } else { b },
        ),
        None => (lo - pad, hi + pad),
    };
    let (xr, yr) = (fit(axes.x, x0, x1, dx), fit(axes.y, y0, y1, dy));
    let (corner, covered) = legend_corner(series, (bw, bh), xr, yr);
    let side = if covered > 0 {
        (bw * 640.0) as u32 + 16
    } else {
        0
    };
    let root = BitMapBackend::new(path, (720 + side, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let (plot, beside) = root.split_horizontally(720);
    // Regime lines are labelled in a strip above the plot area, one row
    // each, so a label never covers a curve.
    let plot = plot.titled(&pretty(title), ("sans-serif", 20))?;
    let mut c = ChartBuilder::on(&plot)
        .margin(12)
        .margin_top(4 + 14 * vlines.len() as u32)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    c.configure_mesh()
        .x_desc(pretty(xlabel))
        .y_desc(pretty(ylabel))
        .label_style(("sans-serif", 14))
        .draw()?;
    // Each regime line carries its label and its ρ above the plot area,
    // the k-th line's one row below the previous one's (close lines'
    // labels do not overlap), joined to the line by a tick.
    for (k, &(x, label)) in vlines.iter().enumerate() {
        c.draw_series(LineSeries::new(
            [(x, yr.0), (x, yr.1)],
            BLACK.mix(0.45).stroke_width(1),
        ))?;
        // Backend pixels are absolute; `plot` starts below the title.
        let (bx, by) = plot.get_base_pixel();
        let (px, top) = c.backend_coord(&(x, yr.1));
        let (px, top) = (px - bx, top - by);
        let row = top - 14 * (vlines.len() - k) as i32;
        plot.draw(&PathElement::new(
            vec![(px, row + 6), (px, top)],
            BLACK.mix(0.45).stroke_width(1),
        ))?;
        plot.draw(&Text::new(
            format!("{} ({:.3})", pretty(label), x),
            (px + 3, row),
            ("sans-serif", 12).into_font().color(&BLACK.mix(0.8)),
        ))?;
    }
    for (k, (name, s)) in series.iter().enumerate() {
        let col = COLORS[k % COLORS.len()];
        let marks: Vec<(f64, f64)> = s
            .iter()
            .filter(|p| p.y.mean.is_finite())
            .map(|p| (p.x, p.y.mean))
            .collect();
        // A second family of series (beyond the six colours, as CD's
        // curves beside CA's in Fig. 14) is dashed with open markers. The
        // legend entry goes with the first piece of the curve only.
        let dashed = k >= COLORS.len();
        for (i, line) in segments(s).into_iter().enumerate() {
            let drawn = if dashed {
                c.draw_series(DashedLineSeries::new(line, 6, 4, col.stroke_width(2)))?
            } else {
                c.draw_series(LineSeries::new(line, col.stroke_width(2)))?
            };
            if i == 0 {
                let len = if dashed { 7 } else { 18 };
                drawn.label(name.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + len, y)], col.stroke_width(2))
                });
            }
        }
        if dashed {
            c.draw_series(
                marks
                    .iter()
                    .map(|&p| Circle::new(p, 3, col.stroke_width(1))),
            )?;
        } else {
            c.draw_series(marks.iter().map(|&p| Circle::new(p, 3, col.filled())))?;
        }
        c.draw_series(
            s.iter()
                .filter(|p| p.y.sem.is_finite() && p.y.sem > 0.0)
                .map(|p| {
                    PathElement::new(
                        vec![(p.x, p.y.mean - p.y.sem), (p.x, p.y.mean + p.y.sem)],
                        col.stroke_width(1),
                    )
                }),
        )?;
    }
    if side == 0 {
        c.configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    } else {
        // Beside the plot, level with its top: the curves in their colours.
        let entries = series
            .iter()
            .enumerate()
            .map(|(k, s)| (s.0.as_str(), COLORS[k % COLORS.len()].to_rgba()));
        for (k, (label, col)) in entries.enumerate() {
            let y = 50 + 20 * k as i32;
            let len = if k < COLORS.len() { 18 } else { 7 };
            beside.draw(&PathElement::new(
                vec![(4, y), (4 + len, y)],
                col.stroke_width(2),
            ))?;
            beside.draw(&Text::new(
                label.to_string(),
                (28, y - 8),
                ("sans-serif", 14).into_font().color(&BLACK),
            ))?;
        }
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The legend's size as a fraction of the plot area's width and height,
/// estimated from its labels: about 7 px a character and 20 px a line, on
/// a plot area of about 640 × 400 px.
pub(super) fn legend_box(labels: &[&str]) -> (f64, f64) {
    let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    (
        ((chars as f64 * 7.0 + 50.0) / 640.0).min(0.9),
        ((labels.len() as f64 * 20.0 + 12.0) / 400.0).min(0.9),
    )
}

/// The corner of the plot (x and y ranges `x`, `y`) whose legend box of
/// size `(w, h)` covers the least of the data (its points, their error bars
/// and the curves between them, sampled), and how many samples it covers;
/// ties go to the upper right, then upper left, lower right, lower left.
pub(super) fn legend_corner(
    series: &[Series],
    (w, h): (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> (SeriesLabelPosition, usize) {
    // The data in the unit square (0, 0 lower left).
    let unit = |px: f64, py: f64| ((px - x.0) / (x.1 - x.0), (py - y.0) / (y.1 - y.0));
    let mut pts = Vec::new();
    for (_, s) in series {
        for p in s
            .iter()
            .filter(|p| p.y.mean.is_finite() && p.y.sem.is_finite())
        {
            pts.push(unit(p.x, p.y.mean - p.y.sem));
            pts.push(unit(p.x, p.y.mean + p.y.sem));
        }
        for line in segments(s) {
            let line: Vec<(f64, f64)> = line.into_iter().map(|(px, py)| unit(px, py)).collect();
            for pair in line.windows(2) {
                for k in 0..=16 {
                    let t = k as f64 / 16.0;
                    pts.push((
                        pair[0].0 + t * (pair[1].0 - pair[0].0),
                        pair[0].1 + t * (pair[1].1 - pair[0].1),
                    ));
                }
            }
            pts.extend(line);
        }
    }
    let corners = [
        (SeriesLabelPosition::UpperRight, (1.0 - w, 1.0 - h)),
        (SeriesLabelPosition::UpperLeft, (0.0, 1.0 - h)),
        (SeriesLabelPosition::LowerRight, (1.0 - w, 0.0)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.0)),
    ];
    let covered = |(cx, cy): (f64, f64)| {
        pts.iter()
            .filter(|p| p.0 >= cx && p.0 <= cx + w && p.1 >= cy && p.1 <= cy + h)
            .count()
    };
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (pos, at) in corners {
        let n = covered(at);
        if n < best.1 {
            best = (pos, n);
        }
    }
    best
}

/// The seven mean P_q of a group as CSV fields.
pub(super) fn pq_fields(g: &Group) -> impl Iterator<Item = String> + '_ {
    (0..7).map(|q| g.p_q[q].mean.to_string())
}

/// Writes a CSV file through the CSV writer (quoting where needed).
pub(super) fn csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut t = crate::app::output::Csv::new(header)?;
    for r in rows {
        t.row(r)?;
    }
    crate::app::output::Sink::create(path)?.commit(&t.into_bytes()?)
}

/// The polar diagram of p(θ) (Fig. 9): the folded histogram drawn on the
/// upper half and mirrored (a normal and its opposite are one direction).
pub(super) fn polar(path: &Path, title: &str, series: &[(String, Vec<f64>)]) -> Result<()> {
    let rmax = series
        .iter()
        .flat_map(|(_, h)| h.iter().cloned())
        .fold(0.0, f64::max)
        .max(1e-9)
        * 1.1;
    let root = BitMapBackend::new(path, (560, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(pretty(title), ("sans-serif", 20))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn point(x: f64, y: f64, theta_c: f64) -> Point {
        Point {
            x,
            y: Stat {
                mean: y,
                sem: 0.0,
                n: 1,
            },
            theta_c,
        }
    }

    fn series(points: &[(f64, f64)]) -> Vec<Series> {
        // Along θc with no hole: x is the angle.
        let s = points.iter().map(|&(x, y)| point(x, y, x)).collect();
        vec![("a curve".to_string(), s)]
    }

    fn corner(points: &[(f64, f64)]) -> SeriesLabelPosition {
        let (pos, covered) = legend_corner(&series(points), (0.3, 0.2), (0.0, 1.0), (0.0, 1.0));
        assert_eq!(covered, 0, "{pos:?}");
        pos
    }

    #[test]
    fn the_legend_goes_where_the_data_are_not() {
        let name = |p: SeriesLabelPosition| format!("{p:?}");
        // A curve rising to the upper right: the upper left is free.
        assert_eq!(name(corner(&[(0.0, 0.0), (1.0, 1.0)])), "UpperLeft");
        // Falling from the upper left: the upper right is free.
        assert_eq!(name(corner(&[(0.0, 1.0), (1.0, 0.0)])), "UpperRight");
        // High across the whole width: a lower corner.
        assert!(name(corner(&[(0.0, 0.9), (0.5, 0.95), (1.0, 0.9)])).starts_with("Lower"));
        // A curve through every corner: each covers some of it.
        let zigzag = series(&[(0.0, 0.0), (0.1, 1.0), (0.9, 0.0), (1.0, 1.0)]);
        let (_, covered) = legend_corner(&zigzag, (0.3, 0.2), (0.0, 1.0), (0.0, 1.0));
        assert!(covered > 0);
    }

    #[test]
    fn a_curve_breaks_across_a_hole_in_its_angles_and_nowhere_else() {
        // Along θc: 0, then 9 to 13.5 every 2.25 (the sweep's state with
        // 2.25 to 6.75 not run): the line stops at 0 and resumes at 9.
        let along: Vec<Point> = [0.0, 9.0, 11.25, 13.5]
            .iter()
            .map(|&t| point(t, 1.0 - t / 100.0, t))
            .collect();
        let pieces = segments(&along);
        assert_eq!(pieces.len(), 2, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 1.0)]);
        assert_eq!(pieces[1].len(), 3);
        // A step of GRID joins on a finer grid; one just wider breaks.
        let four = |b: f64| {
            let pts: Vec<Point> = [0.0, 1.0, 2.0, 2.0 + b]
                .iter()
                .map(|&t| point(t, 0.0, t))
                .collect();
            segments(&pts).len()
        };
        assert_eq!(four(GRID), 1);
        assert_eq!(four(GRID + 1e-9), 2);
        // A sweep every 10° is one line; without 50° it is two.
        let every = |skip: f64| {
            let pts: Vec<Point> = (0..10)
                .map(|k| 10.0 * f64::from(k))
                .filter(|&t| t != skip)
                .map(|t| point(t, 0.0, t))
                .collect();
            segments(&pts).len()
        };
        assert_eq!(every(-1.0), 1);
        assert_eq!(every(50.0), 2);
        // Along ρ, neighbours out of order in θc (noise) stay joined when
        // every angle between them is there: 40 and 42.25 swap places.
        let by_rho: Vec<Point> = [(0.60, 37.75), (0.61, 42.25), (0.62, 40.0), (0.63, 44.5)]
            .iter()
            .map(|&(rho, t)| point(rho, 4.0, t))
            .collect();
        assert_eq!(segments(&by_rho).len(), 1);
        // ... and break where the angles between them have a hole.
        let holed: Vec<Point> = [(0.76, 13.5), (0.78, 11.25), (0.80, 9.0), (0.85, 0.0)]
            .iter()
            .map(|&(rho, t)| point(rho, 4.0, t))
            .collect();
        assert_eq!(segments(&holed).len(), 2);
        // A point without a value is not drawn and leaves a hole: 9 and
        // 13.5 are 4.5 apart once 11.25 has none.
        let mut gap = along.clone();
        gap[2].y.mean = f64::NAN;
        assert_eq!(segments(&gap).len(), 3);
    }
}
