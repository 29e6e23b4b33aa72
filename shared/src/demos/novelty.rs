//! Novelty detection from the five-number summary (thesis §4.2, Eq. 4.4–4.8).
//! Errors in metres.

/// Q1, median, Q3, IQR and the inner fences of a set of errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiveNumbers {
    pub min: f64,
    pub q1: f64,
    pub median: f64,
    pub q3: f64,
    pub max: f64,
    pub iqr: f64,
    /// Upper inner fence Q3 + 1.5·IQR: the novelty threshold E_thr.
    pub upper_inner_fence: f64,
    pub lower_inner_fence: f64,
}

use crate::support::stats::quantile_sorted as quantile;

/// The five-number summary (Eq. 4.4–4.5), quantiles of type 7
/// ([`crate::support::stats::quantile_sorted`]); `None` for an empty set or any
/// non-finite error.
pub fn five_numbers(errors: &[f64]) -> Option<FiveNumbers> {
    if errors.is_empty() || errors.iter().any(|e| !e.is_finite()) {
        return None;
    }
    let mut s = errors.to_vec();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let (q1, median, q3) = (quantile(&s, 0.25), quantile(&s, 0.5), quantile(&s, 0.75));
    let iqr = q3 - q1;
    Some(FiveNumbers {
        min: s[0],
        q1,
        median,
        q3,
        max: s[s.len() - 1],
        iqr,
        upper_inner_fence: q3 + 1.5 * iqr,
        lower_inner_fence: q1 - 1.5 * iqr,
    })
}

/// Novelty of one error against a threshold (Eq. 4.6–4.8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Novelty {
    /// N(g) = 1: E(g) > E_thr.
    pub novel: bool,
    /// ND = (E − E_thr)/IQR; 0 when IQR = 0 (never NaN).
    pub degree: f64,
    /// NND = max((E − E_thr)/(E_max − E_thr), 0); 0 when E_max = E_thr.
    pub normalised: f64,
}

/// `e_max` is the largest error over all goals (E_max of Eq. 4.8).
pub fn novelty(error: f64, summary: &FiveNumbers, e_max: f64) -> Novelty {
    let thr = summary.upper_inner_fence;
    let degree = if summary.iqr > 0.0 {
        (error - thr) / summary.iqr
    } else {
        0.0
    };
    let span = e_max - thr;
    let normalised = if span > 0.0 {
        ((error - thr) / span).max(0.0)
    } else {
        0.0
    };
    Novelty {
        novel: error > thr,
        degree,
        normalised,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed (type 7): [1, 2, 3, 4] → h(.25) = 0.75 → Q1 = 1.75,
    /// median 2.5, Q3 = 3.25, IQR 1.5, UIF = 5.5.
    #[test]
    fn even_set() {
        let f = five_numbers(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!(
            (f.q1, f.median, f.q3, f.iqr, f.upper_inner_fence),
            (1.75, 2.5, 3.25, 1.5, 5.5)
        );
    }

    /// [1, 2, 3, 4, 100] → Q1 = 2, median 3, Q3 = 4, IQR 2, UIF 7: 100 is novel.
    #[test]
    fn odd_set_with_outlier_and_degree() {
        let f = five_numbers(&[1.0, 2.0, 3.0, 4.0, 100.0]).unwrap();
        assert_eq!(
            (f.q1, f.median, f.q3, f.upper_inner_fence),
            (2.0, 3.0, 4.0, 7.0)
        );
        let n = novelty(100.0, &f, 100.0);
        assert!(n.novel);
        assert_eq!(n.degree, 46.5);
        assert_eq!(n.normalised, 1.0);
        let k = novelty(5.0, &f, 100.0);
        assert!(!k.novel && k.normalised == 0.0);
    }

    #[test]
    fn ties_single_goal_and_zero_iqr_give_no_nan() {
        let f = five_numbers(&[2.0, 2.0, 2.0]).unwrap();
        assert_eq!((f.iqr, f.upper_inner_fence), (0.0, 2.0));
        let n = novelty(3.0, &f, 2.0);
        assert!(n.novel && n.degree == 0.0 && n.normalised == 0.0);
        let one = five_numbers(&[0.5]).unwrap();
        assert_eq!((one.q1, one.q3, one.upper_inner_fence), (0.5, 0.5, 0.5));
        assert!(five_numbers(&[]).is_none());
        assert!(five_numbers(&[1.0, f64::NAN]).is_none());
    }
}
