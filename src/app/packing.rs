//! Packings in and out of granrec: the final bed as CSV (granrec's own, read
//! back by `--packing-in`) or as extended XYZ (OVITO opens it: the box as
//! its `Lattice`, periodic in x, a radius per particle), and its contacts
//! as CSV (for CD with their impulses).
//!
//! Positions and radii are in metres, impulses in N·s (the rolling torque's
//! in N·m·s), as the run computed them; numbers are written in Rust's
//! shortest exact form, so a packing read back is the packing written, bit
//! for bit.

use crate::app::output::Csv;
use crate::observe::{CdContactView, ContactStatus};
use crate::scene::{Scene, SubstrateKind};
use crate::world::bed::{Bed, Other};
use crate::world::grid::Grid;
use anyhow::{Context, Result, bail};
use glam::DVec2;
use std::path::Path;

/// The file formats `--packing-out` writes, by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Xyz,
}

impl Format {
    /// The format a path's extension names (`.csv` or `.xyz`).
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => Ok(Format::Csv),
            Some(e) if e.eq_ignore_ascii_case("xyz") => Ok(Format::Xyz),
            _ => bail!(
                "packing file {}: name it .csv (granrec's CSV) or .xyz (extended XYZ, for OVITO)",
                path.display()
            ),
        }
    }
}

/// A number in its shortest exact form (it reads back bit for bit), in
/// exponent notation when plain notation would be long.
fn num(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e7).contains(&a) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// The header of a packing CSV.
pub const CSV_HEADER: [&str; 5] = ["id", "x", "y", "r", "fixed"];

/// The bed as CSV: one row per disk, `id` its index (substrate disks
/// first), `fixed` 1 for a substrate disk and 0 for a deposited one.
pub fn to_csv(bed: &Bed) -> Result<Vec<u8>> {
    let mut csv = Csv::new(&CSV_HEADER)?;
    for i in 0..bed.len() {
        let p = bed.pos[i];
        csv.row([
            i.to_string(),
            num(p.x),
            num(p.y),
            num(bed.radius[i]),
            u8::from(bed.is_fixed(i)).to_string(),
        ])?;
    }
    csv.into_bytes()
}

/// The bed as extended XYZ: the periodic box `W × H` (H the bed's top) as
/// the lattice, `z = 0`, with each disk's id, radius and whether it is fixed.
pub fn to_xyz(bed: &Bed) -> String {
    let top = (0..bed.len())
        .map(|i| bed.pos[i].y + bed.radius[i])
        .fold(0.0, f64::max);
    let mut s = format!(
        "{}\nLattice=\"{} 0 0 0 {} 0 0 0 1\" Properties=id:I:1:pos:R:3:radius:R:1:fixed:I:1 pbc=\"T F F\"\n",
        bed.len(),
        num(bed.width),
        num(top)
    );
    for i in 0..bed.len() {
        let p = bed.pos[i];
        s.push_str(&format!(
            "{i} {} {} 0 {} {}\n",
            num(p.x),
            num(p.y),
            num(bed.radius[i]),
            u8::from(bed.is_fixed(i))
        ));
    }
    s
}

/// The bed's contacts as CSV: `a`, `b` (a disk's id or `floor`), the unit
/// normal from b to a, the gap (m). With the last CD step's contacts
/// (`cd`), every contact that step had, with its impulses and status; else
/// (a CA packing) the geometric contacts within `tol`, impulse fields empty.
pub fn contacts_csv(bed: &Bed, cd: Option<&[CdContactView]>, tol: f64) -> Result<Vec<u8>> {
    let mut csv = Csv::new(&["a", "b", "nx", "ny", "gap", "rn", "rt", "m", "status"])?;
    let other = |b: Other| match b {
        Other::Body(j) => j.to_string(),
        Other::Floor => "floor".to_string(),
    };
    let mut row = |a: usize, b: Other, n: DVec2, gap: f64, load: Option<[String; 4]>| {
        let [rn, rt, m, status] = load.unwrap_or_default();
        csv.row([
            a.to_string(),
            other(b),
            num(n.x),
            num(n.y),
            num(gap),
            rn,
            rt,
            m,
            status,
        ])
    };
    match cd {
        Some(views) => {
            for c in views {
                let status = match c.status {
                    ContactStatus::Open => "open",
                    ContactStatus::Stick => "stick",
                    ContactStatus::Rolling => "rolling",
                    ContactStatus::Sliding => "sliding",
                };
                let load = [num(c.rn), num(c.rt), num(c.m), status.to_string()];
                row(c.a, c.b, c.normal, c.gap, Some(load))?;
            }
        }
        None => {
            for c in bed.contacts(tol) {
                row(c.a, c.b, c.normal, c.gap, None)?;
            }
        }
    }
    csv.into_bytes()
}

