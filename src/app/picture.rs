//! `granrec picture`: the paper's Fig. 5 as pictures of the beds. One
//! release sequence deposited by CA (a), that CA packing relaxed by CD (b)
//! and deposited by CD (c), each drawn with its contact network; the
//! relaxation's displacements as a picture and as a profile against depth
//! below the CA surface (§III: are the rearrangements in the upper layers?).
//! All or nothing, like `granrec figures`: the files are made beside `out`
//! and moved in once every one is written.

use crate::analysis::displacement::{self, DepthBin};
use crate::analysis::metrics::metric_contact_tol;
use crate::app::figures::register_font;
use crate::app::output::Staged;
use crate::deposition::{self, RunOutput};
use crate::observe::CdContactView;
use crate::scene::{Method, Scene};
use crate::world::bed::{Bed, Other};
use anyhow::Result;
use glam::DVec2;
use plotters::prelude::*;
use std::path::Path;

/// Pixels per diameter.
const SCALE: f64 = 24.0;
const MARGIN: f64 = 12.0;

/// What `picture` made: the files written, the relaxation's profile.
pub struct Pictures {
    pub written: Vec<String>,
    pub profile: Vec<DepthBin>,
}

/// Runs the three methods on `scene` (its method ignored) and writes the
/// pictures into `out`.
pub fn write_all(scene: &Scene, out: &Path) -> Result<Pictures> {
    register_font();
    // The staging directory first: a bad path costs no run.
    let stage = Staged::beside(out, "picture")?;
    let with = |m: Method| {
        let mut s = scene.clone();
        s.method = m;
        s
    };
    let ca = deposition::run(&with(Method::Ca), &mut ())?;
    let relax_scene = with(Method::CaRelax);
    let relaxed = deposition::run_on(&relax_scene, Some(ca.bed.clone()), &mut ())?;
    let cd = deposition::run(&with(Method::Cd), &mut ())?;

    let dir = stage.path();
    let d = scene.diameter();
    let height = [&ca.bed, &relaxed.bed, &cd.bed]
        .iter()
        .map(|b| top(b) / d)
        .fold(0.0, f64::max)
        + 1.0;
    let mut written = Vec::new();
    let tc = scene.theta_c_deg;
    let panels: [(&str, String, &RunOutput, Method); 3] = [
        (
            "fig05a_ca.png",
            format!("(a) CA, θc = {tc}°"),
            &ca,
            Method::Ca,
        ),
        (
            "fig05b_ca_relaxed.png",
            format!("(b) the CA packing relaxed by CD, θc = {tc}°"),
            &relaxed,
            Method::CaRelax,
        ),
        (
            "fig05c_cd.png",
            format!("(c) CD, θc = {tc}°"),
            &cd,
            Method::Cd,
        ),
    ];
    for (name, title, run, m) in panels {
        let title = format!(
            "{title}: ρ = {}, z = {:.3}",
            run.metrics.rho.map_or("—".into(), |r| format!("{r:.3}")),
            run.metrics.z
        );
        let contacts = (m != Method::Ca).then_some(run.contacts.as_slice());
        draw_bed(
            &dir.join(name),
            &title,
            &run.bed,
            height,
            d,
            &|_| RGBColor(170, 200, 235),
            &Network {
                tol: metric_contact_tol(&with(m)),
                cd: contacts,
            },
        )?;
        written.push(name.to_string());
    }
    // The relaxation's displacement field, on the relaxed bed.
    let disp = displacement::displacements(&ca.bed, &relaxed.bed, d);
    let largest = disp.iter().map(|x| x.1).fold(0.0, f64::max);
    let n_fixed = ca.bed.n_fixed;
    let colour = |i: usize| heat(disp[i - n_fixed].1 / largest.max(1e-12));
    draw_bed(
        &dir.join("fig05b_displacement.png"),
        &format!("(b) displacement of the relaxation (largest {largest:.2} d: red)"),
        &relaxed.bed,
        height,
        d,
        &colour,
        &Network { tol: 0.0, cd: None },
    )?;
    written.push("fig05b_displacement.png".into());
    let profile = displacement::profile(&ca.bed, &relaxed.bed, d, 1.0);
    profile_csv(&dir.join("fig05b_displacement_profile.csv"), &profile)?;
    profile_png(&dir.join("fig05b_displacement_profile.png"), &profile, tc)?;
    written.push("fig05b_displacement_profile.csv".into());
    written.push("fig05b_displacement_profile.png".into());

    stage.commit(out, &written)?;
    Ok(Pictures { written, profile })
}

