//! Invariants of every CA packing, over many seeds and angles: no overlap,
//! every disk frozen by a rule of SPEC against the bed it landed on, every
//! disk resting on something. The freeze rules are re-derived here from the
//! final geometry, independently of the solver's own decision code.

mod common;
use common::*;
use granrec::deposition::deposit_ca;
use granrec::scene::SubstrateKind;
use granrec::world::bed::Other;
use std::f64::consts::PI;

fn check_bed(theta_c_deg: f64, seed: i64, substrate: SubstrateKind, width_d: f64) {
    check_bed_n(theta_c_deg, seed, substrate, width_d, 400);
}

fn check_bed_n(theta_c_deg: f64, seed: i64, substrate: SubstrateKind, width_d: f64, n: i64) {
    let mut s = ca_scene(theta_c_deg, n, seed);
    s.substrate.kind = substrate;
    s.box_.width_d = width_d;
    let (bed, _) = deposit_ca(&s, &mut ()).unwrap();
    let d = s.diameter();
    let tc = theta_c_deg.to_radians();
    let tol = 1e-9 * d;
    assert_eq!(bed.n_deposited(), n as usize);
    for i in bed.n_fixed..bed.len() {
        assert!(bed.pos[i].is_finite());
        assert!(
            (0.0..bed.width).contains(&bed.pos[i].x),
            "x outside the box"
        );
        // Contacts of i with bodies that were there when it froze: the
        // substrate and disks deposited before it.
        let mut thetas = Vec::new();
        let mut floor = false;
        bed.contacts_of(i, tol, |c| {
            // No overlap beyond 1e-9 d with anything.
            assert!(
                c.gap > -1e-9 * d,
                "overlap {} d between {i} and {:?}",
                -c.gap / d,
                c.b
            );
            match c.b {
                Other::Floor => floor = true,
                Other::Body(b) if b < i => thetas.push(angle_on(&bed, i, c.b, c.shift)),
                Other::Body(_) => {}
            }
        });
        assert!(
            floor || !thetas.is_empty(),
            "disk {i} rests on nothing (θc={theta_c_deg}, seed {seed})"
        );
        let stick = thetas.iter().any(|t| t.abs() < tc);
        let both = thetas
            .iter()
            .any(|&a| a > 0.0 && thetas.iter().any(|&b| b < 0.0 && a - b < PI));
        assert!(
            floor || stick || both,
            "disk {i} frozen by no rule: contact angles {:?}° (θc={theta_c_deg}, seed {seed})",
            thetas.iter().map(|t| t.to_degrees()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn every_disk_frozen_by_a_rule_without_overlap_row_substrate() {
    for k in 0..=18 {
        for seed in 0..4 {
            check_bed(5.0 * k as f64, seed, SubstrateKind::Row, 32.0);
        }
    }
}

#[test]
fn every_disk_frozen_by_a_rule_without_overlap_floor_and_odd_widths() {
    for &(tc, w) in &[
        (0.0, 7.3),
        (25.0, 2.0),
        (45.0, 13.5),
        (70.0, 3.0),
        (90.0, 32.0),
        (0.0, 32.0),
    ] {
        for seed in 0..4 {
            check_bed(tc, seed, SubstrateKind::Floor, w);
            check_bed(tc, seed, SubstrateKind::Row, w);
        }
    }
}

#[test]
fn same_seed_gives_bit_identical_packing() {
    for &tc in &[0.0, 37.0, 90.0] {
        let s = ca_scene(tc, 500, 11);
        let (a, _) = deposit_ca(&s, &mut ()).unwrap();
        let (b, _) = deposit_ca(&s, &mut ()).unwrap();
        assert!(
            a.pos
                .iter()
                .zip(&b.pos)
                .all(|(p, q)| p.x.to_bits() == q.x.to_bits() && p.y.to_bits() == q.y.to_bits())
        );
        let s2 = ca_scene(tc, 500, 12);
        let (c, _) = deposit_ca(&s2, &mut ()).unwrap();
        assert_ne!(
            a.pos, c.pos,
            "a different seed must give a different packing"
        );
    }
}

#[test]
fn a_hundred_thousand_disk_bed_keeps_every_invariant() {
    // Large beds: 10⁵ disks 1000 d wide, loose and dense.
    for tc in [40.0, 5.0] {
        check_bed_n(tc, 3, SubstrateKind::Row, 1000.0, 100_000);
    }
}
