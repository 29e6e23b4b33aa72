//! Statistics for results: RMSE, mean/std, Welch's t-test.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Euclidean distance ‖a − b‖ (metres for positions).
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// RMSE = sqrt(mean ‖eᵢ‖²) of distances eᵢ (metres); 0 for an empty set.
pub fn rmse(errors: &[f64]) -> f64 {
    if errors.is_empty() {
        return 0.0;
    }
    (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt()
}

/// Quantile `p` ∈ [0, 1] of sorted values by linear interpolation between
/// order statistics (Hyndman & Fan type 7, the default of R and numpy):
/// h = (n − 1)p, interpolated between the ⌊h⌋-th and ⌈h⌉-th smallest.
/// Panics on an empty slice.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Quantile `p` of unsorted values (type 7, as [`quantile_sorted`]);
/// `None` for an empty slice.
pub fn quantile(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(quantile_sorted(&s, p))
}

/// The median (the mean of the two middle values for an even count);
/// `None` for an empty slice.
pub fn median(v: &[f64]) -> Option<f64> {
    quantile(v, 0.5)
}

pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (n − 1).
pub fn std(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TTest {
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Welch's unequal-variance t-test, t = (mean(a) − mean(b)) / √(sa²/na + sb²/nb).
/// (The thesis's Eq. 3.6–3.7 use the pooled d.f. n₁ + n₂ − 2; Welch's is the
/// safer choice when the variances differ, as they do here.)
pub fn welch(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (va, vb) = (std(a).powi(2) / na, std(b).powi(2) / nb);
    let se = (va + vb).sqrt();
    if !(se > 0.0) {
        return None;
    }
    let t = (mean(a) - mean(b)) / se;
    let df = (va + vb).powi(2) / (va * va / (na - 1.0) + vb * vb / (nb - 1.0));
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = 2.0 * (1.0 - dist.cdf(t.abs()));
    Some(TTest { t, df, p })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// numpy.quantile([3, 1, 4, 1, 5], [0, .25, .5, .9, 1]) =
    /// [1, 1, 3, 4.6, 5]; the median of an even count is the middle mean.
    #[test]
    fn quantiles_match_numpy() {
        let v = [3.0, 1.0, 4.0, 1.0, 5.0];
        for (p, want) in [(0.0, 1.0), (0.25, 1.0), (0.5, 3.0), (0.9, 4.6), (1.0, 5.0)] {
            assert!((quantile(&v, p).unwrap() - want).abs() < 1e-12, "{p}");
        }
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
    }

    #[test]
    fn rmse_hand_computed() {
        assert!((rmse(&[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(rmse(&[]), 0.0);
    }

    /// Reference values from R: t.test(c(1,2,3,4,5), c(2,4,6,8,10)) →
    /// t = -1.8974, df = 5.8824, p-value = 0.1075.
    #[test]
    fn welch_matches_r() {
        let r = welch(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 6.0, 8.0, 10.0]).unwrap();
        assert!((r.t + 1.8974).abs() < 1e-4, "{r:?}");
        assert!((r.df - 5.8824).abs() < 1e-4, "{r:?}");
        assert!((r.p - 0.1075).abs() < 1e-4, "{r:?}");
        assert!(welch(&[1.0, 1.0], &[1.0, 1.0]).is_none());
    }
}
