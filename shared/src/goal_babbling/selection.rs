//! Goal selection strategies (SPEC §3.3, §3.4): one small trait and the
//! signals compared in Tables 3.4.1, 3.4.3, .3.1.

use crate::goal_babbling::interest::{self, Competence, GoalErrors};
use crate::support::rng::Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Chooses the next goal index. `current` is the goal the arm is at; it is
/// never returned when another goal exists (a zero-length path).
pub trait GoalSelection {
    fn select(&mut self, errors: &GoalErrors, current: Option<usize>, rng: &mut Rng) -> usize;
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Signal {
    /// Original Goal Babbling: uniform over the goals.
    Random,
    /// λ·RE + (1−λ)·FF, Eq. 3.3, deterministic arg-max.
    Interest,
    /// Competence [Baranes & Oudeyer]: |Prog|, arg-max.
    Competence,
    /// Learning progress (Oudeyer): max(0, −Prog), arg-max.
    Progress,
    /// λ·RE + (1−λ)·competence, Table 3.4.3.
    InterestCompetence,
    /// λ·RE + (1−λ)·learning progress, Table 3.4.3.
    InterestProgress,
    /// Probabilistic intrinsic signal over the interest, Eq. 4.13–4.16.
    Probabilistic,
}

impl Signal {
    pub const ALL: [Signal; 7] = [
        Signal::Random,
        Signal::Interest,
        Signal::Competence,
        Signal::Progress,
        Signal::InterestCompetence,
        Signal::InterestProgress,
        Signal::Probabilistic,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Signal::Random => "random",
            Signal::Interest => "interest",
            Signal::Competence => "competence",
            Signal::Progress => "progress",
            Signal::InterestCompetence => "interest-competence",
            Signal::InterestProgress => "interest-progress",
            Signal::Probabilistic => "probabilistic",
        }
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Signal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Signal::ALL
            .iter()
            .copied()
            .find(|x| x.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Signal::ALL.iter().map(|x| x.name()).collect();
                format!("unknown signal '{s}'; expected one of {}", names.join(", "))
            })
    }
}

/// A signal with its parameters and reusable buffers.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Selector {
    pub signal: Signal,
    /// λ of Eq. 3.3.
    pub lambda: f64,
    /// α of Eq. 4.14.
    pub alpha: f64,
    #[serde(skip)]
    score: Vec<f64>,
    #[serde(skip)]
    tmp: Vec<f64>,
    #[serde(skip)]
    cand: Vec<usize>,
}

impl PartialEq for Selector {
    fn eq(&self, o: &Self) -> bool {
        self.signal == o.signal && self.lambda == o.lambda && self.alpha == o.alpha
    }
}

impl Selector {
    pub fn new(signal: Signal, lambda: f64, alpha: f64) -> Self {
        Selector {
            signal,
            lambda,
            alpha,
            score: Vec::new(),
            tmp: Vec::new(),
            cand: Vec::new(),
        }
    }

    /// The per-goal score the signal maximises (or, for `Probabilistic`, the
    /// selection PMF before excluding the current goal). `Random` gives a
    /// uniform PMF.
    pub fn scores(&mut self, errors: &GoalErrors) -> &[f64] {
        let g = errors.len();
        self.score.resize(g, 0.0);
        self.tmp.resize(g, 0.0);
        let comp = match self.signal {
            Signal::Interest | Signal::Probabilistic => Some(Competence::Forgetting),
            Signal::InterestCompetence => Some(Competence::Change),
            Signal::InterestProgress => Some(Competence::LearningProgress),
            _ => None,
        };
        match self.signal {
            Signal::Random => self.score.fill(1.0 / g as f64),
            Signal::Competence => interest::competence(errors, Competence::Change, &mut self.score),
            Signal::Progress => {
                interest::competence(errors, Competence::LearningProgress, &mut self.score)
            }
            _ => {
                interest::interest(
                    errors,
                    self.lambda,
                    comp.unwrap(),
                    &mut self.score,
                    &mut self.tmp,
                );
                if self.signal == Signal::Probabilistic {
                    interest::probabilistic(&mut self.score, self.alpha);
                }
            }
        }
        &self.score
    }
}

