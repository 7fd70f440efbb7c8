//! The packing: fixed substrate bodies and deposited disks in a periodic box,
//! with the cell grid that indexes them and the exact contact list.
//!
//! Bodies `0..n_fixed` are the substrate row (fixed, never counted as
//! particles); bodies `n_fixed..` are deposited disks in deposition order.
//! A flat floor, when present, is the line `y = 0` and is not a body.

use crate::scene::{Scene, SubstrateKind};
use crate::world::geometry::{min_image, wrap_x};
use crate::world::grid::Grid;
use glam::DVec2;

/// The other side of a contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    Body(usize),
    Floor,
}

/// A contact (or near contact) of body `a` with `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub a: usize,
    pub b: Other,
    /// Unit normal from `b` towards `a`.
    pub normal: DVec2,
    /// Surface gap (negative: overlap).
    pub gap: f64,
    /// x image shift applied to `b` to bring it next to `a`.
    pub shift: f64,
}

#[derive(Clone, Debug)]
pub struct Bed {
    pub width: f64,
    pub floor: bool,
    pub pos: Vec<DVec2>,
    pub radius: Vec<f64>,
    pub n_fixed: usize,
    pub max_radius: f64,
    pub grid: Grid,
}

impl Bed {
    /// An empty bed on the scene's substrate. The row substrate is
    /// `floor(W/d)` fixed disks evenly spaced with centres at `y = r`:
    /// contiguous, closing the periodic ring exactly, when `W/d` is an integer.
    pub fn new(scene: &Scene) -> Bed {
        let r = scene.radius();
        let width = scene.width();
        let mut bed = Bed {
            width,
            floor: scene.substrate.kind == SubstrateKind::Floor,
            pos: Vec::new(),
            radius: Vec::new(),
            n_fixed: 0,
            max_radius: r,
            grid: Grid::new(width, 2.0 * r),
        };
        if scene.substrate.kind == SubstrateKind::Row {
            let n = ((scene.box_.width_d + 1e-9).floor() as usize).max(1);
            let spacing = width / n as f64;
            for k in 0..n {
                bed.push(DVec2::new((k as f64 + 0.5) * spacing, r), r);
            }
            bed.n_fixed = n;
        }
        bed
    }

    /// Adds a body (x wrapped into the box) and indexes it; returns its index.
    pub fn push(&mut self, p: DVec2, r: f64) -> usize {
        let p = DVec2::new(wrap_x(p.x, self.width), p.y);
        let i = self.pos.len();
        self.pos.push(p);
        self.radius.push(r);
        self.max_radius = self.max_radius.max(r);
        self.grid.insert(i as u32, p);
        i
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Number of deposited disks.
    pub fn n_deposited(&self) -> usize {
        self.pos.len() - self.n_fixed
    }

    pub fn is_fixed(&self, i: usize) -> bool {
        i < self.n_fixed
    }

    /// Height of the substrate's top: the row disks' tops, or the floor.
    pub fn substrate_top(&self) -> f64 {
        (0..self.n_fixed)
            .map(|i| self.pos[i].y + self.radius[i])
            .fold(0.0, f64::max)
    }

    /// Rebuilds the grid after disks moved (contact dynamics).
    pub fn reindex(&mut self) {
        self.grid.clear();
        for (i, p) in self.pos.iter_mut().enumerate() {
            p.x = wrap_x(p.x, self.width);
            self.grid.insert(i as u32, *p);
        }
    }

    /// Every pair (and floor contact) with a gap below `tol`, each once:
    /// body pairs as `a > b`. Pairs of fixed bodies are left out.
    pub fn contacts(&self, tol: f64) -> Vec<Contact> {
        let mut out = Vec::new();
        for a in self.n_fixed..self.len() {
            self.contacts_of(a, tol, |c| {
                if let Other::Body(b) = c.b
                    && b >= a
                {
                    return;
                }
                out.push(c);
            });
        }
        out
    }

    /// Calls `f` for every contact of body `a` with gap below `tol`.
    pub fn contacts_of(&self, a: usize, tol: f64, mut f: impl FnMut(Contact)) {
        self.touching(
            self.pos[a],
            self.radius[a],
            tol,
            Some(a),
            |b, normal, gap, shift| {
                f(Contact {
                    a,
                    b,
                    normal,
                    gap,
                    shift,
                })
            },
        );
    }

    /// Calls `f(other, normal, gap, shift)` for every body or floor within
    /// `tol` of a disk of radius `r` at `p` (which need not be in the bed);
    /// `skip` leaves out that body's own zero-shift image.
    pub fn touching(
        &self,
        p: DVec2,
        r: f64,
        tol: f64,
        skip: Option<usize>,
        mut f: impl FnMut(Other, DVec2, f64, f64),
    ) {
        let reach = r + self.max_radius + tol.max(0.0);
        self.grid.for_each_near(p, reach, |b, shift| {
            let b = b as usize;
            if Some(b) == skip && shift == 0.0 {
                return;
            }
            let (n, gap) = self.pair_gap(p, r, Other::Body(b), shift);
            if gap < tol {
                f(Other::Body(b), n, gap, shift);
            }
        });
        if self.floor {
            let (n, gap) = self.pair_gap(p, r, Other::Floor, 0.0);
            if gap < tol {
                f(Other::Floor, n, gap, 0.0);
            }
        }
    }

    /// The normal (from `other` to the disk) and gap of a disk of radius
    /// `r` at `p` and `other` (its image shifted by `shift` in x): the one
    /// expression of every contact's geometry (grid queries and the
    /// neighbour list of contact dynamics agree to the last bit).
    #[inline]
    pub fn pair_gap(&self, p: DVec2, r: f64, other: Other, shift: f64) -> (DVec2, f64) {
        match other {
            Other::Body(b) => {
                let d = p - (self.pos[b] + DVec2::new(shift, 0.0));
                let dist = d.length();
                (d / dist, dist - r - self.radius[b])
            }
            Other::Floor => (DVec2::Y, p.y - r),
        }
    }

    /// Distance body `i` moved between `self` and `other` (minimum image).
    pub fn delta_to(&self, other: &Bed, i: usize) -> f64 {
        let d = other.pos[i] - self.pos[i];
        DVec2::new(min_image(d.x, self.width), d.y).length()
    }

    /// Upper envelope of the bed at `x`: the highest point of any body, or
    /// the substrate top where no body covers `x`.
    pub fn surface_at(&self, x: f64) -> f64 {
        let r = self.max_radius;
        let mut top = if self.floor { 0.0 } else { f64::NEG_INFINITY };
        let col_top = self.grid.top_in(x - 2.0 * r, x + 2.0 * r);
        if col_top == f64::NEG_INFINITY {
            return top;
        }
        // Scan rows from the local top down until no lower row can be higher.
        let h = self.grid.cell_size();
        let mut row = self.grid.row_index(col_top) as i64;
        while row >= 0 {
            let row_top = (row as f64 + 1.0) * h + r;
            if row_top < top {
                break;
            }
            self.grid
                .for_each_in_row(row as usize, x - r, x + r, |b, shift| {
                    let b = b as usize;
                    let dx = x - (self.pos[b].x + shift);
                    let rb = self.radius[b];
                    if dx.abs() < rb {
                        top = top.max(self.pos[b].y + (rb * rb - dx * dx).sqrt());
                    }
                });
            row -= 1;
        }
        top
    }
}
