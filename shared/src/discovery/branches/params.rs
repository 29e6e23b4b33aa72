//! Parameters of branch discovery and their rule for an arm nobody tuned for.

use serde::{Deserialize, Serialize};

/// Parameters of branch discovery. Units: metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchParams {
    /// A goal counts as reached when its best error is below this (m).
    pub reach_m: f64,
    /// Most branches, the first included (≥ 1; 1 turns discovery off).
    pub max_branches: usize,
    /// Epochs of a branch's practice without a new best error on a goal it
    /// owns and has not reached before that goal counts as stalled (twice
    /// as many: damped, taken out of the branch's selection); epochs
    /// without a frontier growing before a branch is opened toward the
    /// goals outside; and the least epochs between two openings.
    pub patience_epochs: u32,
    /// A branch returns to its best snapshot when the RMSE on its goals
    /// exceeds this many times the snapshot's (and `reach_m`).
    pub blowup_factor: f64,
    /// Cell side of the posture memory (m).
    pub memory_cell_m: f64,
    /// Most cells in the posture memory.
    pub memory_cells: usize,
}

impl BranchParams {
    /// The rule for an arm nobody tuned for, from the LLM radius r (m),
    /// which the scenario generator sets to 0.1 R of the arm's reach R: a
    /// goal is reached below 0.1 r (1 % of R), the posture memory has cells
    /// of r / 2, up to 16 branches, 10 epochs of patience, and a branch
    /// returns to its snapshot when its error triples.
    pub fn for_radius(radius_m: f64) -> Self {
        BranchParams {
            reach_m: crate::goal_babbling::learner::REACH_SHARE_OF_RADIUS * radius_m,
            max_branches: 16,
            patience_epochs: 10,
            blowup_factor: crate::goal_babbling::learner::BLOWUP_FACTOR,
            memory_cell_m: 0.5 * radius_m,
            memory_cells: 20_000,
        }
    }

    /// Every violated constraint, as "key = value: reason".
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        let pos = |v: f64| v > 0.0 && v.is_finite();
        if !pos(self.reach_m) {
            p.push(format!(
                "branches.reach_m = {}: must be a finite number > 0 metres",
                self.reach_m
            ));
        }
        if self.max_branches == 0 {
            p.push("branches.max_branches = 0: must be >= 1".into());
        }
        if self.patience_epochs == 0 {
            p.push("branches.patience_epochs = 0: must be >= 1".into());
        }
        if !(self.blowup_factor > 1.0 && self.blowup_factor.is_finite()) {
            p.push(format!(
                "branches.blowup_factor = {}: must be a finite number > 1",
                self.blowup_factor
            ));
        }
        if !pos(self.memory_cell_m) {
            p.push(format!(
                "branches.memory_cell_m = {}: must be a finite number > 0 metres",
                self.memory_cell_m
            ));
        }
        if self.memory_cells == 0 {
            p.push("branches.memory_cells = 0: must be >= 1".into());
        }
        p
    }
}
