//! Branches found, not given: interest-driven Goal Babbling over a whole
//! reachable region with several solution branches that the learner opens
//! itself (the combination sketched in the thesis's Appendix .4: chapter 4's
//! detection of goals that are not reached, chapter 5's one learner per home
//! posture).
//!
//! ```text
//! every epoch of the active branch b:
//!   validation errors of b on every goal        → err[b][g]
//!   owner[g] = argmin_b err[b][g]               (each goal to the branch that reaches it best)
//!   b's goal mask = the goals it owns, minus the ones it keeps failing (damped)
//!   b's best snapshot: return to it if b's error on its goals blew up
//!   goals unreached and damped, room for a branch → open one at a posture
//!       the arm observed near the worst of them (PostureMemory)
//!   next active branch: drawn ∝ squared error on the goals it owns
//! every sample and replay of b, with an OARBF attached: into the net
//!   (a unit per prototype any branch's LLM inserts, one per new home)
//! IK: the branch whose recorded errors on the nearest goals are smallest
//! ```
//!
//! No kinematic model is used: new home postures come from what the arm
//! observed, and a branch's quality from its validation errors. Units:
//! metres, radians.

mod events;
mod ik;
mod net;
mod opening;
mod params;
mod report;
mod snapshot;
#[cfg(test)]
mod tests;

pub use events::BranchEvent;
#[cfg(test)]
use ik::pick_branch;
pub use ik::BranchChooser;
pub use opening::goal_spacing;
pub use params::BranchParams;
pub use report::{reach_summary, GoalReach};

