//! The exploration strategy (thesis §4.1 (A), §4.2, §4.4): an explicit state
//! machine that decides between intrinsic and extrinsic exploration.
//!
//! ```text
//!  Intrinsic ──demo tried, novel──▶ Extrinsic (E_thr frozen)
//!     ▲  │ demo tried, known: exploit, stay        │
//!     │  └─────────────────────                    │ no goal of G novel → new goals join G_train
//!     ├──────────────────────────────────────────◀─┤ epoch cap reached → join, give up,
//!     │                                            │   return to the episode's best map
//!     │                                            │ error on G_train > intrinsic level
//!     │                                            ▼   → new goals join G_train
//!     └──────── nothing novel ─────────── Recovering (intrinsic on all of G)
//!                                            │ G_train back at the level, or its
//!                                            │ RMSE stopped falling; goals still novel
//!                                            └──────────▶ Extrinsic again
//! ```
//!
//! The switch back (§4.4) is the thesis's; when a recovery ends and what an
//! abandoned episode leaves are this project's choices: the recovery also
//! ends on a plateau (the mean G_train RMSE of its last `baseline_epochs`
//! epochs no lower than of the `baseline_epochs` before), without moving the
//! intrinsic level, and an episode stopped at `max_epochs` returns to the
//! map of its best validated epoch (fewest goals novel, then the lowest
//! RMSE over G).
//!
//! Every transition is a typed [`StrategyEvent`] with its reason. Goals are
//! indices into the learner's goal set G (G_train ∪ G_new); errors in metres.

mod demo;
mod events;
mod params;
#[cfg(test)]
mod tests;

pub use demo::check_demo;
pub use events::{DemoAction, DemoVerdict, Episode, Mode, StrategyEvent};
pub use params::ExtrinsicParams;

use crate::demos::extrinsic::ExtrinsicPmf;
use crate::demos::novelty::five_numbers;
use crate::support::stats::rmse;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Strategy {
    params: ExtrinsicParams,
    mode: Mode,
    /// Per goal of G: in G_train.
    train: Vec<bool>,
    /// Per goal of G: it came from a demonstration.
    demo: Vec<bool>,
    /// Latest epoch-end validation error of every goal (NaN: none yet).
    errors: Vec<f64>,
    /// G_train RMSE at the last `baseline_epochs` intrinsic epoch ends.
    history: VecDeque<f64>,
    pmf: Option<ExtrinsicPmf>,
    /// G_train RMSE at the recovery's epoch ends, newest last (at most
    /// 2·`baseline_epochs`; cleared at each switch-back).
    #[serde(skip)]
    recovery: VecDeque<f64>,
    /// The episode's best validated epoch so far: (epoch count, goals
    /// novel, RMSE over G in metres). Not checkpointed, like the learner's
    /// copy of that map.
    #[serde(skip)]
    best: Option<(u64, usize, f64)>,
    /// Set when an episode was stopped at `max_epochs`; taken by the learner.
    #[serde(skip)]
    abandoned: bool,
    #[serde(skip)]
    events: Vec<StrategyEvent>,
}

impl Strategy {
    /// `goals` training goals, none demonstrated.
    pub fn new(goals: usize, params: ExtrinsicParams) -> Self {
        Strategy {
            params,
            mode: Mode::Intrinsic,
            train: vec![true; goals],
            demo: vec![false; goals],
            errors: vec![f64::NAN; goals],
            history: VecDeque::new(),
            pmf: None,
            recovery: VecDeque::new(),
            best: None,
            abandoned: false,
            events: Vec::new(),
        }
    }

    pub fn mode(&self) -> &Mode {
        &self.mode
    }
    pub fn params(&self) -> &ExtrinsicParams {
        &self.params
    }
    pub(crate) fn set_params(&mut self, p: ExtrinsicParams) {
        self.params = p;
    }
    pub fn is_train(&self, g: usize) -> bool {
        self.train[g]
    }
    pub fn is_demo(&self, g: usize) -> bool {
        self.demo[g]
    }
    /// The extrinsic PMF while the extrinsic phase runs.
    pub fn pmf_mut(&mut self) -> Option<&mut ExtrinsicPmf> {
        self.pmf.as_mut()
    }
    pub fn pmf(&self) -> Option<&ExtrinsicPmf> {
        self.pmf.as_ref()
    }
    /// Events since the last call, oldest first.
    pub fn take_events(&mut self) -> Vec<StrategyEvent> {
        std::mem::take(&mut self.events)
    }

