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

use crate::extrinsic::{auxiliary_goals, ExtrinsicPmf};
use crate::novelty::{five_numbers, novelty};
use crate::stats::{distance as dist, rmse};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::fmt;

/// Parameters of the extrinsic scheme (SPEC §3.5). Units: metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtrinsicParams {
    /// Run an extrinsic phase for novel demonstrated goals. Off: a novel
    /// demonstrated goal joins G_train at once and intrinsic learning goes on
    /// (scheme 1 of SPEC §3.7; the ablation of Table 4.4.1).
    pub enabled: bool,
    /// w0 of Eq. 4.12 (> 0).
    pub w0: f64,
    /// wa of Eq. 4.12 (> w0).
    pub wa: f64,
    /// The intrinsic phase's error level is the largest G_train validation
    /// RMSE over its last `baseline_epochs` epochs; the extrinsic phase
    /// switches back to intrinsic when the G_train RMSE exceeds it by more
    /// than `deterioration_tolerance`.
    pub baseline_epochs: usize,
    /// Relative margin over the intrinsic level before the error on G_train
    /// counts as deteriorated (0.1: 10 % worse).
    pub deterioration_tolerance: f64,
    /// An episode (extrinsic plus recovering epochs) ends after this many
    /// epochs even if goals are still novel (they may be unreachable).
    pub max_epochs: u64,
    /// A demonstrated goal closer than this to a goal of G is that goal.
    pub merge_distance_m: f64,
}

impl Default for ExtrinsicParams {
    fn default() -> Self {
        ExtrinsicParams {
            enabled: true,
            w0: 1.0,
            wa: 5.0,
            baseline_epochs: 10,
            deterioration_tolerance: 0.1,
            max_epochs: 1000,
            merge_distance_m: 1e-3,
        }
    }
}

impl ExtrinsicParams {
    /// Every violated constraint, as "key = value: reason".
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if !(self.w0 > 0.0 && self.w0.is_finite()) {
            p.push(format!(
                "extrinsic.w0 = {}: must be a finite number > 0",
                self.w0
            ));
        }
        if !(self.wa > self.w0 && self.wa.is_finite()) {
            p.push(format!(
                "extrinsic.wa = {}: must be finite and > w0 = {} (Eq. 4.12)",
                self.wa, self.w0
            ));
        }
        if !(self.deterioration_tolerance >= 0.0 && self.deterioration_tolerance.is_finite()) {
            p.push(format!(
                "extrinsic.deterioration_tolerance = {}: must be a finite number >= 0",
                self.deterioration_tolerance
            ));
        }
        if self.baseline_epochs == 0 {
            p.push("extrinsic.baseline_epochs = 0: must be >= 1".into());
        }
        if self.max_epochs == 0 {
            p.push("extrinsic.max_epochs = 0: must be >= 1".into());
        }
        if !(self.merge_distance_m >= 0.0 && self.merge_distance_m.is_finite()) {
            p.push(format!(
                "extrinsic.merge_distance_m = {}: must be a finite number >= 0 metres",
                self.merge_distance_m
            ));
        }
        p
    }
}

/// One extrinsic episode: from the switch until back to plain intrinsic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// E_thr (Eq. 4.4), frozen at the switch.
    pub e_thr_m: f64,
    /// The intrinsic phase's G_train RMSE level (see `baseline_epochs`).
    pub baseline_rmse_m: f64,
    /// G_train at the switch (per goal of G): deterioration is measured here.
    pub baseline: Vec<bool>,
    /// Epoch count at the switch.
    pub started_epoch: u64,
    pub switch_backs: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Mode {
    Intrinsic,
    Extrinsic(Episode),
    /// Switched back to intrinsic learning on all of G after the G_train
    /// error deteriorated; the episode resumes if goals are still novel.
    Recovering(Episode),
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Intrinsic => "intrinsic",
            Mode::Extrinsic(_) => "extrinsic",
            Mode::Recovering(_) => "recovering",
        }
    }
}

/// The outcome of a demonstrated goal's noise-free try (§4.2).
#[derive(Debug, Clone, PartialEq)]
pub enum DemoVerdict {
    /// E ≤ E_thr: the robot reaches it already; exploit, nothing is learned.
    Known {
        error_m: f64,
        e_thr_m: f64,
        nd: f64,
        /// The goal of G it coincides with, if any.
        merged_into: Option<usize>,
    },
    /// E > E_thr. `goal` is its index in G (new, or the one it merged into).
    Novel {
        error_m: f64,
        e_thr_m: f64,
        nd: f64,
        nnd: f64,
        goal: usize,
        merged: bool,
    },
    /// No validation errors yet: nothing to compare with.
    NoStatistics,
}

