//! The statistics every summary of runs uses: one mean, one median, one
//! sample standard deviation and one standard error of the mean, so a
//! figure, a bench table and an example never disagree on what "± sem" or
//! "median" means.

/// Arithmetic mean; NaN for no values.
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Median: the middle value, or the mean of the two middle values for an
/// even count; NaN for no values.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Sample variance (divisor n − 1); 0 for fewer than two values.
pub fn variance(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
}

/// Sample standard deviation (divisor n − 1); 0 for fewer than two values.
pub fn std_dev(v: &[f64]) -> f64 {
    variance(v).sqrt()
}

/// Mean and standard error of the mean (√(sample variance / n); 0 for one
/// value, NaN for none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stat {
    pub mean: f64,
    pub sem: f64,
    pub n: usize,
}

impl Stat {
    pub fn of(v: &[f64]) -> Stat {
        let n = v.len();
        if n == 0 {
            return Stat {
                mean: f64::NAN,
                sem: f64::NAN,
                n,
            };
        }
        Stat {
            mean: mean(v),
            sem: (variance(v) / n as f64).sqrt(),
            n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_values() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        // Deviations −2, −1, 3: Σ² = 14, /2 = 7.
        assert_eq!(std_dev(&[1.0, 2.0, 6.0]), 7f64.sqrt());
        let s = Stat::of(&[1.0, 2.0, 6.0]);
        assert_eq!((s.mean, s.n), (3.0, 3));
        assert_eq!(s.sem, (7.0f64 / 3.0).sqrt());
        assert_eq!(Stat::of(&[5.0]).sem, 0.0);
        assert!(Stat::of(&[]).mean.is_nan());
    }
}
