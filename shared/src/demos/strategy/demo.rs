//! A demonstrated goal: checked, judged known or novel (§4.2), and the
//! extrinsic episode it starts (§4.3.1).

use super::{DemoAction, DemoVerdict, Episode, Mode, Strategy, StrategyEvent};
use crate::demos::extrinsic::{auxiliary_goals, ExtrinsicPmf};
use crate::demos::novelty::{five_numbers, novelty};
use crate::support::stats::{distance as dist, rmse};

/// Checks a demonstrated goal: finite, of the task dimension, inside the
/// workspace bounds (metres, one [low, high] per coordinate) when given.
pub fn check_demo(goal: &[f64], dim: usize, workspace: Option<&[[f64; 2]]>) -> Result<(), String> {
    if goal.len() != dim {
        return Err(format!(
            "goal {goal:?} has {} coordinates, the task space has {dim}",
            goal.len()
        ));
    }
    if goal.iter().any(|v| !v.is_finite()) {
        return Err(format!("goal {goal:?} has a non-finite coordinate"));
    }
    if let Some(ws) = workspace {
        for (i, (v, [lo, hi])) in goal.iter().zip(ws).enumerate() {
            if v < lo || v > hi {
                return Err(format!(
                    "goal {goal:?}: coordinate {i} = {v} m lies outside the workspace [{lo}, {hi}] m"
                ));
            }
        }
    }
    Ok(())
}

