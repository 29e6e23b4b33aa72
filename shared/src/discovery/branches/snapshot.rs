//! Return to the best snapshot when a branch's error blows up, damping the
//! goal that dragged its map.

use super::{BranchEvent, BranchingGb};
use crate::goal_babbling::learner::BabbleError;
use crate::support::rng::Rng;

impl BranchingGb {
    /// Compares the branch with its snapshot on the goals it owns now: it
    /// returns to the snapshot if its error blew up, or takes a new one if
    /// it is at least as good.
    pub(super) fn snapshot_or_roll_back(&mut self, a: usize) -> Result<(), BabbleError> {
        let now = self.owned_rmse(a, &self.branches[a].err);
        let then = match self.branches[a].snapshot.as_ref() {
            Some(s) => self.owned_rmse(a, &s.1),
            None => f64::INFINITY,
        };
        let b = &mut self.branches[a];
        if now > self.bp.blowup_factor * then && now > self.bp.reach_m {
            let (gb, err) = (**b.snapshot.as_ref().expect("a finite RMSE has a snapshot")).clone();
            // The net keeps what the branch taught it since the snapshot.
            b.gb = gb;
            b.err = err;
            b.reseeds += 1;
            b.gb.reseed(Rng::derive(self.seed, &[0x5EED, a as u64, b.reseeds]).next_u64());
            self.events.push(BranchEvent::RolledBack {
                branch: a,
                epoch: self.epoch,
                rmse_m: now,
                snapshot_rmse_m: then,
            });
            let home = b.gb.home_goal();
            let culprit = (0..b.trials.len())
                .filter(|&i| i != home && b.trials[i] > 0 && !b.damped[i])
                .max_by_key(|&i| b.trials[i]);
            if let Some(i) = culprit {
                b.damped[i] = true;
                self.events.push(BranchEvent::Damped {
                    branch: a,
                    goal: i,
                    epoch: self.epoch,
                    error_m: b.err[i],
                });
            }
            b.trials.fill(0);
        } else if now <= then {
            b.snapshot = Some(Box::new((b.gb.clone(), b.err.clone())));
            b.trials.fill(0);
        }
        Ok(())
    }
}