    /// A goal appended to G (by the operator: a training goal).
    pub fn add_goal(&mut self, train: bool, demo: bool, error: f64) {
        self.train.push(train);
        self.demo.push(demo);
        self.errors.push(error);
        if let Mode::Extrinsic(ep) | Mode::Recovering(ep) = &mut self.mode {
            ep.baseline.push(false);
        }
    }

    /// Goal `i` removed from G: indices above shift down.
    pub fn remove_goal(&mut self, i: usize, positions_after: &[Vec<f64>]) {
        self.train.remove(i);
        self.demo.remove(i);
        self.errors.remove(i);
        if let Mode::Extrinsic(ep) | Mode::Recovering(ep) = &mut self.mode {
            ep.baseline.remove(i);
        }
        if self.pmf.is_some() {
            self.rebuild_pmf(positions_after);
        }
    }

    fn train_errors(&self) -> Vec<f64> {
        self.errors
            .iter()
            .zip(&self.train)
            .filter(|(e, &t)| t && e.is_finite())
            .map(|(e, _)| *e)
            .collect()
    }

    fn e_max(&self, extra: f64) -> f64 {
        self.errors
            .iter()
            .copied()
            .filter(|e| e.is_finite())
            .fold(extra, f64::max)
    }

    /// The novelty threshold now: frozen during an episode, else the upper
    /// inner fence of the latest G_train errors (Eq. 4.4).
    pub fn e_thr(&self) -> Option<f64> {
        match &self.mode {
            Mode::Extrinsic(ep) | Mode::Recovering(ep) => Some(ep.e_thr_m),
            Mode::Intrinsic => five_numbers(&self.train_errors()).map(|f| f.upper_inner_fence),
        }
    }

    fn join_all(&mut self) -> Vec<usize> {
        let joined: Vec<usize> = (0..self.train.len()).filter(|&g| !self.train[g]).collect();
        self.train.iter_mut().for_each(|t| *t = true);
        joined
    }

    /// During an episode, before [`Strategy::end_epoch`]: whether the map
    /// these validation errors (metres, one per goal of G) were measured on
    /// is the episode's best so far: fewer goals novel against the frozen
    /// E_thr, or as many and a lower RMSE over G. The learner keeps a copy
    /// of that map and returns to it if the episode is stopped at
    /// `max_epochs` ([`Strategy::take_abandoned`]).
    /// `epoch` is the learner's count before this epoch end.
    pub fn is_best_of_episode(&mut self, errors: &[f64], epoch: u64) -> bool {
        let (Mode::Extrinsic(ep) | Mode::Recovering(ep)) = &self.mode else {
            self.best = None;
            return false;
        };
        let novel = errors.iter().filter(|e| **e > ep.e_thr_m).count();
        let r = rmse(errors);
        let better = match self.best {
            None => true,
            Some((_, n, b)) => novel < n || (novel == n && r < b),
        };
        if better {
            self.best = Some((epoch, novel, r));
        }
        better
    }

    /// Whether the last [`Strategy::end_epoch`] stopped an episode at
    /// `max_epochs` (cleared by the call).
    pub fn take_abandoned(&mut self) -> bool {
        std::mem::take(&mut self.abandoned)
    }