use crate::discovery::anchors::Anchors;
use crate::discovery::posture_memory::PostureMemory;
use crate::goal_babbling::learner::{BabbleError, GoalBabbling, Limits, StepOutcome};
use crate::oarbf::{Oarbf, OarbfError};
use crate::params::LearningParams;
use crate::support::rng::Rng;
use crate::support::stats::{distance as dist, rmse};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// An error of the branching learner: of one of its branches' learners, or
/// of the net they feed.
#[derive(Debug, Error, PartialEq)]
pub enum DiscoveryError {
    #[error(transparent)]
    Babble(#[from] BabbleError),
    #[error("OARBF: {0}")]
    Net(#[from] OarbfError),
}

/// Anchor records per posture-memory cell allowed (anchors have cells of
/// half the side, one record per branch).
const ANCHORS_PER_CELL: usize = 5;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Branch {
    gb: GoalBabbling,
    q_home: Vec<f64>,
    x_home: Vec<f64>,
    /// Latest validation error per goal of G (m).
    err: Vec<f64>,
    /// Best error per goal of G in this branch (m), and epochs since it improved.
    best: Vec<f64>,
    stall: Vec<u32>,
    damped: Vec<bool>,
    /// Goals inside this branch's frontier: near its home, or near a goal
    /// it reaches within a quarter of the goal spacing. Only these can be
    /// its goals, so goals far beyond what it reaches do not drag its map.
    enabled: Vec<bool>,
    snapshot: Option<Box<(GoalBabbling, Vec<f64>)>>,
    reseeds: u64,
    /// Trials per goal of G since the snapshot: on a return to the
    /// snapshot, the goal practised most is damped (it dragged the map).
    trials: Vec<u32>,
}

/// Goal Babbling with branches it opens itself (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchingGb {
    params: LearningParams,
    bp: BranchParams,
    limits: Limits,
    /// The goal set G (m); every branch's learner has these first.
    goals: Vec<Vec<f64>>,
    branches: Vec<Branch>,
    owner: Vec<usize>,
    active: usize,
    memory: PostureMemory,
    /// Observed samples per cell and branch, for anchored IK.
    anchors: Anchors,
    rng: Rng,
    seed: u64,
    epoch: u64,
    last_open: u64,
    /// Goal spacing ([`goal_spacing`], m) and, per goal, the goals within
    /// 1.5 spacings.
    spacing: f64,
    near: Vec<Vec<usize>>,
    /// Epoch when a frontier last grew.
    last_growth: u64,
    events: Vec<BranchEvent>,
    /// The OARBF every branch feeds ([`attach_net`](Self::attach_net)).
    /// Not in this struct's serialised form: a state file stores it next
    /// to it, so files without a net keep their layout.
    #[serde(skip)]
    net: Option<Box<Oarbf>>,
    /// The scale of every branch's exploratory noise
    /// ([`LearningParams::sigma_max`]), set at each epoch end.
    noise_scale: f64,
}

impl BranchingGb {
    /// The first branch at `q_home` (rad), observed at `x_home` (m); x_home
    /// is added to the goals if absent. `seed`: the run's seed.
    pub fn new(
        params: LearningParams,
        bp: BranchParams,
        limits: Limits,
        q_home: &[f64],
        x_home: &[f64],
        goals: Vec<Vec<f64>>,
        seed: u64,
    ) -> Result<Self, BabbleError> {
        let probs = bp.problems();
        if !probs.is_empty() {
            return Err(BabbleError::Params(probs));
        }
        let (gb, _) =
            GoalBabbling::new(params.clone(), limits.clone(), q_home, x_home, goals, seed)?;
        let goals = gb.goals().to_vec();
        let memory = PostureMemory::new(
            x_home.len(),
            q_home.len(),
            bp.memory_cell_m,
            bp.memory_cells,
        );
        let anchors = Anchors::new(
            x_home.len(),
            q_home.len(),
            0.5 * bp.memory_cell_m,
            ANCHORS_PER_CELL * bp.memory_cells,
        );
        let mut s = BranchingGb {
            anchors,
            owner: vec![0; goals.len()],
            params,
            bp,
            limits,
            branches: Vec::new(),
            active: 0,
            memory,
            rng: Rng::derive(seed, &[0xB4A]),
            seed,
            epoch: 0,
            last_open: 0,
            spacing: 0.0,
            near: Vec::new(),
            last_growth: 0,
            events: Vec::new(),
            net: None,
            noise_scale: 1.0,
            goals,
        };
        let refs: Vec<&[f64]> = s.goals.iter().map(|g| g.as_slice()).collect();
        s.spacing = goal_spacing(&refs);
        s.near = s
            .goals
            .iter()
            .map(|a| {
                (0..s.goals.len())
                    .filter(|&j| dist(a, &s.goals[j]) <= 1.5 * s.spacing)
                    .collect()
            })
            .collect();
        s.push(gb, q_home, x_home, None);
        s.update_masks()?;
        s.noise_scale = s.exploration_scale();
        Ok(s)
    }

    pub fn params(&self) -> &LearningParams {
        &self.params
    }
    pub fn branch_params(&self) -> &BranchParams {
        &self.bp
    }
    /// The goal set G (m).
    pub fn goals(&self) -> &[Vec<f64>] {
        &self.goals
    }
    pub fn branch_count(&self) -> usize {
        self.branches.len()
    }
    pub fn active(&self) -> usize {
        self.active
    }
    /// Branch `b`'s learner.
    pub fn branch(&self, b: usize) -> &GoalBabbling {
        &self.branches[b].gb
    }
    /// The active branch's learner, for what does not change the goal set
    /// (scores, events): adding or removing goals through it would leave
    /// the branches with different goals.
    pub fn active_gb_mut(&mut self) -> &mut GoalBabbling {
        &mut self.branches[self.active].gb
    }
    /// Branch `b`'s home posture (rad) and where it was observed (m).
    pub fn home(&self, b: usize) -> (&[f64], &[f64]) {
        (&self.branches[b].q_home, &self.branches[b].x_home)
    }
    /// The branch that reaches goal `g` best.
    pub fn owner(&self, g: usize) -> usize {
        self.owner[g]
    }
    /// Samples over all branches.
    pub fn samples(&self) -> u64 {
        self.branches.iter().map(|b| b.gb.samples()).sum()
    }
    /// Epochs over all branches.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
    /// Cells in the posture memory.
    pub fn memory_cells(&self) -> usize {
        self.memory.len()
    }
    /// Events since the last call.
    pub fn take_events(&mut self) -> Vec<BranchEvent> {
        std::mem::take(&mut self.events)
    }

