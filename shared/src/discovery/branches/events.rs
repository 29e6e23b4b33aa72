//! What branch discovery did, with its reason (opened, damped, rolled back).

use crate::support::brief::{mm, pos};
use serde::{Deserialize, Serialize};

/// What branch discovery did, with its reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum BranchEvent {
    /// A branch was opened at an observed posture near an unreached goal.
    Opened {
        branch: usize,
        epoch: u64,
        /// The unreached goal it was opened for, and its best error then (m).
        goal: usize,
        error_m: f64,
        /// Observed position of the new home posture and its distance to the goal (m).
        x_home: Vec<f64>,
        distance_m: f64,
    },
    /// A goal was taken out of a branch's selection: the branch kept
    /// failing it, or practised it most before its error blew up.
    Damped {
        branch: usize,
        goal: usize,
        epoch: u64,
        error_m: f64,
    },
    /// A branch returned to its best snapshot after its error blew up.
    RolledBack {
        branch: usize,
        epoch: u64,
        rmse_m: f64,
        snapshot_rmse_m: f64,
    },
}

impl std::fmt::Display for BranchEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BranchEvent::Opened { branch, epoch, goal, error_m, x_home, distance_m } => write!(
                f,
                "epoch {epoch}: branch {branch} opened for goal {goal} (best error {:.1} mm) at an observed posture {:.1} mm from it, x_home {x_home:.3?} m",
                error_m * 1e3,
                distance_m * 1e3
            ),
            BranchEvent::Damped { branch, goal, epoch, error_m } => write!(
                f,
                "epoch {epoch}: branch {branch} keeps failing goal {goal} ({:.1} mm): damped, out of its selection",
                error_m * 1e3
            ),
            BranchEvent::RolledBack { branch, epoch, rmse_m, snapshot_rmse_m } => write!(
                f,
                "epoch {epoch}: branch {branch}'s error blew up ({:.1} mm against {:.1} mm): back to its best snapshot",
                rmse_m * 1e3,
                snapshot_rmse_m * 1e3
            ),
        }
    }
}

impl BranchEvent {
    /// The event in at most [`crate::support::brief::BRIEF_LEN`] bytes, for
    /// the daemon's status; `Display` has it in full, for the log.
    pub fn brief(&self) -> String {
        match self {
            BranchEvent::Opened {
                branch,
                epoch,
                goal,
                error_m,
                x_home,
                ..
            } => format!(
                "epoch {epoch}: branch {branch} opened for goal {goal} ({}) at {}",
                mm(*error_m),
                pos(x_home)
            ),
            BranchEvent::Damped {
                branch,
                goal,
                epoch,
                error_m,
            } => format!(
                "epoch {epoch}: branch {branch} damped goal {goal} ({})",
                mm(*error_m)
            ),
            BranchEvent::RolledBack {
                branch,
                epoch,
                rmse_m,
                snapshot_rmse_m,
            } => format!(
                "epoch {epoch}: branch {branch} back to its snapshot ({} against {})",
                mm(*rmse_m),
                mm(*snapshot_rmse_m)
            ),
        }
    }
}
