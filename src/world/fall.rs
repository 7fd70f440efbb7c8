//! A disk falling vertically onto the bed: where it first touches, and the
//! point on the source line it is released from. Both methods release their
//! disks here (CA lands them, CD releases them a gap above the landing).

use crate::world::bed::{Bed, Other};
use crate::world::geometry::wrap_x;
use anyhow::{Result, bail};
use glam::DVec2;

/// Lands a disk falling from `from` straight down; `excluded(body, shift)`
/// names the body images it leaves (they lie beside or above it). Returns
/// the landing height.
pub fn fall(
    bed: &Bed,
    from: DVec2,
    r: f64,
    excluded: impl Fn(Other, f64) -> bool,
    tol: f64,
) -> Result<f64> {
    let reach = r + bed.max_radius;
    let h = bed.grid.cell_size();
    let mut best = if bed.floor { r } else { f64::NEG_INFINITY };
    if bed.grid.nrows() > 0 {
        let mut row = bed.grid.row_index(from.y + reach).min(bed.grid.nrows() - 1) as i64;
        while row >= 0 {
            // Bodies of this row have centres below (row+1)·h.
            if (row as f64 + 1.0) * h + reach < best {
                break;
            }
            bed.grid
                .for_each_in_row(row as usize, from.x - reach, from.x + reach, |b, shift| {
                    let b = b as usize;
                    let dx = from.x - (bed.pos[b].x + shift);
                    let rr = r + bed.radius[b];
                    // A body grazed within the tolerance is passed (see
                    // `geometry::arc_entry`), not landed on at a √ε angle.
                    if dx.abs() >= rr - tol {
                        return;
                    }
                    if excluded(Other::Body(b), shift) {
                        return;
                    }
                    let yl = bed.pos[b].y + (rr * rr - dx * dx).sqrt();
                    if yl <= from.y + tol && yl > best {
                        best = yl;
                    }
                });
            row -= 1;
        }
    }
    if best == f64::NEG_INFINITY {
        bail!(
            "a disk released at x = {} found nothing below it (substrate missing?)",
            from.x
        );
    }
    Ok(best.min(from.y))
}

/// Height at which a disk of radius `r` falling at `x` first touches the bed
/// (the CA landing height); CD releases its disks a gap above it.
pub fn landing_height(bed: &Bed, x: f64, r: f64) -> Result<f64> {
    fall(bed, release_point(bed, x, r), r, |_, _| false, 1e-9 * r)
}

/// A point on the source line just above the local surface at `x`: the
/// vertical fall is exact, so the release height changes nothing but the
/// work of the search.
pub fn release_point(bed: &Bed, x: f64, r: f64) -> DVec2 {
    let x = wrap_x(x, bed.width);
    let reach = r + bed.max_radius;
    let top = bed.grid.top_in(x - reach, x + reach);
    let y0 = if top.is_finite() {
        top + reach + r
    } else {
        r + r
    };
    DVec2::new(x, y0)
}
