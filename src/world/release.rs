//! Seeded random streams: release positions along the source line, and the
//! coin that breaks exact symmetric ties (a disk landing exactly on top at
//! θc = 0). They are separate streams so that a tie never shifts the release
//! sequence: CA and CD runs with one seed release at the same positions.
//!
//! The uniform variate is built here from the raw 64-bit output of PCG64
//! (`(u >> 11) · 2⁻⁵³`, in [0, 1)) rather than through a distribution of the
//! `rand` crate, so a seed gives the same sequence whatever `rand` version
//! resolves.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

#[inline]
fn unit(rng: &mut Pcg64) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Release abscissae, uniform in `[0, width)`.
pub struct ReleaseSequence {
    rng: Pcg64,
    width: f64,
}

impl ReleaseSequence {
    pub fn new(seed: u64, width: f64) -> Self {
        ReleaseSequence {
            rng: Pcg64::seed_from_u64(seed),
            width,
        }
    }

    pub fn next_x(&mut self) -> f64 {
        crate::world::geometry::wrap_x(unit(&mut self.rng) * self.width, self.width)
    }
}

/// A fair coin for exact ties, seeded from the run's seed.
pub struct TieBreak {
    rng: Pcg64,
}

impl TieBreak {
    pub fn new(seed: u64) -> Self {
        TieBreak {
            rng: Pcg64::seed_from_u64(seed ^ 0x7469_6562_7265_616b),
        }
    }

    /// +1.0 or −1.0 with equal probability.
    pub fn sign(&mut self) -> f64 {
        if self.rng.next_u64() >> 63 == 0 {
            1.0
        } else {
            -1.0
        }
    }

    /// Uniform in [0, 1), for shuffling.
    pub fn unit(&mut self) -> f64 {
        unit(&mut self.rng)
    }

    /// Uniform index in `0..n` (n ≥ 1), by rejection-free multiply-shift.
    pub fn index(&mut self, n: usize) -> usize {
        ((self.rng.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence_and_in_range() {
        let mut a = ReleaseSequence::new(7, 32.0);
        let mut b = ReleaseSequence::new(7, 32.0);
        for _ in 0..1000 {
            let x = a.next_x();
            assert_eq!(x.to_bits(), b.next_x().to_bits());
            assert!((0.0..32.0).contains(&x));
        }
        let mut c = ReleaseSequence::new(8, 32.0);
        assert_ne!(ReleaseSequence::new(7, 32.0).next_x(), c.next_x());
    }

    #[test]
    fn uniform_mean_is_half_width() {
        let mut a = ReleaseSequence::new(1, 1.0);
        let n = 100_000;
        let mean: f64 = (0..n).map(|_| a.next_x()).sum::<f64>() / n as f64;
        // Standard error 1/sqrt(12 n) ≈ 0.0009: 5 sigma.
        assert!((mean - 0.5).abs() < 0.0046, "{mean}");
    }
}
