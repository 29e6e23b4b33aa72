//! The reach report: every goal with its best error and the branch that
//! reaches it best.

use super::BranchingGb;
use serde::{Deserialize, Serialize};

/// The reach report in one line: how many goals are not reached below
/// `reach_m`, the worst first with their best errors.
pub fn reach_summary(report: &[GoalReach], reach_m: f64) -> String {
    let mut un: Vec<&GoalReach> = report.iter().filter(|r| !r.reached).collect();
    if un.is_empty() {
        return format!(
            "all {} goals reached below {:.1} mm",
            report.len(),
            reach_m * 1e3
        );
    }
    un.sort_by(|a, b| b.best_error_m.total_cmp(&a.best_error_m));
    let worst: Vec<String> = un
        .iter()
        .take(6)
        .map(|r| format!("#{} {:.0} mm", r.goal, r.best_error_m * 1e3))
        .collect();
    format!(
        "{} of {} goals not reached below {:.1} mm: {}{}",
        un.len(),
        report.len(),
        reach_m * 1e3,
        worst.join(", "),
        if un.len() > worst.len() { ", …" } else { "" }
    )
}

/// One goal's line in the reach report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GoalReach {
    pub goal: usize,
    pub position: Vec<f64>,
    /// Smallest latest validation error over the branches (m).
    pub best_error_m: f64,
    /// The branch that reaches it best.
    pub branch: usize,
    pub reached: bool,
}

impl BranchingGb {
    /// Best latest error per goal of G over the branches (m).
    pub fn best_errors(&self) -> Vec<f64> {
        (0..self.goals.len())
            .map(|i| self.branches[self.owner[i]].err[i])
            .collect()
    }

    /// Every goal of G with its best error and branch.
    pub fn reach_report(&self) -> Vec<GoalReach> {
        self.best_errors()
            .into_iter()
            .enumerate()
            .map(|(i, e)| GoalReach {
                goal: i,
                position: self.goals[i].clone(),
                best_error_m: e,
                branch: self.owner[i],
                reached: e <= self.bp.reach_m,
            })
            .collect()
    }
}
