//! The reach report: every goal with its best error and the branch that
//! reaches it best.

use super::BranchingGb;
use serde::{Deserialize, Serialize};

/// The reach report in one line of at most `max_len` bytes (60 or more leave
/// room for the count): how many goals are not reached below `reach_m`, then
/// the worst of them with their best errors, as many as fit (at most six),
/// "…" when some are left out. Errors
/// of any size keep the line bounded: beyond 10⁶ mm they print as "> 1e6 mm".
pub fn reach_summary(report: &[GoalReach], reach_m: f64, max_len: usize) -> String {
    let mm = |m: f64| {
        let v = m * 1e3;
        if v.is_finite() && v < 1e6 {
            format!("{v:.0} mm")
        } else {
            "> 1e6 mm".to_string()
        }
    };
    let bound = if reach_m * 1e3 < 1e6 {
        format!("{:.1} mm", reach_m * 1e3)
    } else {
        mm(reach_m)
    };
    let mut un: Vec<&GoalReach> = report.iter().filter(|r| !r.reached).collect();
    if un.is_empty() {
        return format!("all {} goals reached below {bound}", report.len());
    }
    un.sort_by(|a, b| b.best_error_m.total_cmp(&a.best_error_m));
    let mut line = format!(
        "{} of {} goals not reached below {bound}:",
        un.len(),
        report.len()
    );
    const MORE: &str = ", …";
    for (k, r) in un.iter().take(6).enumerate() {
        let item = format!(
            "{} #{} {}",
            if k == 0 { "" } else { "," },
            r.goal,
            mm(r.best_error_m)
        );
        let rest = if k + 1 < un.len() { MORE.len() } else { 0 };
        if line.len() + item.len() + rest > max_len {
            line.push_str(if k == 0 { " …" } else { MORE });
            return line;
        }
        line.push_str(&item);
    }
    if un.len() > 6 {
        line.push_str(MORE);
    }
    line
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