impl GoalSelection for Selector {
    fn select(&mut self, errors: &GoalErrors, current: Option<usize>, rng: &mut Rng) -> usize {
        self.select_among(errors, current, None, rng)
    }
}

impl Selector {
    /// [`GoalSelection::select`] restricted to the goals whose `mask` entry
    /// is true (a branch's own goals, see [`crate::discovery::branches`]); `None`
    /// allows every goal and draws exactly as `select`. The mask must allow
    /// at least one goal.
    pub fn select_among(
        &mut self,
        errors: &GoalErrors,
        current: Option<usize>,
        mask: Option<&[bool]>,
        rng: &mut Rng,
    ) -> usize {
        let g = errors.len();
        assert!(g > 0, "no goals to select from");
        let open = |i: usize| mask.is_none_or(|m| m[i]);
        let n_open = mask.map_or(g, |m| m.iter().filter(|&&b| b).count());
        assert!(n_open > 0, "the mask allows no goal");
        let allowed = |i: usize| open(i) && (n_open == 1 || Some(i) != current);
        if self.signal != Signal::Random {
            // Until every window is full FF is undefined: pick at random among
            // goals whose window is not yet full (as pygb does).
            self.cand.clear();
            self.cand
                .extend((0..g).filter(|&i| allowed(i) && !errors.is_full(i)));
            if !self.cand.is_empty() {
                return self.cand[rng.below(self.cand.len())];
            }
        }
        match self.signal {
            Signal::Random if mask.is_none() => {
                let k = rng.below(if g > 1 && current.is_some() { g - 1 } else { g });
                match current {
                    Some(c) if g > 1 && k >= c => k + 1,
                    _ => k,
                }
            }
            Signal::Random => {
                self.cand.clear();
                self.cand.extend((0..g).filter(|&i| allowed(i)));
                self.cand[rng.below(self.cand.len())]
            }
            Signal::Probabilistic => {
                self.scores(errors);
                for i in 0..g {
                    if !allowed(i) {
                        self.score[i] = 0.0;
                    }
                }
                if mask.is_some() && self.score.iter().all(|&p| p <= 0.0) {
                    self.cand.clear();
                    self.cand.extend((0..g).filter(|&i| allowed(i)));
                    return self.cand[rng.below(self.cand.len())];
                }
                rng.weighted(&self.score)
            }
            _ => {
                self.scores(errors);
                let best = (0..g)
                    .filter(|&i| allowed(i))
                    .map(|i| self.score[i])
                    .fold(f64::NEG_INFINITY, f64::max);
                self.cand.clear();
                self.cand
                    .extend((0..g).filter(|&i| allowed(i) && self.score[i] == best));
                self.cand[rng.below(self.cand.len())]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full(errs: &[[f64; 4]]) -> GoalErrors {
        let mut e = GoalErrors::new(errs.len(), 4);
        for (g, h) in errs.iter().enumerate() {
            for &v in h {
                e.record(g, v);
            }
        }
        e
    }

    /// A mask keeps every signal to the allowed goals (also before the
    /// windows are full), and `None` draws exactly as `select`.
    #[test]
    fn mask_restricts_every_signal_and_none_is_select() {
        let e = full(&[
            [1.0, 1.0, 1.0, 1.0],
            [1.0, 1.0, 1.0, 9.0],
            [1.0, 1.0, 1.0, 3.0],
            [1.0, 1.0, 1.0, 2.0],
        ]);
        let mut part = GoalErrors::new(4, 4);
        part.record(1, 1.0);
        let mask = [true, false, true, true];
        for sig in Signal::ALL {
            let mut s = Selector::new(sig, 0.5, 4.0);
            let (mut r1, mut r2) = (Rng::seed(3), Rng::seed(3));
            for k in 0..200 {
                let cur = Some(k % 4);
                for errs in [&e, &part] {
                    let g = s.select_among(errs, cur, Some(&mask), &mut r1);
                    assert!(mask[g] && Some(g) != cur, "{sig:?} picked {g}");
                }
                let mut t = Selector::new(sig, 0.5, 4.0);
                let mut r3 = r2.clone();
                assert_eq!(
                    s.select_among(&e, cur, None, &mut r2),
                    t.select(&e, cur, &mut r3),
                    "{sig:?}"
                );
                r2 = r3;
            }
            // A single allowed goal is returned even when it is the current one.
            let one = [false, false, true, false];
            assert_eq!(s.select_among(&e, Some(2), Some(&one), &mut r1), 2);
        }
    }

    #[test]
    fn parses_names() {
        for s in Signal::ALL {
            assert_eq!(s.name().parse::<Signal>().unwrap(), s);
        }
        assert!("bogus".parse::<Signal>().unwrap_err().contains("interest"));
    }

    #[test]
    fn interest_picks_argmax_but_never_current() {
        let e = full(&[
            [1.0, 1.0, 1.0, 1.0],
            [1.0, 1.0, 1.0, 5.0],
            [1.0, 1.0, 1.0, 3.0],
        ]);
        let mut s = Selector::new(Signal::Interest, 0.5, 4.0);
        let mut rng = Rng::seed(1);
        assert_eq!(s.select(&e, Some(0), &mut rng), 1);
        assert_eq!(s.select(&e, Some(1), &mut rng), 2);
    }

    #[test]
    fn unfilled_windows_are_tried_first_at_random() {
        let mut e = full(&[[1.0; 4], [9.0; 4], [1.0; 4]]);
        e.add_goal();
        e.record(3, 0.0);
        let mut s = Selector::new(Signal::Interest, 0.5, 4.0);
        let mut rng = Rng::seed(1);
        for _ in 0..20 {
            assert_eq!(s.select(&e, Some(1), &mut rng), 3);
        }
        // When the only unfilled goal is the current one, select normally.
        assert_eq!(s.select(&e, Some(3), &mut rng), 1);
    }

    #[test]
    fn ties_are_broken_at_random() {
        let e = full(&[[1.0; 4], [2.0; 4], [2.0; 4]]);
        let mut s = Selector::new(Signal::Interest, 1.0, 4.0);
        let mut rng = Rng::seed(5);
        let mut seen = [0; 3];
        for _ in 0..1000 {
            seen[s.select(&e, Some(0), &mut rng)] += 1;
        }
        assert_eq!(seen[0], 0);
        assert!(seen[1] > 400 && seen[2] > 400, "{seen:?}");
    }

    #[test]
    fn random_never_repeats_current_and_is_uniform() {
        let e = GoalErrors::new(4, 4);
        let mut s = Selector::new(Signal::Random, 0.5, 4.0);
        let mut rng = Rng::seed(2);
        let mut seen = [0usize; 4];
        for _ in 0..30_000 {
            seen[s.select(&e, Some(2), &mut rng)] += 1;
        }
        assert_eq!(seen[2], 0);
        for i in [0, 1, 3] {
            assert!((seen[i] as f64 - 10_000.0).abs() < 350.0, "{seen:?}");
        }
    }

    /// Empirical frequencies of the probabilistic signal over 10⁵ draws match
    /// its PMF (with the current goal excluded and renormalised) within 1%.
    #[test]
    fn probabilistic_frequencies_match_pmf() {
        let e = full(&[
            [3.0, 2.0, 2.0, 1.0],
            [1.0, 1.0, 2.0, 2.5],
            [2.0; 4],
            [1.0, 2.0, 1.0, 2.0],
            [0.5; 4],
        ]);
        let mut s = Selector::new(Signal::Probabilistic, 0.5, 4.0);
        let pmf = s.scores(&e).to_vec();
        assert!((pmf.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let current = 1;
        let rest: f64 = pmf
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != current)
            .map(|(_, p)| p)
            .sum();
        let mut rng = Rng::seed(11);
        let draws = 100_000;
        let mut counts = [0usize; 5];
        for _ in 0..draws {
            counts[s.select(&e, Some(current), &mut rng)] += 1;
        }
        assert_eq!(counts[current], 0);
        for i in (0..5).filter(|&i| i != current) {
            let expected = pmf[i] / rest;
            let got = counts[i] as f64 / draws as f64;
            assert!(
                (got - expected).abs() < 0.01,
                "goal {i}: {got} vs {expected}"
            );
        }
    }
}
