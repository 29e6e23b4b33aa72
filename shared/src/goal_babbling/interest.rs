//! Per-goal performance errors and the signals derived from them
//! (§3.2, Eq. 3.1–3.3; competence [Baranes & Oudeyer]; learning progress
//! (Oudeyer)). Errors are distances in metres.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The last `window` errors of every goal (oldest first) and the latest one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalErrors {
    window: usize,
    hist: Vec<VecDeque<f64>>,
}

impl GoalErrors {
    /// `window` is n of Eq. 3.2 (even, ≥ 2).
    pub fn new(goals: usize, window: usize) -> Self {
        assert!(
            window >= 2 && window.is_multiple_of(2),
            "window must be even and >= 2"
        );
        GoalErrors {
            window,
            hist: (0..goals)
                .map(|_| VecDeque::with_capacity(window + 1))
                .collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.hist.len()
    }
    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }
    pub fn window(&self) -> usize {
        self.window
    }

    /// Records a new error E(gᵢ) (non-finite errors are ignored).
    pub fn record(&mut self, goal: usize, error: f64) {
        if !error.is_finite() {
            return;
        }
        let h = &mut self.hist[goal];
        if h.len() == self.window {
            h.pop_front();
        }
        h.push_back(error);
    }

    pub fn add_goal(&mut self) {
        self.hist.push(VecDeque::with_capacity(self.window + 1));
    }

    pub fn remove_goal(&mut self, goal: usize) {
        self.hist.remove(goal);
    }

    /// E(gᵢ): the latest error, `None` for a goal never tried.
    pub fn latest(&self, goal: usize) -> Option<f64> {
        self.hist[goal].back().copied()
    }

    pub fn is_full(&self, goal: usize) -> bool {
        self.hist[goal].len() == self.window
    }

    pub fn history(&self, goal: usize) -> impl Iterator<Item = f64> + '_ {
        self.hist[goal].iter().copied()
    }

    /// (Σ newer half, Σ older half) of a full window; `None` otherwise.
    fn halves(&self, goal: usize) -> Option<(f64, f64)> {
        let h = &self.hist[goal];
        if h.len() < self.window {
            return None;
        }
        let half = self.window / 2;
        let older: f64 = h.iter().take(half).sum();
        let newer: f64 = h.iter().skip(half).sum();
        Some((newer, older))
    }

    /// Prog(gᵢ) = (1/n)(Σ newer half − Σ older half), Eq. 3.2 (metres).
    /// Positive when the error grows.
    pub fn progress(&self, goal: usize) -> Option<f64> {
        self.halves(goal)
            .map(|(new, old)| (new - old) / self.window as f64)
    }
}

/// Min-max normalisation (v − min)/(max − min) in place; a zero range gives 0
/// for every entry (SPEC §3.3), never NaN.
pub fn min_max(values: &mut [f64]) {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let range = hi - lo;
    for v in values.iter_mut() {
        *v = if range > 0.0 && range.is_finite() {
            (*v - lo) / range
        } else {
            0.0
        };
    }
}

/// The competence-like term combined with the relative error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Competence {
    /// Forgetting factor FF = minmax(Prog), Eq. 3.2.
    Forgetting,
    /// Competence [Baranes & Oudeyer]: |Prog|, the size of the change.
    Change,
    /// Learning progress (Oudeyer): max(0, −Prog), the error decrease.
    LearningProgress,
}

impl Competence {
    /// Raw (unnormalised) term for one goal from Prog(gᵢ).
    pub fn raw(self, prog: f64) -> f64 {
        match self {
            Competence::Forgetting => prog,
            Competence::Change => prog.abs(),
            Competence::LearningProgress => (-prog).max(0.0),
        }
    }
}

/// RE(gᵢ) (Eq. 3.1) into `out`: never-tried goals are maximally interesting
/// (RE = 1).
pub fn relative_error(errors: &GoalErrors, out: &mut [f64]) {
    let mut any = false;
    for (g, o) in out.iter_mut().enumerate() {
        *o = match errors.latest(g) {
            Some(e) => {
                any = true;
                e
            }
            None => f64::NAN,
        };
    }
    let (lo, hi) = out
        .iter()
        .filter(|v| !v.is_nan())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    for o in out.iter_mut() {
        *o = if o.is_nan() {
            1.0
        } else if any && hi > lo {
            (*o - lo) / (hi - lo)
        } else {
            0.0
        };
    }
}

/// Normalised competence term (FF for [`Competence::Forgetting`]) into `out`;
/// goals without a full window get 0.
pub fn competence(errors: &GoalErrors, kind: Competence, out: &mut [f64]) {
    for (g, o) in out.iter_mut().enumerate() {
        *o = errors.progress(g).map_or(f64::NAN, |p| kind.raw(p));
    }
    let filled: Vec<f64> = out.iter().copied().filter(|v| !v.is_nan()).collect();
    let (lo, hi) = filled
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    for o in out.iter_mut() {
        *o = if o.is_nan() || !(hi > lo) {
            0.0
        } else {
            (*o - lo) / (hi - lo)
        };
    }
}

