//! A safeguard against a lost run for one map: when the error over the
//! goals blows up, the map returns to its best snapshot and the goal
//! practised most since that snapshot (the one that dragged the map) is
//! taken out of the selection. Branch discovery applies the same rule to
//! each branch (`discovery::branches::snapshot`); this one protects a
//! learner without branches (a scenario without `[discovery]`, lean
//! protocol). Off unless [`GoalBabbling::guard`] turns it on.

use super::GoalBabbling;
use crate::goal_babbling::interest::GoalErrors;
use crate::goal_babbling::llm::Llm;
use crate::support::rng::Rng;
use crate::support::stats::rmse;
use serde::{Deserialize, Serialize};

/// A goal counts as reached below this share of the map's radius r; the
/// guard returns to its snapshot only above it (branch discovery's
/// `reach_m` rule too).
pub const REACH_SHARE_OF_RADIUS: f64 = 0.1;
/// The guard returns to its snapshot beyond this ratio of RMSEs (branch
/// discovery's `blowup_factor` rule too).
pub const BLOWUP_FACTOR: f64 = 3.0;

/// The guard's state: its settings, the snapshot and what happened since.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Guard {
    /// Return to the snapshot only above this RMSE (m).
    reach_m: f64,
    /// … and above this ratio to the snapshot's RMSE.
    blowup_factor: f64,
    /// The map and goal errors of the best epoch end so far, and their
    /// RMSE over the goals not damped (m).
    snapshot: Option<Box<(Llm, GoalErrors, f64)>>,
    /// Paths toward each goal since the snapshot.
    trials: Vec<u32>,
    /// Returns to the snapshot, and goals damped.
    rollbacks: u32,
    damped: u32,
}

impl GoalBabbling {
    /// Turns the guard on: at each epoch end the RMSE of the goals' latest
    /// errors (the goals not damped) is compared with the best snapshot's;
    /// above `blowup_factor` × it and above `reach_m` (m), the map and the
    /// goal errors return to the snapshot, the random stream is reseeded
    /// and the goal practised most since is damped; at or below it, the
    /// snapshot is taken anew. Branch discovery's values:
    /// `BranchParams::for_radius(r)` (0.1 r, 3).
    pub fn guard(&mut self, reach_m: f64, blowup_factor: f64) {
        self.guard = Some(Box::new(Guard {
            reach_m,
            blowup_factor,
            snapshot: None,
            trials: vec![0; self.goals.len()],
            rollbacks: 0,
            damped: 0,
        }));
    }

    /// Turns the guard on, with [`REACH_SHARE_OF_RADIUS`] · r and
    /// [`BLOWUP_FACTOR`], when the learner is on the lean protocol (its
    /// validations of the stalest goals only); on the thesis protocol it
    /// stays off, and the thesis's numbers stay as they were.
    pub fn guard_if_lean(&mut self) {
        if matches!(
            self.params.validation,
            crate::goal_babbling::validation::Validation::Stale { .. }
        ) {
            self.guard(REACH_SHARE_OF_RADIUS * self.params.radius, BLOWUP_FACTOR);
        }
    }

    /// (returns to the snapshot, goals damped) by the guard; (0, 0)
    /// without one.
    pub fn guard_counts(&self) -> (u32, u32) {
        self.guard
            .as_ref()
            .map_or((0, 0), |g| (g.rollbacks, g.damped))
    }

    /// Keeps the guard in step with the goal set: a goal added (`None`,
    /// the last one) or goal `removed`.
    pub(super) fn guard_goals_changed(&mut self, removed: Option<usize>) {
        let Some(gd) = self.guard.as_mut() else {
            return;
        };
        match removed {
            None => gd.trials.push(0),
            Some(i) if i < gd.trials.len() => {
                gd.trials.remove(i);
            }
            Some(_) => {}
        }
        if let Some(s) = gd.snapshot.as_mut() {
            match removed {
                None => s.1.add_goal(),
                Some(i) => s.1.remove_goal(i),
            }
        }
    }

    /// Counts a path toward goal `g` (the guard's culprit is the goal
    /// practised most since the snapshot).
    pub(super) fn guard_trial(&mut self, g: usize) {
        if let Some(t) = self.guard.as_mut().and_then(|gd| gd.trials.get_mut(g)) {
            *t += 1;
        }
    }