    /// After the learner's epoch end: `errors` holds the validation error of
    /// every goal of G (metres), `positions` is G, `epoch` the new count.
    pub fn end_epoch(&mut self, positions: &[Vec<f64>], errors: &[f64], epoch: u64) {
        self.errors.clear();
        self.errors.extend_from_slice(errors);
        let mode = std::mem::replace(&mut self.mode, Mode::Intrinsic);
        self.mode = match mode {
            Mode::Intrinsic => {
                let r = rmse(&self.train_errors());
                if self.history.len() == self.params.baseline_epochs {
                    self.history.pop_front();
                }
                self.history.push_back(r);
                Mode::Intrinsic
            }
            Mode::Extrinsic(mut ep) => {
                let epochs = epoch - ep.started_epoch;
                let on_base = self.rmse_on(&ep.baseline);
                let novel = self.novel_now(ep.e_thr_m);
                if novel.is_empty() {
                    let joined = self.join_all();
                    self.events.push(StrategyEvent::ExtrinsicCompleted {
                        epoch,
                        epochs,
                        joined,
                    });
                    self.restart_history();
                    Mode::Intrinsic
                } else if epochs >= self.params.max_epochs {
                    self.join_all();
                    self.abandon(epoch, epochs, &novel);
                    self.restart_history();
                    Mode::Intrinsic
                } else if on_base > ep.baseline_rmse_m * (1.0 + self.params.deterioration_tolerance)
                {
                    let joined = self.join_all();
                    ep.switch_backs += 1;
                    self.recovery.clear();
                    self.events.push(StrategyEvent::SwitchedBack {
                        epoch,
                        train_rmse_m: on_base,
                        baseline_rmse_m: ep.baseline_rmse_m,
                        joined,
                    });
                    Mode::Recovering(ep)
                } else {
                    Mode::Extrinsic(ep)
                }
            }
            Mode::Recovering(ep) => {
                let epochs = epoch - ep.started_epoch;
                let on_base = self.rmse_on(&ep.baseline);
                let novel = self.novel_now(ep.e_thr_m);
                let w = self.params.baseline_epochs;
                if self.recovery.len() == 2 * w {
                    self.recovery.pop_front();
                }
                self.recovery.push_back(on_base);
                let plateau = self.recovery.len() == 2 * w && {
                    let older: f64 = self.recovery.iter().take(w).sum();
                    let newer: f64 = self.recovery.iter().skip(w).sum();
                    newer >= older
                };
                if novel.is_empty()
                    || on_base <= ep.baseline_rmse_m
                    || plateau
                    || epochs >= self.params.max_epochs
                {
                    if novel.is_empty() {
                        self.events
                            .push(StrategyEvent::RecoveryCompleted { epoch, epochs });
                        self.restart_history();
                        Mode::Intrinsic
                    } else if epochs >= self.params.max_epochs {
                        self.abandon(epoch, epochs, &novel);
                        self.restart_history();
                        Mode::Intrinsic
                    } else {
                        let baseline_rmse_m = ep.baseline_rmse_m;
                        self.mode = Mode::Extrinsic(ep);
                        self.rebuild_pmf(positions);
                        let pmf = self.pmf.as_ref().unwrap();
                        self.events.push(StrategyEvent::ExtrinsicResumed {
                            epoch,
                            novel: pmf.novel.clone(),
                            auxiliary: pmf.auxiliary.clone(),
                            train_rmse_m: on_base,
                            plateau: on_base > baseline_rmse_m,
                        });
                        return;
                    }
                } else {
                    Mode::Recovering(ep)
                }
            }
        };
        if matches!(self.mode, Mode::Extrinsic(_)) {
            self.rebuild_pmf(positions);
        } else {
            self.pmf = None;
        }
    }

    /// The episode stops at `max_epochs`: the learner returns to the
    /// episode's best map (see [`Strategy::is_best_of_episode`]).
    fn abandon(&mut self, epoch: u64, epochs: u64, novel: &[(usize, f64)]) {
        self.abandoned = true;
        self.events.push(StrategyEvent::ExtrinsicAbandoned {
            epoch,
            epochs,
            still_novel: novel.iter().map(|n| n.0).collect(),
            best: self.best,
        });
    }

    fn restart_history(&mut self) {
        self.history.clear();
        let r = rmse(&self.train_errors());
        self.history.push_back(r);
    }

    /// RMSE of the latest errors over the goals marked in `mask`.
    fn rmse_on(&self, mask: &[bool]) -> f64 {
        let e: Vec<f64> = self
            .errors
            .iter()
            .zip(mask)
            .filter(|(e, &m)| m && e.is_finite())
            .map(|(e, _)| *e)
            .collect();
        rmse(&e)
    }
}