/// interest(gᵢ) = λ·RE(gᵢ) + (1 − λ)·C(gᵢ), Eq. 3.3, with C = FF by default.
pub fn interest(
    errors: &GoalErrors,
    lambda: f64,
    kind: Competence,
    out: &mut [f64],
    tmp: &mut [f64],
) {
    relative_error(errors, out);
    competence(errors, kind, tmp);
    for (o, c) in out.iter_mut().zip(tmp.iter()) {
        *o = lambda * *o + (1.0 - lambda) * c;
    }
}

/// Probabilistic intrinsic signal, Eq. 4.13–4.16: f = exp(interest + α),
/// w = f − min f + 1, P = w / Σw. `interest` is replaced by P.
pub fn probabilistic(interest: &mut [f64], alpha: f64) {
    for v in interest.iter_mut() {
        *v = (*v + alpha).exp();
    }
    let min_f = interest.iter().copied().fold(f64::INFINITY, f64::min);
    let mut sum = 0.0;
    for v in interest.iter_mut() {
        *v = *v - min_f + 1.0;
        sum += *v;
    }
    for v in interest.iter_mut() {
        *v /= sum;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn errors_with(h: &[&[f64]]) -> GoalErrors {
        let mut e = GoalErrors::new(h.len(), 4);
        for (g, hist) in h.iter().enumerate() {
            for &v in hist.iter() {
                e.record(g, v);
            }
        }
        e
    }

    /// Worked example for Eq. 3.1–3.3 (window 4, λ = 0.5):
    /// g0: 4,3,2,1 mm → E = 1, Prog = ((2+1) − (4+3))/4 = −1
    /// g1: 1,1,2,3 mm → E = 3, Prog = (5 − 2)/4 = 0.75
    /// g2: 2,2,2,2 mm → E = 2, Prog = 0
    /// RE = (0, 1, 0.5); FF = ((−1+1)/1.75, 1.75/1.75, 1/1.75) = (0, 1, 4/7)
    /// interest = (0, 1, 0.25 + 2/7).
    #[test]
    fn re_ff_interest_worked_example() {
        let e = errors_with(&[
            &[4.0, 3.0, 2.0, 1.0],
            &[1.0, 1.0, 2.0, 3.0],
            &[2.0, 2.0, 2.0, 2.0],
        ]);
        assert_eq!(e.progress(0), Some(-1.0));
        assert_eq!(e.progress(1), Some(0.75));
        let mut re = [0.0; 3];
        relative_error(&e, &mut re);
        assert_eq!(re, [0.0, 1.0, 0.5]);
        let mut ff = [0.0; 3];
        competence(&e, Competence::Forgetting, &mut ff);
        assert!(
            (ff[0]).abs() < 1e-15
                && (ff[1] - 1.0).abs() < 1e-15
                && (ff[2] - 4.0 / 7.0).abs() < 1e-15
        );
        let (mut i, mut t) = ([0.0; 3], [0.0; 3]);
        interest(&e, 0.5, Competence::Forgetting, &mut i, &mut t);
        assert!((i[2] - (0.25 + 2.0 / 7.0)).abs() < 1e-15, "{i:?}");
        // Competence |Prog| = (1, .75, 0) → (1, .75, 0); LP max(0,−Prog) = (1, 0, 0).
        competence(&e, Competence::Change, &mut t);
        assert_eq!(t, [1.0, 0.75, 0.0]);
        competence(&e, Competence::LearningProgress, &mut t);
        assert_eq!(t, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn equal_errors_give_zero_not_nan_and_untried_is_max() {
        let e = errors_with(&[&[1.0, 1.0, 1.0, 1.0], &[1.0, 1.0, 1.0, 1.0], &[]]);
        let mut re = [9.0; 3];
        relative_error(&e, &mut re);
        assert_eq!(re, [0.0, 0.0, 1.0]);
        let mut ff = [9.0; 3];
        competence(&e, Competence::Forgetting, &mut ff);
        assert_eq!(ff, [0.0, 0.0, 0.0]);
        let mut v = [3.0, 3.0];
        min_max(&mut v);
        assert_eq!(v, [0.0, 0.0]);
    }

    #[test]
    fn window_slides() {
        let mut e = GoalErrors::new(1, 2);
        for v in [5.0, 1.0, 2.0, f64::NAN] {
            e.record(0, v);
        }
        assert_eq!(e.history(0).collect::<Vec<_>>(), vec![1.0, 2.0]);
        assert_eq!(e.progress(0), Some(0.5));
    }

    /// Eq. 4.13–4.16 worked example, α = 4, interest = (0, 1, 0.5):
    /// f = (e⁴, e⁵, e^4.5), w = (1, e⁵ − e⁴ + 1, e^4.5 − e⁴ + 1), P = w/Σw.
    #[test]
    fn probabilistic_pmf_worked_example() {
        let mut p = [0.0, 1.0, 0.5];
        probabilistic(&mut p, 4.0);
        let e = f64::exp;
        let w = [1.0, e(5.0) - e(4.0) + 1.0, e(4.5) - e(4.0) + 1.0];
        let s: f64 = w.iter().sum();
        for i in 0..3 {
            assert!((p[i] - w[i] / s).abs() < 1e-15);
        }
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // numbers: P = (0.0075624, 0.7170245, 0.2754132)
        assert!(
            (p[0] - 0.0075624).abs() < 1e-7
                && (p[1] - 0.7170245).abs() < 1e-7
                && (p[2] - 0.2754132).abs() < 1e-7
        );
    }
}
