//! The goal set G of a learner: goals added, masked and removed while it
//! learns, each with its interest and OEMR history kept in step.

use super::{BabbleError, GoalBabbling, MAX_GOALS};
use crate::support::stats::distance as dist;

impl GoalBabbling {
    /// Adds a training goal (metres); returns its index.
    pub fn add_goal(&mut self, x: &[f64]) -> Result<usize, BabbleError> {
        self.check_room()?;
        if x.len() != self.llm.input_dim() || x.iter().any(|v| !v.is_finite()) {
            return Err(BabbleError::Setup(format!(
                "goal {x:?}: expected {} finite coordinates",
                self.llm.input_dim()
            )));
        }
        if let Some(i) = self.goals.iter().position(|g| dist(g, x) < 1e-9) {
            return Ok(i);
        }
        self.goals.push(x.to_vec());
        if let Some(m) = self.goal_mask.as_mut() {
            m.push(true);
        }
        self.errors.add_goal();
        self.guard_goals_changed(None);
        self.measured.resize(self.goals.len(), super::NEVER);
        self.strategy.add_goal(true, false, f64::NAN);
        Ok(self.goals.len() - 1)
    }

    /// Restricts goal selection to the goals with a true entry (one per
    /// goal; x_home is allowed whatever its entry says), or lifts the
    /// restriction with `None`.
    pub fn set_goal_mask(&mut self, mask: Option<Vec<bool>>) -> Result<(), BabbleError> {
        if let Some(m) = &mask {
            if m.len() != self.goals.len() {
                return Err(BabbleError::Setup(format!(
                    "goal mask of {} entries for {} goals",
                    m.len(),
                    self.goals.len()
                )));
            }
        }
        self.goal_mask = mask.map(|mut m| {
            m[self.home_goal] = true;
            m
        });
        Ok(())
    }

    /// The goal mask (see [`set_goal_mask`](Self::set_goal_mask)).
    pub fn goal_mask(&self) -> Option<&[bool]> {
        self.goal_mask.as_deref()
    }

    /// §4.2: judges a demonstrated goal (metres) after its noise-free try
    /// reached it with error `error_m`. A novel goal joins G (as G_new, or
    /// G_train when the extrinsic scheme is off) and may start the extrinsic
    /// phase; a known one changes nothing. Check workspace bounds first
    /// ([`crate::demos::strategy::check_demo`]).
    /// Refuses to grow G beyond [`MAX_GOALS`] (every goal costs a
    /// validation try on the robot at each epoch end).
    pub(super) fn check_room(&self) -> Result<(), BabbleError> {
        if self.goals.len() >= MAX_GOALS {
            return Err(BabbleError::Setup(format!(
                "the goal set is full ({MAX_GOALS} goals, each one tried on the robot at every epoch end); remove goals before adding more"
            )));
        }
        Ok(())
    }

    /// Removes training goal `i`. x_home and the goal of the path under way
    /// (or awaiting its evaluation) cannot be removed.
    pub fn remove_goal(&mut self, i: usize) -> Result<(), BabbleError> {
        if i >= self.goals.len() {
            return Err(BabbleError::Setup(format!(
                "no goal {i}: there are {} goals",
                self.goals.len()
            )));
        }
        if i == self.home_goal {
            return Err(BabbleError::Setup(format!(
                "goal {i} is x_home, which interest-driven GB needs"
            )));
        }
        let busy = (self.path_step < self.path_len && self.path_goal == i)
            || self.evaluate_goal == Some(i)
            || self.current_goal == Some(i);
        if busy {
            return Err(BabbleError::Setup(format!(
                "goal {i} is being practised right now; try again in a moment"
            )));
        }
        self.goals.remove(i);
        if let Some(m) = self.goal_mask.as_mut() {
            m.remove(i);
        }
        self.errors.remove_goal(i);
        self.guard_goals_changed(Some(i));
        if i < self.measured.len() {
            self.measured.remove(i);
        }
        self.strategy.remove_goal(i, &self.goals);
        let fix = |g: &mut usize| {
            if *g > i {
                *g -= 1
            }
        };
        fix(&mut self.home_goal);
        fix(&mut self.path_goal);
        if let Some(g) = self.current_goal.as_mut() {
            fix(g);
        }
        if let Some(g) = self.evaluate_goal.as_mut() {
            fix(g);
        }
        Ok(())
    }
}