    /// The active branch's next command (rad), its noise scaled by
    /// [`noise_scale`](Self::noise_scale).
    pub fn next_command(&mut self) -> &[f64] {
        self.branches[self.active]
            .gb
            .next_command_scaled(self.noise_scale)
    }

    /// The scale of the exploratory noise (1 without `sigma_max`).
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// 2·RMS / r within [1, σ_max / σ]: RMS over the goals of each goal's
    /// best error over the branches (m), r the LLM radius (m). While the
    /// branches together reach little of the goal set, they explore with
    /// up to σ_max, so that the arm's observed samples (and the postures
    /// new branches open at) spread over the whole region early; once the
    /// RMS is below r / 2 they explore with σ, as the thesis does.
    fn exploration_scale(&self) -> f64 {
        let Some(max) = self.params.sigma_max else {
            return 1.0;
        };
        let g = self.goals.len();
        let sum2: f64 = (0..g)
            .map(|i| self.branches[self.owner[i]].err[i].powi(2))
            .sum();
        let rms = (sum2 / g.max(1) as f64).sqrt();
        (2.0 * rms / self.params.radius).clamp(1.0, max / self.params.sigma)
    }

    /// Observation `x` (m) of the pending command; training samples also go
    /// to the posture memory.
    pub fn observe(&mut self, x: &[f64]) -> Result<StepOutcome, DiscoveryError> {
        let b = &mut self.branches[self.active];
        let out = b.gb.observe(x)?;
        // A sample or the noise-free check after a trial: both are
        // postures the arm was observed at.
        self.memory.insert(x, b.gb.command(), &self.limits);
        self.anchors.insert(x, b.gb.command(), self.active as u16);
        if let Some((g, _)) = out.goal_error {
            if let Some(t) = b.trials.get_mut(g) {
                *t += 1;
            }
        }
        self.feed_net()?;
        Ok(out)
    }

    /// A posture `q` (rad) the arm was observed at `x` (m) outside the
    /// samples and checks the learner asked for (a validation of the
    /// active branch, a test or demonstration try): into the posture
    /// memory, and the active branch's anchors.
    pub fn observed(&mut self, q: &[f64], x: &[f64]) {
        self.memory.insert(x, q, &self.limits);
        self.anchors.insert(x, q, self.active as u16);
    }

    /// The goals the active branch is validated on at the epoch end, in
    /// the order [`end_epoch`](Self::end_epoch) expects: G, then its own
    /// x_home if that is not in G.
    pub fn validation_goals(&self) -> &[Vec<f64>] {
        self.branches[self.active].gb.goals()
    }

    /// The goals of [`validation_goals`](Self::validation_goals) to
    /// validate at this epoch's end (the active branch's plan).
    pub fn validation_plan(&mut self, out: &mut Vec<usize>) {
        self.branches[self.active].gb.validation_plan(out);
    }

