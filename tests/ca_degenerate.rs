//! Each exact degeneracy of SPEC's CA model, built exactly.

mod common;
use common::*;
use glam::DVec2;
use granrec::ca::{self, CaParams};
use granrec::observe::{CaRule, Observer};
use granrec::scene::{Scene, SubstrateKind};
use granrec::world::bed::{Bed, Other};
use granrec::world::release::TieBreak;

/// Records the rules a disk went through.
#[derive(Default)]
struct Rules(Vec<CaRule>);
impl Observer for Rules {
    fn ca_step(&mut self, _p: usize, rule: &CaRule, _at: DVec2) {
        self.0.push(*rule);
    }
}

fn drop(bed: &mut Bed, s: &Scene, x_d: f64, seed: u64) -> (DVec2, Vec<CaRule>) {
    let params = CaParams::from_scene(s);
    let mut tie = TieBreak::new(seed);
    let mut rules = Rules::default();
    let (i, _) = ca::deposit(
        bed,
        0,
        x_d * s.diameter(),
        s.radius(),
        &params,
        &mut tie,
        &mut rules,
    )
    .unwrap();
    (bed.pos[i] / s.diameter(), rules.0)
}

const H: f64 = 0.866_025_403_784_438_6; // √3/2

#[test]
fn landing_on_two_disks_at_once_in_a_pocket() {
    // x = 1.0 d is exactly above the pocket of row disks 0 and 1 (centres
    // 0.5 d and 1.5 d): the disk touches both at the same instant and freezes
    // there at any θc, without rotating.
    for tc in [0.0, 10.0, 45.0, 90.0] {
        let s = ca_scene(tc, 1, 0);
        let mut bed = Bed::new(&s);
        let (p, rules) = drop(&mut bed, &s, 1.0, 1);
        assert!(
            (p.x - 1.0).abs() < 1e-12 && (p.y - (0.5 + H)).abs() < 1e-12,
            "{p:?}"
        );
        assert_eq!(rules.len(), 1, "{rules:?}");
        let want_stick = tc > 30.0; // both contacts at ±30°
        match rules[0] {
            CaRule::Stick { theta, .. } => {
                assert!(want_stick && (theta.abs().to_degrees() - 30.0).abs() < 1e-9)
            }
            CaRule::LocalMinimum { left, right } => {
                assert!(!want_stick);
                assert_eq!((left, right), (Other::Body(0), Other::Body(1)));
            }
            r => panic!("{r:?}"),
        }
    }
}

#[test]
fn landing_exactly_on_top_at_zero_angle_rolls_to_a_side_chosen_by_the_seeded_coin() {
    // x = 0.5 d is exactly above row disk 0: θ = 0 and θc = 0, so downhill is
    // undefined. The seeded coin picks a side; the disk rolls into the pocket
    // on that side. Both sides occur over seeds, and a seed always repeats.
    let mut sides = std::collections::BTreeSet::new();
    for seed in 0..16 {
        let s = ca_scene(0.0, 1, 0);
        let mut bed = Bed::new(&s);
        let (p, rules) = drop(&mut bed, &s, 0.5, seed);
        assert!(
            matches!(rules[0], CaRule::Rotate { pivot: 0, from, .. } if from == 0.0),
            "{rules:?}"
        );
        assert!(matches!(rules.last(), Some(CaRule::LocalMinimum { .. })));
        // Pocket at x = 0 (across the seam, i.e. 32) or x = 1.
        let side = if (p.x - 1.0).abs() < 1e-12 { 1 } else { -1 };
        assert!(
            side == 1 || p.x.abs() < 1e-12 || (p.x - 32.0).abs() < 1e-12,
            "{p:?}"
        );
        assert!((p.y - (0.5 + H)).abs() < 1e-12);
        sides.insert(side);
        let mut bed2 = Bed::new(&s);
        assert_eq!(
            drop(&mut bed2, &s, 0.5, seed).0,
            p,
            "the same seed must take the same side"
        );
    }
    assert_eq!(sides.len(), 2);
}

#[test]
fn on_top_with_a_positive_critical_angle_sticks() {
    let s = ca_scene(1.0, 1, 0);
    let mut bed = Bed::new(&s);
    let (p, rules) = drop(&mut bed, &s, 0.5, 1);
    assert_eq!(
        rules,
        vec![CaRule::Stick {
            on: Other::Body(0),
            theta: 0.0
        }]
    );
    assert!((p - DVec2::new(0.5, 1.5)).length() < 1e-12);
}

