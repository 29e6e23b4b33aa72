//! The strategy's modes and what it tells the learner: episodes, demo
//! verdicts and actions, and the typed events with their reasons.

use crate::support::brief::{list, mm, pos};
use serde::{Deserialize, Serialize};
use std::fmt;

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

/// What the learner must do after [`Strategy::judge_demo`](super::Strategy::judge_demo).
#[derive(Debug, Clone, PartialEq)]
pub enum DemoAction {
    Nothing,
    /// Add this position to G (it gets the returned index).
    AddGoal,
}

impl StrategyEvent {
    /// The event in at most [`crate::support::brief::BRIEF_LEN`] bytes, for
    /// the daemon's status: positions to 0.1 mm, goal lists as their first
    /// three and a count, the phrase of each transition as in `Display`,
    /// which has it in full, for the log.
    pub fn brief(&self) -> String {
        use StrategyEvent::*;
        match self {
            DemoKnown {
                goal,
                error_m,
                e_thr_m,
            } => {
                format!(
                    "demo {} known: {} <= E_thr {}",
                    pos(goal),
                    mm(*error_m),
                    mm(*e_thr_m)
                )
            }
            DemoNovel {
                goal,
                index,
                error_m,
                e_thr_m,
                joined,
                ..
            } => format!(
                "demo {} novel: {} > E_thr {}; goal {index}{}",
                pos(goal),
                mm(*error_m),
                mm(*e_thr_m),
                if *joined { " joined G_train" } else { "" }
            ),
            DemoMerged { goal, into } => format!("demo {} merged into goal {into}", pos(goal)),
            DemoNoStatistics { goal } => {
                format!("demo {} not judged: no validation errors yet", pos(goal))
            }
            ExtrinsicEntered {
                epoch,
                e_thr_m,
                novel,
                auxiliary,
            } => format!(
                "epoch {epoch}: extrinsic phase entered for goals {} (E_thr {}), {} auxiliary",
                list(novel),
                mm(*e_thr_m),
                auxiliary.len()
            ),
            ExtrinsicCompleted {
                epoch,
                epochs,
                joined,
            } => format!(
                "epoch {epoch}: extrinsic phase done ({epochs} epochs), goals {} joined",
                list(joined)
            ),
            ExtrinsicAbandoned {
                epoch, still_novel, ..
            } => format!(
                "epoch {epoch}: extrinsic episode stopped at max_epochs, goals {} still novel",
                list(still_novel)
            ),
            SwitchedBack {
                epoch,
                train_rmse_m,
                baseline_rmse_m,
                joined,
            } => format!(
                "epoch {epoch}: switched back to intrinsic ({} > {}), goals {} joined",
                mm(*train_rmse_m),
                mm(*baseline_rmse_m),
                list(joined)
            ),
            ExtrinsicResumed {
                epoch,
                novel,
                train_rmse_m,
                plateau,
                ..
            } => format!(
                "epoch {epoch}: G_train {} ({}), goals {} novel: extrinsic phase resumed",
                if *plateau { "plateau" } else { "recovered" },
                mm(*train_rmse_m),
                list(novel)
            ),
            RecoveryCompleted { epoch, epochs } => {
                format!("epoch {epoch}: nothing novel any more; episode over after {epochs} epochs")
            }
        }
    }
}
