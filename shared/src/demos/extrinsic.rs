//! The probabilistic extrinsic signal (thesis §4.3.1, Eq. 4.9–4.12,
//! Appendix .2): auxiliary goals around novel new goals and the goal PMF that
//! drives the extrinsic phase. Goals are indices into the goal set G;
//! positions in metres.

use crate::support::rng::Rng;
use crate::support::stats::distance as dist;
use serde::{Deserialize, Serialize};

/// Each goal's distance to its nearest other goal (m); none for fewer than
/// two goals.
pub fn nearest_neighbour_distances(goals: &[&[f64]]) -> Vec<f64> {
    goals
        .iter()
        .enumerate()
        .map(|(i, a)| {
            goals
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, b)| dist(a, b))
                .fold(f64::INFINITY, f64::min)
        })
        .filter(|d| d.is_finite())
        .collect()
}

/// r of Eq. 4.9: the largest nearest-neighbour spacing within G_train
/// (metres); 0 for fewer than two goals.
pub fn train_spacing(train: &[&[f64]]) -> f64 {
    nearest_neighbour_distances(train)
        .into_iter()
        .fold(0.0, f64::max)
}

/// Eq. 4.9: k = 2·max(round(d_min / r), 1) with d_min the distance from the
/// novel new goal to its nearest training goal. `r = 0` gives k = 2.
pub fn auxiliary_count(d_min: f64, r: f64) -> usize {
    let ratio = if r > 0.0 { (d_min / r).round() } else { 0.0 };
    2 * (ratio as usize).max(1)
}

/// The auxiliary goals of one novel new goal (Eq. 4.9): its k nearest goals
/// among `candidates` (indices into `positions`), nearest first, ties by
/// index. `d_min` is taken over `train` — all of G_train — and `r` likewise.
/// Callers pass the non-novel training goals as candidates so that
/// A ⊆ T = G ∖ G_novel, as Appendix .2 assumes.
pub fn auxiliary_goals(
    novel: &[f64],
    positions: &[Vec<f64>],
    train: &[usize],
    candidates: &[usize],
) -> Vec<usize> {
    let train_pos: Vec<&[f64]> = train.iter().map(|&i| positions[i].as_slice()).collect();
    let r = train_spacing(&train_pos);
    let d_min = train_pos
        .iter()
        .map(|p| dist(novel, p))
        .fold(f64::INFINITY, f64::min);
    if !d_min.is_finite() {
        return Vec::new();
    }
    let k = auxiliary_count(d_min, r);
    let mut c: Vec<(f64, usize)> = candidates
        .iter()
        .map(|&i| (dist(novel, &positions[i]), i))
        .collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    c.into_iter().take(k).map(|(_, i)| i).collect()
}

/// wₙ(g) = ⌈10·NND(g)⌉ + w0 (Eq. 4.12).
pub fn novel_weight(nnd: f64, w0: f64) -> f64 {
    (10.0 * nnd).ceil() + w0
}

/// The three actions of S = {t, a, n} (Eq. 4.11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Action {
    /// A uniform goal of T = G ∖ G_novel.
    Trained,
    /// A uniform auxiliary goal of A (only right after a novel goal).
    Auxiliary,
    /// A novel goal, with probability ∝ wₙ.
    Novel,
}

/// The extrinsic goal PMF (Eq. 4.10–4.12) over the current goal sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtrinsicPmf {
    pub w0: f64,
    pub wa: f64,
    /// T = G ∖ G_novel.
    pub trained: Vec<usize>,
    /// A = G_a ⊆ T.
    pub auxiliary: Vec<usize>,
    /// N = G_novel.
    pub novel: Vec<usize>,
    /// wₙ of each goal in `novel` (same order).
    pub novel_weights: Vec<f64>,
    /// The previously selected goal was novel (event e of Appendix .2).
    pub prev_novel: bool,
}

/// Closed-form action probabilities of Appendix .2 at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionProbabilities {
    /// P(e): the probability that the goal chosen at this step is novel.
    pub novel: f64,
    pub trained: f64,
    pub auxiliary: f64,
}

impl ExtrinsicPmf {
    /// w0 > 0, wa > w0 (Eq. 4.12); `novel_nnd` pairs each novel goal with
    /// its NND.
    pub fn new(
        w0: f64,
        wa: f64,
        trained: Vec<usize>,
        auxiliary: Vec<usize>,
        novel_nnd: &[(usize, f64)],
    ) -> Self {
        ExtrinsicPmf {
            w0,
            wa,
            trained,
            auxiliary,
            novel: novel_nnd.iter().map(|&(g, _)| g).collect(),
            novel_weights: novel_nnd
                .iter()
                .map(|&(_, nnd)| novel_weight(nnd, w0))
                .collect(),
            prev_novel: false,
        }
    }