impl Strategy {
    /// Judges a demonstrated goal after its noise-free try (error `error_m`,
    /// metres). `positions` is G; `epoch` the learner's epoch count. If the
    /// returned action is `AddGoal`, the caller appends `goal` to G and calls
    /// [`Strategy::add_goal`].
    pub fn judge_demo(
        &mut self,
        positions: &[Vec<f64>],
        goal: &[f64],
        error_m: f64,
    ) -> (DemoVerdict, DemoAction) {
        let merged = positions
            .iter()
            .enumerate()
            .map(|(i, p)| (dist(p, goal), i))
            .filter(|(d, _)| *d <= self.params.merge_distance_m)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i);
        if let Some(into) = merged {
            self.events.push(StrategyEvent::DemoMerged {
                goal: goal.to_vec(),
                into,
            });
        }
        let summary = five_numbers(&self.train_errors());
        let (Some(summary), Some(e_thr)) = (summary, self.e_thr()) else {
            self.events.push(StrategyEvent::DemoNoStatistics {
                goal: goal.to_vec(),
            });
            return (DemoVerdict::NoStatistics, DemoAction::Nothing);
        };
        // ND and NND against the threshold in force (frozen in an episode).
        let mut s = summary;
        s.upper_inner_fence = e_thr;
        let n = novelty(error_m, &s, self.e_max(error_m));
        if !n.novel {
            self.events.push(StrategyEvent::DemoKnown {
                goal: goal.to_vec(),
                error_m,
                e_thr_m: e_thr,
            });
            return (
                DemoVerdict::Known {
                    error_m,
                    e_thr_m: e_thr,
                    nd: n.degree,
                    merged_into: merged,
                },
                DemoAction::Nothing,
            );
        }
        let index = merged.unwrap_or(positions.len());
        let verdict = DemoVerdict::Novel {
            error_m,
            e_thr_m: e_thr,
            nd: n.degree,
            nnd: n.normalised,
            goal: index,
            merged: merged.is_some(),
        };
        let joined = !self.params.enabled || matches!(self.mode, Mode::Recovering(_));
        self.events.push(StrategyEvent::DemoNovel {
            goal: goal.to_vec(),
            index,
            error_m,
            e_thr_m: e_thr,
            nd: n.degree,
            nnd: n.normalised,
            joined: joined && merged.is_none(),
        });
        let action = if merged.is_some() {
            DemoAction::Nothing
        } else {
            DemoAction::AddGoal
        };
        (verdict, action)
    }

    /// After a `Novel` verdict of [`Strategy::judge_demo`] (with `AddGoal`
    /// the caller has appended the goal: `goal = positions.len() - 1`):
    /// records its error and enters (or updates) the extrinsic phase with
    /// the threshold it was judged against. `epoch`: the learner's count.
    pub fn after_novel_demo(
        &mut self,
        positions: &[Vec<f64>],
        goal: usize,
        added: bool,
        error_m: f64,
        epoch: u64,
    ) {
        let e_thr_m = self.e_thr().expect("judged against statistics");
        if added {
            let joined = !self.params.enabled || matches!(self.mode, Mode::Recovering(_));
            self.add_goal(joined, true, error_m);
        } else {
            self.errors[goal] = error_m;
        }
        if !self.params.enabled {
            return;
        }
        match self.mode {
            Mode::Intrinsic => {
                let baseline_rmse_m = self
                    .history
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                let baseline_rmse_m = if baseline_rmse_m.is_finite() {
                    baseline_rmse_m
                } else {
                    rmse(&self.train_errors())
                };
                let mut baseline = self.train.clone();
                if added {
                    *baseline.last_mut().unwrap() = false;
                }
                self.best = None;
                self.recovery.clear();
                self.mode = Mode::Extrinsic(Episode {
                    e_thr_m,
                    baseline_rmse_m,
                    baseline,
                    started_epoch: epoch,
                    switch_backs: 0,
                });
                self.rebuild_pmf(positions);
                let pmf = self.pmf.as_ref().unwrap();
                self.events.push(StrategyEvent::ExtrinsicEntered {
                    epoch,
                    e_thr_m,
                    novel: pmf.novel.clone(),
                    auxiliary: pmf.auxiliary.clone(),
                });
            }
            Mode::Extrinsic(_) => self.rebuild_pmf(positions),
            Mode::Recovering(_) => {}
        }
    }

    /// Novel goals (with NND) against the episode's frozen E_thr.
    pub(super) fn novel_now(&self, e_thr: f64) -> Vec<(usize, f64)> {
        let e_max = self.e_max(f64::NEG_INFINITY);
        let span = e_max - e_thr;
        self.errors
            .iter()
            .enumerate()
            .filter(|(_, e)| e.is_finite() && **e > e_thr)
            .map(|(g, e)| {
                (
                    g,
                    if span > 0.0 {
                        ((e - e_thr) / span).max(0.0)
                    } else {
                        0.0
                    },
                )
            })
            .collect()
    }

    pub(super) fn rebuild_pmf(&mut self, positions: &[Vec<f64>]) {
        let (Mode::Extrinsic(ep) | Mode::Recovering(ep)) = &self.mode else {
            self.pmf = None;
            return;
        };
        let novel = self.novel_now(ep.e_thr_m);
        let is_novel = |g: usize| novel.iter().any(|&(n, _)| n == g);
        let g_count = positions.len();
        let trained: Vec<usize> = (0..g_count).filter(|&g| !is_novel(g)).collect();
        let base: Vec<usize> = (0..g_count).filter(|&g| ep.baseline[g]).collect();
        let candidates: Vec<usize> = base.iter().copied().filter(|&g| !is_novel(g)).collect();
        let mut aux = Vec::new();
        for &(g, _) in &novel {
            // Auxiliary goals only for novel *new* goals (§4.3.1).
            if self.demo[g] && !ep.baseline[g] {
                aux.extend(auxiliary_goals(
                    &positions[g],
                    positions,
                    &base,
                    &candidates,
                ));
            }
        }
        aux.sort_unstable();
        aux.dedup();
        let prev = self.pmf.as_ref().is_some_and(|p| p.prev_novel);
        let mut pmf = ExtrinsicPmf::new(self.params.w0, self.params.wa, trained, aux, &novel);
        pmf.prev_novel = prev;
        self.pmf = Some(pmf);
    }
}
