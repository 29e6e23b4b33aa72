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

use crate::anchors::Anchors;
use crate::babbling::{BabbleError, GoalBabbling, Limits, StepOutcome};
use crate::llm::{LlmError, Scratch};
use crate::oarbf::Oarbf;
use crate::params::LearningParams;
use crate::posture_memory::PostureMemory;
use crate::rng::Rng;
use crate::stats::{distance as dist, rmse};
use serde::{Deserialize, Serialize};

/// Anchor records per posture-memory cell allowed (anchors have cells of
/// half the side, one record per branch).
const ANCHORS_PER_CELL: usize = 5;

/// A branch to open: (goal, its best error, x_home, q_home, distance of
/// x_home to the goal). Metres, radians.
type Opening = (usize, f64, Vec<f64>, Vec<f64>, f64);

/// How far (goal spacings) the frontier of a branch opened toward a goal
/// reaches along the way to it.
const WAY_SPACINGS: f64 = 3.0;

/// The goal spacing (m): the median over the goals of the distance to the
/// nearest other goal; the grid's spacing for goals on a grid. The median,
/// not the largest: one goal far from the others (beyond what the arm
/// reaches, say) would make the frontier of every branch everything.
/// 0 for fewer than two goals.
pub fn goal_spacing(goals: &[&[f64]]) -> f64 {
    let mut nn = crate::extrinsic::nearest_neighbour_distances(goals);
    if nn.is_empty() {
        return 0.0;
    }
    nn.sort_by(f64::total_cmp);
    nn[nn.len() / 2]
}

