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

pub(super) type Series = (String, Vec<(f64, Stat)>);

/// A figure with no curve to draw: its title and why, so the file a user
/// expects is there and says what is missing instead of inventing data.
pub(super) fn notice(path: &Path, title: &str, why: &str) -> Result<()> {
    let root = BitMapBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    root.titled(title, ("sans-serif", 20))?;
    root.draw(&Text::new(
        why.to_string(),
        (60, 220),
        ("sans-serif", 18).into_font().color(&BLACK),
    ))?;
    root.present()?;
    Ok(())
}

/// One line chart with error bars: series of (x, y ± sem).
pub(super) fn chart(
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