fn top(bed: &Bed) -> f64 {
    (0..bed.len())
        .map(|i| bed.pos[i].y + bed.radius[i])
        .fold(0.0, f64::max)
}

/// Blue (0) through green to red (1).
fn heat(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let h = (1.0 - t) * 240.0 / 360.0;
    let c = HSLColor(h, 0.85, 0.5).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

/// The contact network to draw: the CD contacts of the last step (line
/// width by normal impulse), or the bed's geometric contacts within `tol`.
struct Network<'a> {
    tol: f64,
    cd: Option<&'a [CdContactView]>,
}

fn draw_bed(
    path: &Path,
    title: &str,
    bed: &Bed,
    height_d: f64,
    d: f64,
    colour: &dyn Fn(usize) -> RGBColor,
    net: &Network,
) -> Result<()> {
    let w = bed.width / d;
    let size = (
        (w * SCALE + 2.0 * MARGIN) as u32,
        (height_d * SCALE + 2.0 * MARGIN + 30.0) as u32,
    );
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 18))?;
    let ph = height_d * SCALE + 2.0 * MARGIN;
    let px = |p: DVec2| -> (i32, i32) {
        (
            (MARGIN + p.x / d * SCALE) as i32,
            (ph - MARGIN - p.y / d * SCALE) as i32,
        )
    };
    for i in 0..bed.len() {
        let fill = if bed.is_fixed(i) {
            RGBColor(150, 150, 160)
        } else {
            colour(i)
        };
        let r = (bed.radius[i] / d * SCALE) as i32;
        root.draw(&Circle::new(px(bed.pos[i]), r, fill.filled()))?;
        root.draw(&Circle::new(px(bed.pos[i]), r, RGBColor(90, 90, 100)))?;
    }
    let segment = |a: DVec2, b: DVec2, width: u32| -> Result<()> {
        root.draw(&PathElement::new(
            vec![px(a), px(b)],
            ShapeStyle::from(&RGBColor(200, 30, 30)).stroke_width(width),
        ))?;
        Ok(())
    };
    match net.cd {
        Some(contacts) => {
            let largest = contacts.iter().map(|c| c.rn).fold(0.0, f64::max);
            for c in contacts.iter().filter(|c| c.rn > 0.0) {
                let a = bed.pos[c.a];
                let b = match c.b {
                    Other::Body(j) => a - c.normal * (bed.radius[c.a] + bed.radius[j] + c.gap),
                    Other::Floor => a - c.normal * (bed.radius[c.a] + c.gap),
                };
                let width = 1 + (4.0 * c.rn / largest.max(1e-300)).round() as u32;
                segment(a, b, width)?;
            }
        }
        None if net.tol > 0.0 => {
            for c in bed.contacts(net.tol) {
                let a = bed.pos[c.a];
                let b = match c.b {
                    Other::Body(j) => bed.pos[j] + DVec2::new(c.shift, 0.0),
                    Other::Floor => DVec2::new(a.x, 0.0),
                };
                segment(a, b, 2)?;
            }
        }
        None => {}
    }
    root.present()?;
    Ok(())
}

fn profile_csv(path: &Path, p: &[DepthBin]) -> Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record([
        "depth_d",
        "disks",
        "mean_displacement_d",
        "max_displacement_d",
        "moved_fraction",
    ])?;
    for b in p {
        w.write_record([
            b.depth_d.to_string(),
            b.disks.to_string(),
            b.mean_d.to_string(),
            b.max_d.to_string(),
            b.moved_fraction.to_string(),
        ])?;
    }
    w.flush()?;
    Ok(())
}

fn profile_png(path: &Path, p: &[DepthBin], tc: f64) -> Result<()> {
    let root = BitMapBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let depth = p.last().map_or(1.0, |b| b.depth_d + 1.0);
    let largest = p.iter().map(|b| b.mean_d).fold(1e-6, f64::max);
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!("Relaxation of the CA packing by CD, θc = {tc}°"),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..largest * 1.1, depth..0.0)?;
    c.configure_mesh()
        .x_desc("mean displacement (d)")
        .y_desc("depth below the CA surface (d)")
        .label_style(("sans-serif", 14))
        .draw()?;
    c.draw_series(LineSeries::new(
        p.iter().map(|b| (b.mean_d, b.depth_d + 0.5)),
        BLUE.stroke_width(2),
    ))?
    .label("mean over the disks of a 1 d band")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLUE.stroke_width(2)));
    c.draw_series(
        p.iter()
            .map(|b| Circle::new((b.mean_d, b.depth_d + 0.5), 3, BLUE.filled())),
    )?;
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    root.present()?;
    Ok(())
}