    fn w_novel(&self) -> f64 {
        self.novel_weights.iter().sum()
    }

    /// Action weights given e (the previous goal was novel): a is offered
    /// only after a novel goal (§4.3.1); empty sets get weight 0.
    fn action_weights(&self, prev_novel: bool) -> [f64; 3] {
        let t = if self.trained.is_empty() {
            0.0
        } else {
            self.w0
        };
        let a = if prev_novel && !self.auxiliary.is_empty() {
            self.wa
        } else {
            0.0
        };
        [t, a, self.w_novel()]
    }

    /// Appendix .2: P(t), P(a), P(n) at step j given P(e_{j−1}).
    pub fn step_probabilities(&self, p_prev_novel: f64) -> ActionProbabilities {
        let cond = |e: bool| {
            let w = self.action_weights(e);
            let s: f64 = w.iter().sum();
            if s > 0.0 {
                [w[0] / s, w[1] / s, w[2] / s]
            } else {
                [0.0; 3]
            }
        };
        let (after_n, after_other) = (cond(true), cond(false));
        let p = p_prev_novel;
        let mix = |k: usize| after_n[k] * p + after_other[k] * (1.0 - p);
        ActionProbabilities {
            trained: mix(0),
            auxiliary: mix(1),
            novel: mix(2),
        }
    }