/// Distance (m) from point `p` to the segment from `a` to `b`.
fn segment_distance(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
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
            reach_m: 0.1 * radius_m,
            max_branches: 16,
            patience_epochs: 10,
            blowup_factor: 3.0,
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

/// The IK branch choice of a [`BranchingGb`], detached from it: the goals
/// (m) and every branch's latest validation error on them (m).
#[derive(Debug, Clone, PartialEq)]
pub struct BranchChooser {
    goals: Vec<Vec<f64>>,
    err: Vec<Vec<f64>>,
}

impl BranchChooser {
    /// As [`BranchingGb::branch_for`] with these `anchors` (None: every
    /// branch is scored by its error nearby alone, as for the maps without
    /// anchors); allocates nothing.
    pub fn branch_for(&self, x: &[f64], anchors: Option<&Anchors>) -> usize {
        pick_branch(
            &self.goals,
            self.err.len(),
            |k, i| self.err[k][i],
            |k| anchors.and_then(|a| a.nearest(x, k as u16)).map(|r| r.2),
            x,
        )
    }
}

/// The branch whose answer for `x` (m) is expected closest: the smallest
/// score e_k + d_k, both in metres. e_k is branch k's inverse-distance
/// weighted validation error over the 3 goals nearest to `x` (`err(k, i)`
/// is its error on goal i); d_k is how far its answer is extrapolated from
/// where it is known: the distance from `x` to k's anchor
/// ([`crate::anchors`]; `anchor(k)`) or to the nearest goal, whichever is
/// nearer (the goal without an anchor). An anchored answer is exact at the
/// anchor and the map is trained on the goals; either way the error grows
/// with the distance, so between the goals a branch that observed the arm
/// near `x` is preferred over one whose error nearby is as low but that
/// never went there, and at a goal the errors alone decide.
fn pick_branch(
    goals: &[Vec<f64>],
    branches: usize,
    err: impl Fn(usize, usize) -> f64,
    anchor: impl Fn(usize) -> Option<f64>,
    x: &[f64],
) -> usize {
    if branches <= 1 {
        return 0;
    }
    const K: usize = 3;
    let mut near: [(f64, usize); K] = [(f64::INFINITY, 0); K];
    for (i, gx) in goals.iter().enumerate() {
        let d = dist(gx, x);
        if d < near[K - 1].0 {
            near[K - 1] = (d, i);
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }
    let d_goal = if near[0].0.is_finite() {
        near[0].0
    } else {
        0.0
    };
    let e = |k: usize| {
        let (mut s, mut w) = (0.0, 0.0);
        for &(d, i) in near.iter().filter(|n| n.0.is_finite()) {
            let wi = 1.0 / (d + 1e-6);
            s += wi * err(k, i);
            w += wi;
        }
        if w > 0.0 {
            s / w
        } else {
            f64::INFINITY
        }
    };
    // The branch with the smallest error nearby is scored first; a branch
    // whose error alone is no better than the best score cannot win, so
    // its anchor is not looked up.
    let first = (0..branches)
        .map(|k| (k, e(k)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(k, _)| k);
    let reach = |k: usize| anchor(k).map_or(d_goal, |d| d.min(d_goal));
    let mut best = (first, e(first) + reach(first));
    for k in (0..branches).filter(|&k| k != first) {
        let ek = e(k);
        if ek > best.1 || (ek == best.1 && k > best.0) {
            continue;
        }
        let score = ek + reach(k);
        if score < best.1 || (score == best.1 && k < best.0) {
            best = (k, score);
        }
    }
    best.0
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
        Ok(s)
    }

    /// Adds a branch at `q_home`, observed at `x_home`. Its frontier holds
    /// the goals within 1.5 spacings of x_home and, for a branch opened
    /// toward goal `toward`, of the way from x_home to that goal: the goals
    /// it is opened for are its own to practise from the start, while the
    /// goals near x_home are mostly reached better by the branch that
    /// observed the posture.
    fn push(&mut self, gb: GoalBabbling, q_home: &[f64], x_home: &[f64], toward: Option<usize>) {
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

    /// The active branch's next command (rad).
    pub fn next_command(&mut self) -> &[f64] {
        self.branches[self.active].gb.next_command()
    }

    /// Observation `x` (m) of the pending command; training samples also go
    /// to the posture memory.
    pub fn observe(&mut self, x: &[f64]) -> Result<StepOutcome, BabbleError> {
        let b = &mut self.branches[self.active];
        let out = b.gb.observe(x)?;
        if out.sample {
            self.memory.insert(x, b.gb.command(), &self.limits);
            self.anchors.insert(x, b.gb.command(), self.active as u16);
        }
        if let Some((g, _)) = out.goal_error {
            if let Some(t) = b.trials.get_mut(g) {
                *t += 1;
            }
        }
        self.feed_net()?;
        Ok(out)
    }

    /// One OARBF fed by every branch (SPEC §3.6, Appendix .4): the net gets
    /// its first unit at branch 0's home (x_home, q_home), a unit whenever
    /// any branch's LLM inserts a prototype (parameter sharing, §5.2) or a
    /// branch is opened (at its home), and a gradient step on every
    /// training sample and OEMR replay of the exploring branch. Task bounds
    /// in metres; βq = Eq. 5.2's (n/m)·βx unless given. Only before the
    /// first sample.
    pub fn attach_net(
        &mut self,
        task_bounds: &[[f64; 2]],
        beta_x: f64,
        beta_q: Option<f64>,
    ) -> Result<(), BabbleError> {
        if self.samples() > 0 || self.branches.len() > 1 {
            return Err(BabbleError::Setup(
                "the OARBF can only be attached before the learner has learned anything".into(),
            ));
        }
        let (q, x) = self.home(0);
        let mut net = Oarbf::new(task_bounds, &self.limits, x, q, beta_x, self.params.eta)?;
        if let Some(b) = beta_q {
            net.set_beta_q(b)?;
        }
        self.restore_net(net);
        Ok(())
    }

    /// Puts back the net of a saved learner (see [`net`](Self::net)).
    pub fn restore_net(&mut self, net: Oarbf) {
        for b in &mut self.branches {
            b.gb.set_sample_log(true);
            if let Some(s) = b.snapshot.as_mut() {
                s.0.set_sample_log(true);
            }
        }
        self.net = Some(Box::new(net));
    }

    /// The OARBF all branches feed, if one is attached.
    pub fn net(&self) -> Option<&Oarbf> {
        self.net.as_deref()
    }

    /// The exploring branch's training steps since the last call, into the
    /// net (a unit first where its LLM inserted a prototype).
    fn feed_net(&mut self) -> Result<(), BabbleError> {
        let Some(net) = self.net.as_deref_mut() else {
            return Ok(());
        };
        Ok(crate::associative::feed_net(
            &mut self.branches[self.active].gb,
            net,
        )?)
    }

    /// The goals the active branch is validated on at the epoch end, in
    /// the order [`end_epoch`](Self::end_epoch) expects: G, then its own
    /// x_home if that is not in G.
    pub fn validation_goals(&self) -> &[Vec<f64>] {
        self.branches[self.active].gb.goals()
    }

    /// Epoch end: `errors` are the active branch's validation errors on
    /// [`validation_goals`](Self::validation_goals) (m). Records them,
    /// updates ownership, damping, the snapshot, maybe opens a branch, and
    /// picks the next active branch.
    pub fn end_epoch(&mut self, errors: &[f64]) -> Result<(), BabbleError> {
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
            b.err.copy_from_slice(&errors[..g]);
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

    /// Compares the branch with its snapshot on the goals it owns now: it
    /// returns to the snapshot if its error blew up, or takes a new one if
    /// it is at least as good.
    fn snapshot_or_roll_back(&mut self, a: usize) -> Result<(), BabbleError> {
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

    /// Goals near a goal that branch `a` reaches within a quarter spacing
    /// join its frontier.
    fn grow_frontier(&mut self, a: usize) {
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

    /// Opens a branch at a posture the arm observed near a goal it does not
    /// reach: when no frontier has grown for `patience_epochs`, toward the
    /// goal outside every frontier that the arm came nearest to; otherwise
    /// toward the worst goal its owner has stalled on. The posture is the
    /// one with the most room to its joint limits near there.
    fn maybe_open(&mut self) -> Result<(), BabbleError> {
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
            crate::seeds::branch(self.seed, k),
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

    /// The branch that answers IK for `x` (m): the smallest recorded error
    /// over the goals nearest to x, weighted by inverse distance, plus the
    /// distance from x to the branch's anchor or to the nearest goal,
    /// whichever is nearer.
    pub fn branch_for(&self, x: &[f64]) -> usize {
        pick_branch(
            &self.goals,
            self.branches.len(),
            |k, i| self.branches[k].err[i],
            |k| self.anchors.nearest(x, k as u16).map(|r| r.2),
            x,
        )
    }

    /// What [`branch_for`](Self::branch_for) needs, detached from the
    /// learner (for a query thread).
    pub fn chooser(&self) -> BranchChooser {
        BranchChooser {
            goals: self.goals.clone(),
            err: self.branches.iter().map(|b| b.err.clone()).collect(),
        }
    }

    /// The IK answer for `x` (rad, clamped): branch b from
    /// [`branch_for`](Self::branch_for), anchored on the sample of b
    /// observed nearest to x ([`anchored_into`](Self::anchored_into)).
    pub fn estimate_into(
        &self,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        self.anchored_into(self.branch_for(x), x, out, s)
    }

    /// The index [`answer_into`](Self::answer_into) checks answers with,
    /// for the anchors as they are now (allocates).
    pub fn forward_check(&self) -> crate::forward_check::ForwardCheck {
        crate::forward_check::ForwardCheck::new(&self.anchors)
    }

    /// The default IK answer for `x` (rad, within the limits): the anchored
    /// map answer of [`estimate_into`](Self::estimate_into), checked
    /// against the observed samples ([`crate::forward_check`]; `fc` from
    /// [`forward_check`](Self::forward_check) since the last sample): the
    /// posture of the sample observed nearest to x when the map's answer
    /// is predicted to land farther away.
    pub fn answer_into(
        &self,
        fc: &crate::forward_check::ForwardCheck,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<crate::forward_check::Checked, LlmError> {
        self.estimate_into(x, out, s)?;
        Ok(fc.check(&self.anchors, x, out))
    }

    /// Branch `b`'s answer for `x` (rad, clamped), anchored
    /// ([`crate::anchors`]): q_a + g_b(x) − g_b(x_a) with b's sample
    /// (x_a, q_a) observed nearest to x, within two anchor cells; g_b(x)
    /// when b has none there.
    pub fn anchored_into(
        &self,
        b: usize,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        let mut stack = [0.0; 32];
        let mut heap = Vec::new();
        let g_xa = if out.len() <= stack.len() {
            &mut stack[..out.len()]
        } else {
            heap.resize(out.len(), 0.0);
            &mut heap[..]
        };
        let llm = self.branches[b].gb.llm();
        crate::anchors::anchored_into(llm, Some(&self.anchors), b as u16, x, out, g_xa, s)?;
        crate::babbling::clamp_to_limits(out, &self.limits);
        Ok(())
    }

    /// The anchors (observed samples per cell and branch).
    pub fn anchors(&self) -> &Anchors {
        &self.anchors
    }

    pub fn estimate(&self, x: &[f64]) -> Result<Vec<f64>, LlmError> {
        let mut out = vec![0.0; self.limits.len()];
        self.estimate_into(x, &mut out, &mut Scratch::default())?;
        Ok(out)
    }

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oarbf::Query;
    use crate::selection::Signal;

    /// A 3-link planar arm, links 0.4 / 0.3 / 0.3 m, every joint within ±60°.
    const LIM: [[f64; 2]; 3] = [[-1.047, 1.047], [-1.047, 1.047], [-1.047, 1.047]];
    fn fk(q: &[f64]) -> Vec<f64> {
        let (mut a, mut x, mut y) = (0.0, 0.0, 0.0);
        for (qi, l) in q.iter().zip([0.4, 0.3, 0.3]) {
            a += qi;
            x += l * f64::cos(a);
            y += l * f64::sin(a);
        }
        vec![x, y]
    }

    /// Goals on a 0.1 m grid over the region the arm reaches (tips of a
    /// posture grid, snapped to the goal grid, one per cell).
    fn whole_region_goals() -> Vec<Vec<f64>> {
        let mut cells = std::collections::BTreeSet::new();
        let k = 24;
        for i in 0..=k {
            for j in 0..=k {
                for l in 0..=k {
                    let f = |t: usize| -1.0 + 2.0 * t as f64 / k as f64;
                    let x = fk(&[f(i), f(j), f(l)]);
                    cells.insert(((x[0] / 0.1).round() as i64, (x[1] / 0.1).round() as i64));
                }
            }
        }
        cells
            .into_iter()
            .map(|(a, b)| vec![a as f64 * 0.1, b as f64 * 0.1])
            .collect()
    }

    fn params() -> LearningParams {
        LearningParams {
            eta: 0.3,
            radius: 0.1,
            sigma: 0.05,
            kappa: 1.0,
            step_length: Some(0.03),
            w_eff_max: Some(1.0),
            samples_per_epoch: 100,
            signal: Signal::Random,
            ..Default::default()
        }
    }

    fn validate(goals: &[Vec<f64>], est: impl Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
        goals.iter().map(|g| dist(&fk(&est(g)), g)).collect()
    }

    const HOME: [f64; 3] = [0.3, 0.4, 0.4];

    fn learner(goals: Vec<Vec<f64>>) -> BranchingGb {
        BranchingGb::new(
            params(),
            BranchParams::for_radius(0.1),
            LIM.to_vec(),
            &HOME,
            &fk(&HOME),
            goals,
            7,
        )
        .unwrap()
    }

    fn run_branching(goals: Vec<Vec<f64>>, epochs: usize) -> BranchingGb {
        let mut bg = learner(goals);
        run_epochs(&mut bg, epochs);
        bg
    }

    fn run_epochs(bg: &mut BranchingGb, epochs: usize) {
        for _ in 0..epochs {
            loop {
                let q = bg.next_command().to_vec();
                assert!(q.iter().zip(LIM).all(|(v, [lo, hi])| *v >= lo && *v <= hi));
                if bg.observe(&fk(&q)).unwrap().epoch_done {
                    break;
                }
            }
            let a = bg.active();
            let errs = validate(bg.validation_goals(), |g| bg.branch(a).estimate(g).unwrap());
            bg.end_epoch(&errs).unwrap();
        }
    }

    /// Every branch feeds one OARBF (SPEC §3.6): a unit per LLM prototype
    /// of every branch (parameter sharing; a branch's first one at its
    /// home), the net only listens (the branches learn exactly as without
    /// it), and it survives a save and restore with the learner.
    #[test]
    fn every_branch_found_feeds_the_net() {
        let goals = whole_region_goals();
        let bounds = [[-1.1, 1.1], [-1.1, 1.1]];
        let mut bg = learner(goals.clone());
        bg.attach_net(&bounds, 20.0, None).unwrap();
        assert_eq!(bg.net().unwrap().units(), 1);
        assert_eq!(
            bg.net().unwrap().beta_q(),
            crate::oarbf::eq_5_2_beta_q(2, 3, 20.0)
        );
        let mut plain = learner(goals);
        let (mut opened, mut rolled) = (0, 0);
        for _ in 0..15 {
            run_epochs(&mut bg, 10);
            run_epochs(&mut plain, 10);
            for e in bg.take_events() {
                match e {
                    BranchEvent::Opened { .. } => opened += 1,
                    BranchEvent::RolledBack { .. } => rolled += 1,
                    BranchEvent::Damped { .. } => {}
                }
            }
        }
        assert!(opened >= 1, "no branch opened");
        assert_eq!(bg.branch_count(), plain.branch_count());
        for b in 0..bg.branch_count() {
            assert_eq!(bg.branch(b).llm(), plain.branch(b).llm(), "branch {b}");
        }
        let prototypes: usize = (0..bg.branch_count())
            .map(|b| bg.branch(b).llm().len())
            .sum();
        let units = bg.net().unwrap().units();
        // A branch that returns to its snapshot drops prototypes; the net
        // keeps the units they made.
        if rolled == 0 {
            assert_eq!(units, prototypes);
        } else {
            assert!(
                units >= prototypes,
                "{units} units, {prototypes} prototypes"
            );
        }
        // The net learned the arm: its IK loop from branch 0's home lands
        // near goals close to that home.
        let mut qy = Query::new(crate::oarbf::QueryParams::default(), 5, units);
        let (q0, x0) = bg.home(0);
        let (q0, x0) = (q0.to_vec(), x0.to_vec());
        let near: Vec<&Vec<f64>> = bg.goals().iter().filter(|g| dist(g, &x0) < 0.25).collect();
        let (mut q, mut xh) = (vec![0.0; 3], vec![0.0; 2]);
        let errs: Vec<f64> = near
            .iter()
            .map(|g| {
                qy.ik(bg.net().unwrap(), g, &q0, &mut q, &mut xh).unwrap();
                crate::babbling::clamp_to_limits(&mut q, LIM.as_ref());
                dist(&fk(&q), g)
            })
            .collect();
        // Coarse (96 units after 150 epochs: 3-link arm, βx 5-200 alike),
        // but well inside the home posture's own distance to the goals.
        let from_home: Vec<f64> = near.iter().map(|g| dist(g, &x0)).collect();
        assert!(
            rmse(&errs) < 0.6 * rmse(&from_home),
            "net IK RMSE {:.1} mm near home, the home posture {:.1} mm",
            rmse(&errs) * 1e3,
            rmse(&from_home) * 1e3
        );
        // Attached only to a fresh learner.
        assert!(bg.attach_net(&bounds, 20.0, None).is_err());
        // Saved and restored (the net stored next to the learner): equal,
        // and it goes on learning the same way.
        // (Compared as saved: the net's query buffers are not state.)
        let saved = |b: &BranchingGb| {
            bincode::serde::encode_to_vec((b, b.net().unwrap()), bincode::config::standard())
                .unwrap()
        };
        let bytes = saved(&bg);
        let ((mut back, net), _): ((BranchingGb, Oarbf), _) =
            bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
        assert!(back.net().is_none());
        back.restore_net(net);
        assert_eq!(saved(&back), bytes);
        run_epochs(&mut bg, 3);
        run_epochs(&mut back, 3);
        assert_eq!(saved(&back), saved(&bg));
        assert_ne!(saved(&bg), bytes, "3 more epochs changed nothing");
    }

    /// The point of branch discovery: over the whole region of an arm with
    /// ±60° joints, the learner opens branches from postures it observed
    /// and ends well below one branch from the same home posture with the
    /// same samples.
    #[test]
    fn opens_branches_and_beats_one_branch_over_the_whole_region() {
        let goals = whole_region_goals();
        assert!(goals.len() > 80, "{} goals", goals.len());
        let epochs = 250;
        let bg = run_branching(goals.clone(), epochs);
        let (mut gb, _) =
            GoalBabbling::new(params(), LIM.to_vec(), &HOME, &fk(&HOME), goals.clone(), 7).unwrap();
        for _ in 0..epochs {
            loop {
                let q = gb.next_command().to_vec();
                if gb.observe(&fk(&q)).unwrap().epoch_done {
                    break;
                }
            }
            let errs = validate(gb.goals(), |g| gb.estimate(g).unwrap());
            gb.end_epoch(&errs).unwrap();
        }
        let one = rmse(&validate(&goals, |g| gb.estimate(g).unwrap()));
        let many = rmse(&validate(&goals, |g| bg.estimate(g).unwrap()));
        assert!(bg.branch_count() >= 2, "{} branches", bg.branch_count());
        assert!(
            many < 0.75 * one,
            "branching {many:.4} m vs one branch {one:.4} m"
        );
        let report = bg.reach_report();
        assert_eq!(report.len(), goals.len() + 1, "G holds x_home too");
        // Every branch's home was observed by the arm, not computed.
        for b in 1..bg.branch_count() {
            let (q, x) = bg.home(b);
            assert!(dist(&fk(q), x) < 1e-12, "branch {b}'s home");
        }
    }

    /// A goal nobody can reach is reported with its best error, and it
    /// does not spoil the goals that are reached: their RMSE stays within
    /// 1.5× of a run without it.
    #[test]
    fn unreachable_goal_is_reported_not_chased() {
        let goals = whole_region_goals();
        let mut with_far = goals.clone();
        with_far.push(vec![3.0, 0.0]);
        let bg = run_branching(with_far, 150);
        let report = bg.reach_report();
        let far = report
            .iter()
            .find(|r| r.position == vec![3.0, 0.0])
            .unwrap();
        assert!(!far.reached && far.best_error_m > 1.9, "{far:?}");
        let spoilt = rmse(&validate(&goals, |g| bg.estimate(g).unwrap()));
        let clean = run_branching(goals.clone(), 150);
        let base = rmse(&validate(&goals, |g| clean.estimate(g).unwrap()));
        assert!(
            spoilt < 1.5 * base,
            "with the far goal {spoilt:.4} m, without {base:.4} m"
        );
    }

    /// Between the goals, answers anchored on observed samples beat the
    /// branches' maps alone (median 1.8 mm against 6.7 mm here; the RMSE
    /// is dominated by points no branch reaches), and stay inside the
    /// joint limits.
    #[test]
    fn anchored_answers_beat_the_maps_alone_between_the_goals() {
        let bg = run_branching(whole_region_goals(), 150);
        assert!(!bg.anchors().is_empty());
        let mut rng = Rng::derive(99, &[1]);
        let tests: Vec<Vec<f64>> = (0..200)
            .map(|_| fk(&LIM.map(|[lo, hi]| lo + (hi - lo) * rng.uniform())))
            .collect();
        let mut s = Scratch::default();
        let mut q = vec![0.0; 3];
        let (mut anchored, mut alone) = (Vec::new(), Vec::new());
        for x in &tests {
            bg.estimate_into(x, &mut q, &mut s).unwrap();
            assert!(q.iter().zip(LIM).all(|(v, [lo, hi])| *v >= lo && *v <= hi));
            anchored.push(dist(&fk(&q), x));
            bg.branch(bg.chooser().branch_for(x, None))
                .estimate_into(x, &mut q, &mut s)
                .unwrap();
            alone.push(dist(&fk(&q), x));
        }
        let (a, b) = (rmse(&anchored), rmse(&alone));
        let med = |v: &[f64]| crate::stats::median(v).unwrap();
        let (ma, mb) = (med(&anchored), med(&alone));
        assert!(
            ma < 0.5 * mb && a <= b,
            "median anchored {ma:.4} m, maps alone {mb:.4} m; RMSE {a:.4} m, {b:.4} m"
        );
    }

    #[test]
    fn the_answering_branch_is_near_its_anchor_when_errors_nearby_are_alike() {
        let goals = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        // Branch 0 is 2 mm better on the goals nearby; x is 0.4 m from
        // the nearest goal.
        let err = |k: usize, _: usize| if k == 0 { 0.010 } else { 0.012 };
        let x = [0.4, 0.4];
        assert_eq!(pick_branch(&goals, 2, err, |_| None, &x), 0);
        // Branch 1 observed the arm 5 mm from x, branch 0 not within its
        // anchor cells: 0.012 + 0.005 beats 0.010 + 0.4 (the goal distance).
        let near1 = |k: usize| (k == 1).then_some(0.005);
        assert_eq!(pick_branch(&goals, 2, err, near1, &x), 1);
        // At a goal (distance 0) the errors alone decide.
        assert_eq!(pick_branch(&goals, 2, err, near1, &[1.0, 0.0]), 0);
        // Both have an anchor: the errors plus the anchor distances decide.
        assert_eq!(
            pick_branch(&goals, 2, err, |k| Some([0.001, 0.004][k]), &x),
            0
        );
        assert_eq!(
            pick_branch(&goals, 2, err, |k| Some([0.004, 0.0001][k]), &x),
            1
        );
        // One branch: no choice; no goals: branch 0.
        assert_eq!(pick_branch(&goals, 1, err, near1, &x), 0);
        assert_eq!(pick_branch(&[], 2, err, |_| None, &x), 0);
    }

    #[test]
    fn skipping_branches_that_cannot_win_picks_what_scoring_all_picks() {
        let mut rng = Rng::derive(5, &[2]);
        let goals: Vec<Vec<f64>> = (0..20)
            .map(|_| vec![rng.uniform(), rng.uniform()])
            .collect();
        for _ in 0..2000 {
            let nb = 1 + (rng.uniform() * 8.0) as usize;
            // Coarse values, so that ties occur.
            let err: Vec<Vec<f64>> = (0..nb)
                .map(|_| {
                    (0..20)
                        .map(|_| (rng.uniform() * 4.0).floor() * 0.01)
                        .collect()
                })
                .collect();
            let anchor: Vec<Option<f64>> = (0..nb)
                .map(|_| (rng.uniform() < 0.6).then(|| (rng.uniform() * 3.0).floor() * 0.01))
                .collect();
            let x = [rng.uniform(), rng.uniform()];
            let got = pick_branch(&goals, nb, |k, i| err[k][i], |k| anchor[k], &x);
            // Every branch scored, the first of equal scores kept.
            let mut near: Vec<(f64, usize)> = goals
                .iter()
                .enumerate()
                .map(|(i, g)| (dist(g, &x), i))
                .collect();
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut want = (0, f64::INFINITY);
            for k in 0..nb {
                let (mut s, mut w) = (0.0, 0.0);
                for &(d, i) in &near[..3] {
                    s += err[k][i] / (d + 1e-6);
                    w += 1.0 / (d + 1e-6);
                }
                let score = s / w + anchor[k].map_or(near[0].0, |d| d.min(near[0].0));
                if score < want.1 {
                    want = (k, score);
                }
            }
            assert_eq!(if nb == 1 { 0 } else { want.0 }, got);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut bp = BranchParams::for_radius(0.1);
        bp.reach_m = f64::NAN;
        bp.max_branches = 0;
        let e = BranchingGb::new(
            params(),
            bp,
            LIM.to_vec(),
            &[0.0; 3],
            &fk(&[0.0; 3]),
            vec![],
            1,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("branches.reach_m = NaN") && e.contains("branches.max_branches = 0"),
            "{e}"
        );
    }

    /// A branch opened toward a goal holds the goals on the way to it, up
    /// to WAY_SPACINGS spacings from its home, and those within 1.5
    /// spacings of its home; a far goal is not among them.
    #[test]
    fn a_branch_opened_toward_a_goal_holds_the_way_there() {
        let line: Vec<Vec<f64>> = (0..=10).map(|i| vec![0.1 * i as f64, -2.0]).collect();
        let mut bg = learner(line.clone());
        assert!((bg.spacing - 0.1).abs() < 1e-9, "{}", bg.spacing);
        let holds = |bg: &BranchingGb, b: usize| -> Vec<usize> {
            (0..line.len())
                .filter(|&i| bg.branches[b].enabled[i])
                .collect()
        };
        let x_new = [0.0, -2.0];
        for (toward, want) in [
            (Some(2), vec![0, 1, 2, 3]),
            (Some(10), vec![0, 1, 2, 3, 4]),
            (None, vec![0, 1]),
        ] {
            let (gb, _) =
                GoalBabbling::new(params(), LIM.to_vec(), &HOME, &x_new, bg.goals.clone(), 1)
                    .unwrap();
            bg.push(gb, &HOME, &x_new, toward);
            assert_eq!(holds(&bg, bg.branches.len() - 1), want, "toward {toward:?}");
        }
    }

    /// The spacing is the grid's, whatever a single far goal adds.
    #[test]
    fn goal_spacing_is_the_median_nearest_neighbour_distance() {
        let mut g: Vec<Vec<f64>> = (0..5).map(|i| vec![0.1 * i as f64, 0.0]).collect();
        g.push(vec![3.0, 0.0]);
        let refs: Vec<&[f64]> = g.iter().map(|v| v.as_slice()).collect();
        assert!((goal_spacing(&refs) - 0.1).abs() < 1e-12);
        assert_eq!(goal_spacing(&refs[..1]), 0.0);
    }

    #[test]
    fn rule_follows_the_radius() {
        let b = BranchParams::for_radius(0.2);
        assert!((b.reach_m - 0.02).abs() < 1e-12 && (b.memory_cell_m - 0.1).abs() < 1e-12);
        assert!(b.problems().is_empty());
    }
}
