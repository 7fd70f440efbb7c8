//! Helpers shared by the integration tests.
#![allow(dead_code)]

use granrec::bed::{Bed, Other};
use granrec::scene::{Method, Scene};

pub fn ca_scene(theta_c_deg: f64, count: i64, seed: i64) -> Scene {
    let mut s = Scene::default();
    s.method = Method::Ca;
    s.theta_c_deg = theta_c_deg;
    s.disks.count = count;
    s.release.seed = seed;
    s
}

/// Contact angle of body `a` on `b` (vector from b's image to a, from vertical).
pub fn angle_on(bed: &Bed, a: usize, b: Other, shift: f64) -> f64 {
    match b {
        Other::Floor => 0.0,
        Other::Body(b) => {
            let d = bed.pos[a] - (bed.pos[b] + glam::DVec2::new(shift, 0.0));
            d.x.atan2(d.y)
        }
    }
}