    /// Draws an action and a goal; never returns `current` (the goal the arm
    /// is at: a zero-length path teaches nothing) unless it is the only goal.
    /// An action whose set holds only `current` is redrawn without it.
    pub fn select(&mut self, current: Option<usize>, rng: &mut Rng) -> (Action, usize) {
        let others = |set: &[usize]| set.iter().filter(|&&g| Some(g) != current).count();
        let mut w = self.action_weights(self.prev_novel);
        if others(&self.trained) == 0 {
            w[0] = 0.0;
        }
        if others(&self.auxiliary) == 0 {
            w[1] = 0.0;
        }
        let novel_w: Vec<f64> = self
            .novel
            .iter()
            .zip(&self.novel_weights)
            .map(|(&g, &wn)| if Some(g) == current { 0.0 } else { wn })
            .collect();
        w[2] = novel_w.iter().sum();
        if w.iter().sum::<f64>() <= 0.0 {
            // Only `current` is left.
            let g = current.expect("an ExtrinsicPmf has at least one goal");
            self.prev_novel = self.novel.contains(&g);
            return (Action::Novel, g);
        }
        let uniform = |set: &[usize], rng: &mut Rng| {
            let c: Vec<usize> = set
                .iter()
                .copied()
                .filter(|&g| Some(g) != current)
                .collect();
            c[rng.below(c.len())]
        };
        let (action, goal) = match rng.weighted(&w) {
            0 => (Action::Trained, uniform(&self.trained, rng)),
            1 => (Action::Auxiliary, uniform(&self.auxiliary, rng)),
            _ => (Action::Novel, self.novel[rng.weighted(&novel_w)]),
        };
        self.prev_novel = self.novel.contains(&goal);
        (action, goal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_4_9_counts_and_neighbours() {
        // r = 0.1 (unit spacing on a line), d_min = 0.26 → round(2.6) = 3 → k = 6.
        assert_eq!(auxiliary_count(0.26, 0.1), 6);
        assert_eq!(auxiliary_count(0.04, 0.1), 2, "at least two");
        assert_eq!(auxiliary_count(0.3, 0.0), 2);
        let positions: Vec<Vec<f64>> = (0..8)
            .map(|i| vec![i as f64 * 0.1, 0.0])
            .chain([vec![-0.16, 0.0]])
            .collect();
        let train: Vec<usize> = (0..8).collect();
        assert!(
            (train_spacing(&[&positions[0], &positions[1], &positions[3]]) - 0.2).abs() < 1e-12
        );
        // Novel goal at x = −0.16: d_min 0.16, r 0.1 → round(1.6) = 2 → k = 4.
        let a = auxiliary_goals(&positions[8], &positions, &train, &train);
        assert_eq!(a, vec![0, 1, 2, 3]);
        // Candidates restrict the choice (novel training goals are excluded).
        let a = auxiliary_goals(&positions[8], &positions, &train, &[1, 5, 7]);
        assert_eq!(a, vec![1, 5, 7]);
    }

    #[test]
    fn eq_4_12_novel_weight() {
        assert_eq!(novel_weight(0.0, 1.0), 1.0);
        assert_eq!(novel_weight(1.0, 1.0), 11.0);
        assert_eq!(novel_weight(0.6794, 1.0), 8.0);
    }

    fn sample_pmf() -> ExtrinsicPmf {
        // T = {0..6}, A = {1, 2, 3} ⊆ T, N = {7, 8} with NND 1 and 0.42.
        ExtrinsicPmf::new(
            1.0,
            5.0,
            (0..7).collect(),
            vec![1, 2, 3],
            &[(7, 1.0), (8, 0.42)],
        )
    }

    /// Appendix .2: over 10⁵ selections the empirical frequency of every
    /// action and of every goal set matches the closed form (the Markov chain
    /// P(e_j) = P(e_j|e_{j−1})P(e_{j−1}) + P(e_j|ē_{j−1})P(ē_{j−1}), P(e₀) = 0,
    /// averaged over the steps) within one percentage point.
    #[test]
    fn appendix_2_frequencies_match_closed_form() {
        let mut pmf = sample_pmf();
        let steps = 100_000;
        let mut rng = Rng::seed(7);
        let mut count = [0usize; 3];
        let mut goals = [0usize; 9];
        let mut p_e = 0.0;
        let mut expect = [0.0f64; 3];
        for _ in 0..steps {
            let p = pmf.step_probabilities(p_e);
            expect[0] += p.trained / steps as f64;
            expect[1] += p.auxiliary / steps as f64;
            expect[2] += p.novel / steps as f64;
            p_e = p.novel;
            let (a, g) = pmf.select(None, &mut rng);
            count[a as usize] += 1;
            goals[g] += 1;
        }
        let freq = |c: usize| c as f64 / steps as f64;
        for k in 0..3 {
            assert!(
                (freq(count[k]) - expect[k]).abs() < 0.01,
                "action {k}: {} vs {}",
                freq(count[k]),
                expect[k]
            );
        }
        // Goal sets: P(T∖A) = (nT−nA)/nT·ρ0, P(A) = ρa + nA/nT·ρ0, P(N) = P(n),
        // and each novel goal gets P(n)·wₙ(g)/Σwₙ.
        let (nt, na) = (7.0, 3.0);
        let p_t_not_a = (nt - na) / nt * expect[0];
        let p_a = expect[1] + na / nt * expect[0];
        let f_t_not_a = freq(goals[0] + goals[4] + goals[5] + goals[6]);
        let f_a = freq(goals[1] + goals[2] + goals[3]);
        assert!(
            (f_t_not_a - p_t_not_a).abs() < 0.01,
            "{f_t_not_a} vs {p_t_not_a}"
        );
        assert!((f_a - p_a).abs() < 0.01, "{f_a} vs {p_a}");
        let wn = [11.0, 6.0];
        for (k, g) in [7usize, 8].into_iter().enumerate() {
            let p = expect[2] * wn[k] / 17.0;
            assert!(
                (freq(goals[g]) - p).abs() < 0.01,
                "goal {g}: {} vs {p}",
                freq(goals[g])
            );
        }
        // The closed form itself: the stationary P(e) solves
        // p = p·W/(w0+wa+W) + (1−p)·W/(w0+W) with W = 17.
        let (pee, pne) = (17.0 / 23.0, 17.0 / 18.0);
        let stationary = pne / (1.0 - pee + pne);
        assert!((p_e - stationary).abs() < 1e-12);
    }

    #[test]
    fn auxiliary_only_after_novel_and_current_never_chosen() {
        let mut pmf = sample_pmf();
        let mut rng = Rng::seed(3);
        let mut current = None;
        let mut prev_novel = false;
        for _ in 0..20_000 {
            let (a, g) = pmf.select(current, &mut rng);
            assert_ne!(Some(g), current);
            if a == Action::Auxiliary {
                assert!(prev_novel, "a offered without a novel goal before");
                assert!(pmf.auxiliary.contains(&g));
            }
            prev_novel = pmf.novel.contains(&g);
            current = Some(g);
        }
        // One novel goal, the arm at it: n is impossible, the rest still works.
        let mut one = ExtrinsicPmf::new(1.0, 5.0, vec![0, 1], vec![1], &[(2, 1.0)]);
        for _ in 0..100 {
            let (_, g) = one.select(Some(2), &mut rng);
            assert_ne!(g, 2);
        }
        // Only the current goal exists.
        let mut lone = ExtrinsicPmf::new(1.0, 5.0, vec![], vec![], &[(0, 1.0)]);
        assert_eq!(lone.select(Some(0), &mut rng).1, 0);
    }

    #[test]
    fn closed_form_rows_sum_to_one() {
        let pmf = sample_pmf();
        for p in [0.0, 0.3, 1.0] {
            let s = pmf.step_probabilities(p);
            assert!((s.trained + s.auxiliary + s.novel - 1.0).abs() < 1e-12);
        }
        assert_eq!(pmf.step_probabilities(0.0).auxiliary, 0.0);
    }
}