#[test]
fn release_exactly_on_the_periodic_seam() {
    // x = 0 is the pocket of row disks 31 (centre 31.5 d) and 0 (0.5 d),
    // across the seam; x = 32 d − ε wraps to the same pocket.
    for x in [0.0, 32.0 - 1e-13] {
        let s = ca_scene(0.0, 1, 0);
        let mut bed = Bed::new(&s);
        let (p, rules) = drop(&mut bed, &s, x, 1);
        assert!(p.x < 1e-9 || p.x > 32.0 - 1e-9, "{p:?}");
        assert!((p.y - (0.5 + H)).abs() < 1e-12, "{p:?}");
        assert!(
            matches!(rules[..], [CaRule::LocalMinimum { .. }]),
            "{rules:?}"
        );
        let mut n = 0;
        bed.contacts_of(bed.len() - 1, 1e-9 * s.diameter(), |c| {
            assert!(matches!(c.b, Other::Body(0) | Other::Body(31)));
            n += 1;
        });
        assert_eq!(n, 2);
    }
    // A disk rolling across the seam: lands on disk 0 left of its top and
    // rolls left into the seam pocket.
    let s = ca_scene(0.0, 1, 0);
    let mut bed = Bed::new(&s);
    let (p, _) = drop(&mut bed, &s, 0.4, 1);
    assert!(p.x < 1e-9 || p.x > 32.0 - 1e-9, "{p:?}");
}

#[test]
fn new_contact_exactly_at_the_horizontal_the_floor() {
    // Flat floor, one disk on it; a disk dropped on its right flank rolls to
    // the horizontal, where it meets the floor at exactly θ = 90°.
    let mut s = ca_scene(0.0, 1, 0);
    s.substrate.kind = SubstrateKind::Floor;
    let mut bed = Bed::new(&s);
    let (p0, _) = drop(&mut bed, &s, 10.0, 1);
    assert_eq!(p0, DVec2::new(10.0, 0.5));
    let (p, rules) = drop(&mut bed, &s, 10.3, 1);
    assert!(
        matches!(
            rules[0],
            CaRule::Rotate {
                hit: Some(Other::Floor),
                ..
            }
        ),
        "{rules:?}"
    );
    assert_eq!(rules[1], CaRule::Floor);
    assert!((p - DVec2::new(11.0, 0.5)).length() < 1e-12, "{p:?}");
}

#[test]
fn reaching_the_horizontal_with_nothing_there_falls_again() {
    // A fixed disk hovering at 3 d over a floor: a disk rolling off it reaches
    // the horizontal touching nothing new, leaves its pivot and falls.
    let mut s = ca_scene(0.0, 1, 0);
    s.substrate.kind = SubstrateKind::Floor;
    let mut bed = bed_with(&s, &[(5.0, 3.0)], &[]);
    let (p, rules) = drop(&mut bed, &s, 5.3, 1);
    let labels: Vec<&str> = rules.iter().map(|r| r.label()).collect();
    assert_eq!(labels, ["rotate", "falls-again", "floor"]);
    assert!(
        matches!(rules[0], CaRule::Rotate { hit: None, to, .. } if to == std::f64::consts::FRAC_PI_2)
    );
    assert!((p - DVec2::new(6.0, 0.5)).length() < 1e-12, "{p:?}");
}

#[test]
fn grazing_a_disk_while_falling_does_not_stop_the_fall() {
    // A disk released exactly one diameter beside a standing disk passes it
    // tangentially (θ = 90° is no support) and lands in the row pocket.
    let s = ca_scene(90.0, 1, 0);
    let mut bed = Bed::new(&s);
    let (p0, _) = drop(&mut bed, &s, 2.0, 1); // pocket of disks 1 and 2
    assert!((p0 - DVec2::new(2.0, 0.5 + H)).length() < 1e-12);
    let (p, _) = drop(&mut bed, &s, 3.0, 1); // exactly one diameter to its right
    assert!((p - DVec2::new(3.0, 0.5 + H)).length() < 1e-12, "{p:?}");
}
