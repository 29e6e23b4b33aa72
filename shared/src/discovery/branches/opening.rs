//! Where the branches reach: the frontier of each branch, how it grows, and
//! the rule that opens a new branch at an observed posture near a goal that
//! no branch reaches.

use super::{Branch, BranchEvent, BranchingGb, DiscoveryError};
use crate::goal_babbling::learner::GoalBabbling;
use crate::support::stats::distance as dist;

/// A branch to open: (goal, its best error, x_home, q_home, distance of
/// x_home to the goal). Metres, radians.
pub(super) type Opening = (usize, f64, Vec<f64>, Vec<f64>, f64);

/// How far (goal spacings) the frontier of a branch opened toward a goal
/// reaches along the way to it.
pub(super) const WAY_SPACINGS: f64 = 3.0;

/// The goal spacing (m): the median over the goals of the distance to the
/// nearest other goal; the grid's spacing for goals on a grid. The median,
/// not the largest: one goal far from the others (beyond what the arm
/// reaches, say) would make the frontier of every branch everything.
/// 0 for fewer than two goals.
pub fn goal_spacing(goals: &[&[f64]]) -> f64 {
    let mut nn = crate::demos::extrinsic::nearest_neighbour_distances(goals);
    if nn.is_empty() {
        return 0.0;
    }
    nn.sort_by(f64::total_cmp);
    nn[nn.len() / 2]
}

/// Distance (m) from point `p` to the segment from `a` to `b`.
pub(super) fn segment_distance(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let (mut ab2, mut t) = (0.0, 0.0);
    for ((pi, ai), bi) in p.iter().zip(a).zip(b) {
        ab2 += (bi - ai) * (bi - ai);
        t += (pi - ai) * (bi - ai);
    }
    let t = if ab2 > 0.0 {
        (t / ab2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.iter()
        .zip(a)
        .zip(b)
        .map(|((pi, ai), bi)| {
            let d = pi - (ai + t * (bi - ai));
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

impl BranchingGb {
    /// Adds a branch at `q_home`, observed at `x_home`. Its frontier holds
    /// the goals within 1.5 spacings of x_home and, for a branch opened
    /// toward goal `toward`, of the way from x_home to that goal: the goals
    /// it is opened for are its own to practise from the start, while the
    /// goals near x_home are mostly reached better by the branch that
    /// observed the posture.
    pub(super) fn push(
        &mut self,
        gb: GoalBabbling,
        q_home: &[f64],
        x_home: &[f64],
        toward: Option<usize>,
    ) {
        let g = self.goals.len();
        // Before its first validation a branch answers q_home everywhere: its
        // error on a goal is the goal's distance to x_home.
        let err: Vec<f64> = self.goals.iter().map(|x| dist(x, x_home)).collect();
        let nearest = (0..g)
            .min_by(|&i, &j| err[i].total_cmp(&err[j]))
            .expect("G holds x_home at least");
        let tube = 1.5 * self.spacing;
        // The way toward the goal, up to WAY_SPACINGS spacings from x_home:
        // a goal far beyond what the arm reaches stays out of reach.
        let way_end: Option<Vec<f64>> = toward.map(|t| {
            let d = dist(&self.goals[t], x_home);
            let f = (WAY_SPACINGS * self.spacing / d.max(f64::MIN_POSITIVE)).min(1.0);
            x_home
                .iter()
                .zip(&self.goals[t])
                .map(|(a, b)| a + f * (b - a))
                .collect()
        });
        let enabled: Vec<bool> = (0..g)
            .map(|i| {
                i == nearest
                    || err[i] <= tube
                    || way_end
                        .as_ref()
                        .is_some_and(|e| segment_distance(&self.goals[i], x_home, e) <= tube)
            })
            .collect();
        self.branches.push(Branch {
            enabled,
            gb,
            q_home: q_home.to_vec(),
            x_home: x_home.to_vec(),
            best: err.clone(),
            err,
            stall: vec![0; g],
            damped: vec![false; g],
            snapshot: None,
            reseeds: 0,
            trials: vec![0; g],
        });
    }

    /// Goals near a goal that branch `a` reaches within a quarter spacing
    /// join its frontier.
    pub(super) fn grow_frontier(&mut self, a: usize) {
        let grow = 0.25 * self.spacing;
        let b = &mut self.branches[a];
        let mut grew = false;
        for h in 0..self.goals.len() {
            if b.err[h] <= grow {
                for &j in &self.near[h] {
                    grew |= !b.enabled[j];
                    b.enabled[j] = true;
                }
            }
        }
        if grew {
            self.last_growth = self.epoch;
        }
    }

    /// Opens a branch at a posture the arm observed near a goal it does not
    /// reach: when no frontier has grown for `patience_epochs`, toward the
    /// goal outside every frontier that the arm came nearest to; otherwise
    /// toward the worst goal its owner has stalled on. The posture is the
    /// one with the most room to its joint limits near there.
    pub(super) fn maybe_open(&mut self) -> Result<(), DiscoveryError> {
        let reach = self.bp.reach_m;
        let patience = u64::from(self.bp.patience_epochs);
        let far_from_homes = |x: &[f64]| {
            self.branches
                .iter()
                .all(|b| dist(&b.x_home, x) > 0.5 * self.spacing)
        };
        // (goal, its best error, x_home, q_home, distance to the goal)
        let mut pick: Option<Opening> = None;
        if self.epoch >= self.last_growth + patience {
            for i in self.outside() {
                if let Some((x, q, d)) = self.memory.toward(&self.goals[i]) {
                    if far_from_homes(&x) && pick.as_ref().is_none_or(|p| d < p.4) {
                        let e = self.branches[self.owner[i]].err[i];
                        pick = Some((i, e, x, q, d));
                    }
                }
            }
        }
        if pick.is_none() {
            let worst = (0..self.goals.len())
                .filter(|&i| {
                    let o = &self.branches[self.owner[i]];
                    o.enabled[i] && o.err[i] > reach && o.stall[i] >= self.bp.patience_epochs
                })
                .map(|i| (i, self.branches[self.owner[i]].err[i]))
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, e)) = worst {
                if let Some((x, q, d)) = self.memory.toward(&self.goals[i]) {
                    if d < e && far_from_homes(&x) {
                        pick = Some((i, e, x, q, d));
                    }
                }
            }
        }
        let Some((goal, error_m, x_home, q_home, distance_m)) = pick else {
            return Ok(());
        };
        let k = self.branches.len();
        let (gb, _) = GoalBabbling::new(
            self.params.clone(),
            self.limits.clone(),
            &q_home,
            &x_home,
            self.goals.clone(),
            crate::support::seeds::branch(self.seed, k),
        )?;
        self.push(gb, &q_home, &x_home, Some(goal));
        if let Some(net) = self.net.as_deref_mut() {
            net.add_unit(&x_home, &q_home)?;
            self.branches[k].gb.set_sample_log(true);
        }
        self.last_open = self.epoch;
        self.last_growth = self.epoch;
        self.events.push(BranchEvent::Opened {
            branch: k,
            epoch: self.epoch,
            goal,
            error_m,
            x_home,
            distance_m,
        });
        self.assign_owners();
        Ok(())
    }
}