    /// The guard's step at an epoch end, over `errors` (m): the latest
    /// error per goal.
    pub(super) fn guard_epoch_end(&mut self, errors: &[f64]) {
        let Some(mut gd) = self.guard.take() else {
            return;
        };
        let mask = self.goal_mask.clone();
        let allowed = |i: usize| {
            mask.as_ref()
                .is_none_or(|m| m.get(i).copied().unwrap_or(true))
        };
        let kept: Vec<f64> = (0..errors.len())
            .filter(|&i| allowed(i))
            .map(|i| errors[i])
            .collect();
        let now = rmse(&kept);
        let then = gd.snapshot.as_ref().map_or(f64::INFINITY, |s| s.2);
        if now > gd.blowup_factor * then && now > gd.reach_m {
            let (llm, errs, _) = &**gd.snapshot.as_ref().expect("a finite RMSE has a snapshot");
            self.llm.clone_from(llm);
            self.errors.clone_from(errs);
            gd.rollbacks += 1;
            let seed = Rng::derive(self.rng.next_u64(), &[0x5EED, gd.rollbacks as u64]).next_u64();
            self.reseed(seed);
            let home = self.home_goal;
            let culprit = (0..gd.trials.len())
                .filter(|&i| i != home && gd.trials[i] > 0 && allowed(i))
                .max_by_key(|&i| gd.trials[i]);
            if let Some(i) = culprit {
                let m = self
                    .goal_mask
                    .get_or_insert_with(|| vec![true; errors.len()]);
                m.resize(errors.len(), true);
                m[i] = false;
                gd.damped += 1;
            }
            gd.trials.fill(0);
        } else if now <= then {
            match &mut gd.snapshot {
                Some(s) => {
                    s.0.clone_from(&self.llm);
                    s.1.clone_from(&self.errors);
                    s.2 = now;
                }
                None => gd.snapshot = Some(Box::new((self.llm.clone(), self.errors.clone(), now))),
            }
            gd.trials.fill(0);
        }
        self.guard = Some(gd);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goal_babbling::validation::Validation;

    use crate::goal_babbling::learner::tests::{fk, setup};
    use crate::goal_babbling::selection::Signal;

    /// The learner tests' two-link arm and goals, on `validation`.
    fn learner(validation: Validation) -> GoalBabbling {
        let mut gb = setup(Signal::Interest, false);
        gb.params.validation = validation;
        gb
    }

    /// One epoch of samples, then its end with the map's true errors, or
    /// with `errors` when given.
    fn epoch(gb: &mut GoalBabbling, errors: Option<f64>) {
        loop {
            let x = fk(gb.next_command());
            if gb.observe(&x).unwrap().epoch_done {
                break;
            }
        }
        let e: Vec<f64> = gb
            .goals()
            .iter()
            .map(|g| {
                errors.unwrap_or_else(|| {
                    crate::support::stats::distance(&fk(&gb.estimate(g).unwrap()), g)
                })
            })
            .collect();
        gb.end_epoch(&e).unwrap();
    }

    const LEAN: Validation = Validation::Stale {
        share: 0.1,
        stale_epochs: 10,
    };

    /// An error that blows up beyond 3 × the best epoch's returns the map
    /// and the goal errors to that epoch's, and damps the goal practised
    /// most since (never x_home); an error within it changes nothing.
    #[test]
    fn a_blow_up_returns_to_the_best_map_and_damps_the_goal_practised_most() {
        let mut gb = learner(LEAN);
        gb.guard_if_lean();
        for _ in 0..5 {
            epoch(&mut gb, None);
        }
        let best = gb.guard.as_ref().unwrap().snapshot.as_ref().unwrap().2;
        assert!(best.is_finite() && best > 0.0);
        let (map, errs) = {
            let s = gb.guard.as_ref().unwrap().snapshot.as_ref().unwrap();
            (s.0.clone(), s.1.clone())
        };
        // Within 3 x: the snapshot stays, nothing is damped.
        epoch(&mut gb, Some(2.5 * best));
        assert_eq!(gb.guard_counts(), (0, 0));
        // The samples of the next epoch, then its end with 4 x the error.
        loop {
            let x = fk(gb.next_command());
            if gb.observe(&x).unwrap().epoch_done {
                break;
            }
        }
        let trials = gb.guard.as_ref().unwrap().trials.clone();
        let most = (0..trials.len())
            .filter(|&i| i != gb.home_goal())
            .max_by_key(|&i| trials[i])
            .unwrap();
        assert!(trials[most] > 0);
        let blown = vec![4.0 * best.max(0.01); gb.goals().len()];
        gb.end_epoch(&blown).unwrap();
        assert_eq!(gb.guard_counts(), (1, 1));
        assert!(*gb.llm() == map, "the map is the snapshot's");
        assert!(*gb.errors() == errs, "the goal errors are the snapshot's");
        let mask = gb.goal_mask().unwrap();
        let damped: Vec<usize> = (0..mask.len()).filter(|&i| !mask[i]).collect();
        assert_eq!(damped.len(), 1);
        assert_eq!(trials[damped[0]], trials[most], "the goal practised most");
        assert!(mask[gb.home_goal()]);
        assert!(gb.guard.as_ref().unwrap().trials.iter().all(|&t| t == 0));
        // Learning goes on, and a goal added later is selectable.
        let g = gb.add_goal(&[0.55, 0.5]).unwrap();
        assert!(gb.goal_mask().unwrap()[g]);
        epoch(&mut gb, None);
    }

    /// On the thesis protocol the guard stays off: the thesis's runs are
    /// what they were.
    #[test]
    fn the_thesis_protocol_has_no_guard() {
        let mut gb = learner(Validation::Every);
        gb.guard_if_lean();
        assert!(gb.guard.is_none());
        for _ in 0..3 {
            epoch(&mut gb, None);
        }
        epoch(&mut gb, Some(100.0));
        assert_eq!(gb.guard_counts(), (0, 0));
        assert!(gb.goal_mask().is_none());
    }
}