    /// Epoch end: `errors` are the active branch's validation errors on
    /// [`validation_goals`](Self::validation_goals) (m; NaN for a goal
    /// not in [`validation_plan`](Self::validation_plan), whose latest
    /// trial or validation error stands in). Records them,
    /// updates ownership, damping, the snapshot, maybe opens a branch, and
    /// picks the next active branch.
    pub fn end_epoch(&mut self, errors: &[f64]) -> Result<(), DiscoveryError> {
        let a = self.active;
        self.branches[a].gb.end_epoch(errors)?;
        self.feed_net()?;
        self.epoch += 1;
        let g = self.goals.len();
        let reach = self.bp.reach_m;
        let patience = self.bp.patience_epochs;
        {
            let owner = &self.owner;
            let b = &mut self.branches[a];
            b.err.copy_from_slice(&b.gb.epoch_errors()[..g]);
            for i in 0..g {
                if b.err[i] < b.best[i] * (1.0 - 1e-3) {
                    b.best[i] = b.err[i];
                    b.stall[i] = 0;
                } else if owner[i] == a && b.enabled[i] && !b.damped[i] && b.err[i] > reach {
                    b.stall[i] += 1;
                    if b.stall[i] >= 2 * patience && i != b.gb.home_goal() {
                        b.damped[i] = true;
                        self.events.push(BranchEvent::Damped {
                            branch: a,
                            goal: i,
                            epoch: self.epoch,
                            error_m: b.err[i],
                        });
                    }
                }
            }
        }
        self.grow_frontier(a);
        self.snapshot_or_roll_back(a)?;
        self.assign_owners();
        if self.branches.len() < self.bp.max_branches
            && self.epoch >= self.last_open + u64::from(patience)
        {
            self.maybe_open()?;
        }
        self.update_masks()?;
        self.noise_scale = self.exploration_scale();
        self.active = self.pick_next();
        Ok(())
    }

    /// Branch `b`'s RMSE (m) over the goals it owns and has not damped,
    /// from `err` (its latest errors or its snapshot's).
    fn owned_rmse(&self, b: usize, err: &[f64]) -> f64 {
        let br = &self.branches[b];
        let e: Vec<f64> = (0..self.goals.len())
            .filter(|&i| self.owner[i] == b && br.enabled[i] && !br.damped[i])
            .map(|i| err[i])
            .collect();
        if e.is_empty() {
            0.0
        } else {
            rmse(&e)
        }
    }

    /// Each goal to the branch that reaches it best among those whose
    /// frontier holds it; a goal in no frontier goes to the branch that
    /// reaches it best at all (for IK and the report) but is no one's to
    /// practise.
    fn assign_owners(&mut self) {
        for i in 0..self.goals.len() {
            let cur = self.owner[i];
            // Branches whose frontier holds the goal first (0 before 1),
            // then the smaller error.
            let key = |b: &Branch| (u8::from(!b.enabled[i]), b.err[i]);
            let mut best = (cur, key(&self.branches[cur]));
            for (k, b) in self.branches.iter().enumerate() {
                let kb = key(b);
                if kb.0 < best.1 .0 || (kb.0 == best.1 .0 && kb.1 < best.1 .1) {
                    best = (k, kb);
                }
            }
            self.owner[i] = best.0;
        }
    }

    /// Goals in no branch's frontier.
    fn outside(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.goals.len()).filter(|&i| !self.branches[self.owner[i]].enabled[i])
    }

    fn update_masks(&mut self) -> Result<(), BabbleError> {
        let g = self.goals.len();
        for (k, b) in self.branches.iter_mut().enumerate() {
            let total = b.gb.goals().len();
            let mask: Vec<bool> = (0..total)
                .map(|i| i >= g || (self.owner[i] == k && b.enabled[i] && !b.damped[i]))
                .collect();
            b.gb.set_goal_mask(Some(mask))?;
        }
        Ok(())
    }

    /// The next branch to explore, drawn with probability proportional to
    /// its squared error on the goals it owns and has not damped.
    fn pick_next(&mut self) -> usize {
        let g = self.goals.len();
        let need: Vec<f64> = (0..self.branches.len())
            .map(|k| {
                let b = &self.branches[k];
                (0..g)
                    .filter(|&i| self.owner[i] == k && b.enabled[i] && !b.damped[i])
                    .map(|i| b.err[i] * b.err[i])
                    .sum::<f64>()
            })
            .collect();
        if need.iter().all(|&v| v <= 0.0) {
            return self.active;
        }
        self.rng.weighted(&need)
    }
}
