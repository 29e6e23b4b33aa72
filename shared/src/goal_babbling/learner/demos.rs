//! The demonstration step inside Algorithm 1 (Algorithm 2, §4.2): the
//! learner holds chapter 4's strategy and hands it what the loop sees.

use super::{BabbleError, GoalBabbling};
use crate::demos::strategy::{DemoAction, DemoVerdict, Strategy, StrategyEvent};

impl GoalBabbling {
    /// The exploration strategy (intrinsic / extrinsic, §4.1).
    pub fn strategy(&self) -> &Strategy {
        &self.strategy
    }

    /// Replaces the extrinsic-scheme parameters (e.g. to switch the scheme
    /// off). Only between episodes: the strategy must be intrinsic.
    pub fn set_extrinsic(
        &mut self,
        p: crate::demos::strategy::ExtrinsicParams,
    ) -> Result<(), BabbleError> {
        let probs = p.problems();
        if !probs.is_empty() {
            return Err(BabbleError::Params(probs));
        }
        if *self.strategy.mode() != crate::demos::strategy::Mode::Intrinsic {
            return Err(BabbleError::Setup(format!(
                "the strategy is {}; change the extrinsic parameters between episodes",
                self.strategy.mode().name()
            )));
        }
        self.params.extrinsic = p.clone();
        self.strategy.set_params(p);
        Ok(())
    }

    /// Strategy transitions since the last call, oldest first.
    pub fn take_events(&mut self) -> Vec<StrategyEvent> {
        self.strategy.take_events()
    }

    pub fn judge_demo(&mut self, goal: &[f64], error_m: f64) -> Result<DemoVerdict, BabbleError> {
        self.check_room()?;
        crate::demos::strategy::check_demo(goal, self.llm.input_dim(), None)
            .map_err(BabbleError::Setup)?;
        if !(error_m >= 0.0 && error_m.is_finite()) {
            return Err(BabbleError::Setup(format!(
                "demo try error {error_m}: must be a finite distance >= 0 m"
            )));
        }
        let (verdict, action) = self.strategy.judge_demo(&self.goals, goal, error_m);
        if let DemoVerdict::Novel { goal: gi, .. } = verdict {
            let added = action == DemoAction::AddGoal;
            if added {
                self.goals.push(goal.to_vec());
                self.errors.add_goal();
            }
            self.errors.record(gi, error_m);
            self.strategy
                .after_novel_demo(&self.goals, gi, added, error_m, self.epoch);
        }
        Ok(verdict)
    }
}