/// Reads a packing CSV (granrec's, or another tool's with a header naming
/// columns `x`, `y` and `r` or `radius`; `fixed` optional, 1/0 or
/// true/false) into a bed in the scene's box: fixed disks first, each group
/// in file order. Without a `fixed` column every disk is free, which needs
/// the floor substrate to rest on. Every malformed line is a one-line error
/// naming the file and the line.
pub fn read_csv(path: &Path, scene: &Scene) -> Result<Bed> {
    let name = path.display();
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot read packing file {name}"))?;
    // Flexible, so a short row reaches the field checks below and is named
    // by its line; `#` lines are comments.
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(file);
    let header = rdr
        .headers()
        .with_context(|| format!("packing file {name}: no CSV header"))?
        .clone();
    let col = |names: &[&str]| {
        header
            .iter()
            .position(|h| names.iter().any(|n| h.eq_ignore_ascii_case(n)))
    };
    let need = |names: &[&str]| {
        col(names).with_context(|| {
            format!(
                "packing file {name}: the header has no column `{}` (needs x, y, r; fixed optional)",
                names[0]
            )
        })
    };
    let (cx, cy, cr) = (need(&["x"])?, need(&["y"])?, need(&["r", "radius"])?);
    let cf = col(&["fixed"]);
    let width = scene.width();
    let floor = scene.substrate.kind == SubstrateKind::Floor;
    // (centre, radius, line) of the fixed and the free disks.
    let mut fixed = Vec::new();
    let mut free = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        // Line numbers as an editor shows them: the header is line 1.
        let line = rec
            .as_ref()
            .ok()
            .and_then(|r| r.position())
            .map_or(k as u64 + 2, |p| p.line());
        let rec = rec.map_err(|e| anyhow::anyhow!("packing file {name}: {e}"))?;
        if rec.iter().all(str::is_empty) {
            continue;
        }
        let field = |c: usize, what: &str| -> Result<f64> {
            let f = rec.get(c).unwrap_or("");
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => bail!("packing file {name} line {line}: {what} `{f}` is not a finite number"),
            }
        };
        let (x, y, r) = (field(cx, "x")?, field(cy, "y")?, field(cr, "r")?);
        if r <= 0.0 {
            bail!("packing file {name} line {line}: radius {r} is not positive");
        }
        // The scene's disk size sets the solver's tolerances and the units
        // of the metrics: a packing of other disks (or in other units) would
        // be relaxed and measured wrongly.
        let r0 = scene.radius();
        if (r - r0).abs() > 1e-6 * r0 {
            bail!(
                "packing file {name} line {line}: radius {r} m is not the scene's disk radius {r0} m (set disks.diameter_m in a scene file)"
            );
        }
        if y.abs() > 1e5 * scene.diameter() {
            bail!(
                "packing file {name} line {line}: y = {} m is more than 1e5 diameters from y = 0",
                num(y)
            );
        }
        if !(0.0..=width).contains(&x) {
            bail!(
                "packing file {name} line {line}: x = {x} m is outside the box [0, {width}] m (set --width)"
            );
        }
        let is_fixed = match cf.map(|c| rec.get(c).unwrap_or("")) {
            None => false,
            Some("1" | "true" | "TRUE" | "True") => true,
            Some("0" | "false" | "FALSE" | "False") => false,
            Some(f) => {
                bail!("packing file {name} line {line}: fixed `{f}` is not 0/1 or true/false")
            }
        };
        if is_fixed { &mut fixed } else { &mut free }.push((DVec2::new(x, y), r, line));
    }
    if fixed.is_empty() && !floor {
        bail!(
            "packing file {name}: no fixed disk to rest on (give a `fixed` column, or use --substrate floor)"
        );
    }
    if free.is_empty() {
        bail!("packing file {name}: no free disk to relax");
    }
    let max_r = fixed.iter().chain(&free).map(|d| d.1).fold(0.0, f64::max);
    let mut bed = Bed {
        width,
        floor,
        pos: Vec::new(),
        radius: Vec::new(),
        n_fixed: 0,
        max_radius: max_r,
        grid: Grid::new(width, 2.0 * max_r),
    };
    for &(p, r, _) in &fixed {
        bed.push(p, r);
    }
    bed.n_fixed = fixed.len();
    for &(p, r, _) in &free {
        bed.push(p, r);
    }
    // Overlaps a solver would resolve by an explosion: more than 1 % of
    // the smaller diameter (a packing of rigid disks has none).
    let line: Vec<u64> = fixed.iter().chain(&free).map(|d| d.2).collect();
    for c in bed.contacts(0.0) {
        let rb = match c.b {
            Other::Body(j) => bed.radius[j],
            Other::Floor => bed.radius[c.a],
        };
        let dmin = 2.0 * bed.radius[c.a].min(rb);
        if c.gap < -0.01 * dmin {
            let with = match c.b {
                Other::Body(j) => format!("the disk of line {}", line[j]),
                Other::Floor => "the floor".to_string(),
            };
            bail!(
                "packing file {name} line {}: the disk overlaps {with} by {:.3} diameters",
                line[c.a],
                -c.gap / dmin
            );
        }
    }
    Ok(bed)
}