/// A transition of the strategy, with its reason.
#[derive(Debug, Clone, PartialEq)]
pub enum StrategyEvent {
    DemoKnown {
        goal: Vec<f64>,
        error_m: f64,
        e_thr_m: f64,
    },
    DemoNovel {
        goal: Vec<f64>,
        index: usize,
        error_m: f64,
        e_thr_m: f64,
        nd: f64,
        nnd: f64,
        /// Joined G_train at once (extrinsic scheme off, or recovering).
        joined: bool,
    },
    DemoMerged {
        goal: Vec<f64>,
        into: usize,
    },
    DemoNoStatistics {
        goal: Vec<f64>,
    },
    ExtrinsicEntered {
        epoch: u64,
        e_thr_m: f64,
        novel: Vec<usize>,
        auxiliary: Vec<usize>,
    },
    ExtrinsicCompleted {
        epoch: u64,
        epochs: u64,
        joined: Vec<usize>,
    },
    ExtrinsicAbandoned {
        epoch: u64,
        epochs: u64,
        still_novel: Vec<usize>,
        /// The episode's best validated map, which the learner returns to:
        /// (epoch count, goals novel, RMSE over G in metres).
        best: Option<(u64, usize, f64)>,
    },
    SwitchedBack {
        epoch: u64,
        train_rmse_m: f64,
        baseline_rmse_m: f64,
        joined: Vec<usize>,
    },
    ExtrinsicResumed {
        epoch: u64,
        novel: Vec<usize>,
        auxiliary: Vec<usize>,
        /// G_train RMSE (metres) when the recovery ended, and whether it
        /// ended on a plateau above the intrinsic level rather than at it.
        train_rmse_m: f64,
        plateau: bool,
    },
    RecoveryCompleted {
        epoch: u64,
        epochs: u64,
    },
}

impl fmt::Display for StrategyEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use StrategyEvent::*;
        match self {
            DemoKnown { goal, error_m, e_thr_m } => write!(f, "demo {goal:?} known: error {:.2} mm <= E_thr {:.2} mm; exploiting, nothing to learn", error_m * 1e3, e_thr_m * 1e3),
            DemoNovel { goal, index, error_m, e_thr_m, nd, nnd, joined } => write!(f, "demo {goal:?} novel: error {:.2} mm > E_thr {:.2} mm (ND {nd:.1} IQR, NND {nnd:.2}); goal {index}{}", error_m * 1e3, e_thr_m * 1e3, if *joined { ", joined G_train" } else { "" }),
            DemoMerged { goal, into } => write!(f, "demo {goal:?} coincides with goal {into}; merged"),
            DemoNoStatistics { goal } => write!(f, "demo {goal:?} not judged: no validation errors yet (wait for the first epoch)"),
            ExtrinsicEntered { epoch, e_thr_m, novel, auxiliary } => write!(f, "epoch {epoch}: extrinsic phase entered because goals {novel:?} are novel (E_thr {:.2} mm frozen); auxiliary goals {auxiliary:?}", e_thr_m * 1e3),
            ExtrinsicCompleted { epoch, epochs, joined } => write!(f, "epoch {epoch}: extrinsic phase done after {epochs} epochs: no goal is novel; goals {joined:?} joined G_train"),
            ExtrinsicAbandoned { epoch, epochs, still_novel, best } => {
                write!(f, "epoch {epoch}: extrinsic episode stopped after {epochs} epochs (max_epochs) with goals {still_novel:?} still novel; back to intrinsic")?;
                match best {
                    Some((e, n, r)) => write!(f, ", returning to the episode's best map (epoch {e}: {n} goals novel, RMSE over G {:.2} mm)", r * 1e3),
                    None => Ok(()),
                }
            }
            SwitchedBack { epoch, train_rmse_m, baseline_rmse_m, joined } => write!(f, "epoch {epoch}: switched back to intrinsic: G_train RMSE {:.2} mm > intrinsic level {:.2} mm; goals {joined:?} joined G_train", train_rmse_m * 1e3, baseline_rmse_m * 1e3),
            ExtrinsicResumed { epoch, novel, auxiliary, train_rmse_m, plateau } => write!(f, "epoch {epoch}: G_train {} ({:.2} mm), goals {novel:?} still novel: extrinsic phase resumed (auxiliary {auxiliary:?})", if *plateau { "recovery stopped improving" } else { "recovered" }, train_rmse_m * 1e3),
            RecoveryCompleted { epoch, epochs } => write!(f, "epoch {epoch}: no goal is novel any more; episode over after {epochs} epochs"),
        }
    }
}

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

/// What the learner must do after [`Strategy::judge_demo`].
#[derive(Debug, Clone, PartialEq)]
pub enum DemoAction {
    Nothing,
    /// Add this position to G (it gets the returned index).
    AddGoal,
}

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
    fn novel_now(&self, e_thr: f64) -> Vec<(usize, f64)> {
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

    fn rebuild_pmf(&mut self, positions: &[Vec<f64>]) {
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

#[cfg(test)]
mod tests;
