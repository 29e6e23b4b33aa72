//! Interest-driven Goal Babbling (§3.3, Algorithm 1) as a step API, so that
//! the offline experiment runner and the daemon run the same code:
//!
//! ```text
//! loop {
//!     let q = gb.next_command();      // Alg. 1 l. 5–9: goal, target, Ĝ, noise, clamp
//!     let x = robot.execute(q);       // l. 10 (the caller's robot)
//!     if gb.observe(&x)?.epoch_done { // l. 11–14: weight, train, interest
//!         let errs = validate(&gb);   // l. 16 (noise-free commands, caller's robot)
//!         gb.end_epoch(&errs)?;       // l. 17 + OEMR (§3.5)
//!     }
//! }
//! ```
//!
//! With [`TrialError::Performance`] the command after a path's last target is
//! an *evaluation*: the noise-free Ĝ(gᵢ), executed once, whose observed
//! distance to gᵢ becomes E(gᵢ). It is neither trained on nor counted as a
//! sample, and the next sample's weight (Eq. 3.4) is taken against the last
//! training sample, so offline and robot-in-the-loop runs stay identical.

mod demos;
mod goals;
mod guard;
pub use guard::{BLOWUP_FACTOR, REACH_SHARE_OF_RADIUS};
#[cfg(test)]
mod tests;

use crate::demos::strategy::Strategy;
use crate::goal_babbling::interest::GoalErrors;
use crate::goal_babbling::llm::{Llm, LlmError, Scratch};
use crate::goal_babbling::noise::ExplorationNoise;
use crate::goal_babbling::path;
use crate::goal_babbling::selection::Selector;
use crate::goal_babbling::validation::NEVER;
use crate::goal_babbling::weights::gb_weight;
use crate::params::{LearningParams, TrialError};
use crate::support::rng::Rng;
use crate::support::stats::distance as dist;
use serde::{Deserialize, Serialize};
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum BabbleError {
    #[error(transparent)]
    Llm(#[from] LlmError),
    #[error("invalid learning parameters: {}", .0.join("; "))]
    Params(Vec<String>),
    #[error("{0}")]
    Setup(String),
    #[error("observe() called without a pending command from next_command()")]
    NoPendingCommand,
    #[error("expected {expected} validation errors (one per training goal), got {got}")]
    ValidationCount { expected: usize, got: usize },
}

/// Joint limits (radians), one [lo, hi] pair per joint.
pub type Limits = Vec<[f64; 2]>;

/// What one observation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The observation was a training sample (false: an evaluation).
    pub sample: bool,
    pub weight: f64,
    pub inserted_prototype: Option<usize>,
    /// A trial's error E(gᵢ) was recorded (goal index, metres).
    pub goal_error: Option<(usize, f64)>,
    /// L samples have been taken since the last epoch end.
    pub epoch_done: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Sample {
    x: Vec<f64>,
    q: Vec<f64>,
    w: f64,
}

/// Largest goal set G: added and demonstrated goals are refused beyond it.
pub const MAX_GOALS: usize = 1000;

/// The whole learner state; serializable (see [`crate::support::persist`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GoalBabbling {
    params: LearningParams,
    limits: Limits,
    /// Training goals G_train (metres), x_home among them.
    goals: Vec<Vec<f64>>,
    home_goal: usize,
    llm: Llm,
    errors: GoalErrors,
    selector: Selector,
    noise: ExplorationNoise,
    rng: Rng,
    // Path state.
    current_goal: Option<usize>,
    path_from: Vec<f64>,
    path_goal: usize,
    path_step: usize,
    path_len: usize,
    // The previous sample (for Eq. 3.4) and the pending command.
    prev_target: Vec<f64>,
    prev_obs: Vec<f64>,
    prev_q: Vec<f64>,
    target: Vec<f64>,
    command: Vec<f64>,
    pending: bool,
    /// Goal whose noise-free evaluation is due next (performance mode).
    evaluate_goal: Option<usize>,
    /// The pending command is that evaluation.
    pending_evaluation: bool,
    replay: Vec<Sample>,
    /// Intrinsic / extrinsic exploration (§4.1 (A)).
    strategy: Strategy,
    /// Record every training step (live and replayed) for a second learner
    /// (the OARBF, §5.2); drained by [`GoalBabbling::drain_sample_log`].
    log_samples: bool,
    /// Goals the selector may pick (`None`: all). Set by a branching
    /// learner ([`crate::discovery::branches`]) to the goals a branch owns; x_home is
    /// always allowed.
    #[serde(default)]
    goal_mask: Option<Vec<bool>>,
    /// Flat records of n + m + 2 values: x, q, w, inserted (1.0 or 0.0).
    #[serde(skip)]
    sample_log: Vec<f64>,
    samples: u64,
    samples_in_epoch: usize,
    epoch: u64,
    #[serde(skip)]
    scratch: Scratch,
    /// The map of the current episode's best validated epoch
    /// ([`Strategy::is_best_of_episode`]); not checkpointed.
    #[serde(skip)]
    episode_best: Option<Box<Llm>>,
    /// Per goal: the epoch its latest error was recorded in ([`NEVER`]).
    /// Empty in state files from before it was kept: every goal then
    /// counts as never measured.
    #[serde(default)]
    measured: Vec<u64>,
    /// The latest epoch end's error per goal, measured or carried over (m).
    #[serde(skip)]
    epoch_errors: Vec<f64>,
    /// The safeguard against a lost run ([`GoalBabbling::guard`]); None:
    /// off.
    guard: Option<Box<guard::Guard>>,
}

impl PartialEq for GoalBabbling {
    fn eq(&self, o: &Self) -> bool {
        self.params == o.params
            && self.limits == o.limits
            && self.goals == o.goals
            && self.llm == o.llm
            && self.errors == o.errors
            && self.selector == o.selector
            && self.noise == o.noise
            && self.rng == o.rng
            && self.current_goal == o.current_goal
            && self.path_step == o.path_step
            && self.replay == o.replay
            && self.strategy == o.strategy
            && self.samples == o.samples
            && self.epoch == o.epoch
            && self.command == o.command
            && self.evaluate_goal == o.evaluate_goal
            && self.pending_evaluation == o.pending_evaluation
            && self.goal_mask == o.goal_mask
            && self.guard == o.guard
    }
}

/// Clamps q to the joint limits in place; non-finite entries go to the
/// middle of their range (never commanded as NaN).
pub fn clamp_to_limits(q: &mut [f64], limits: &[[f64; 2]]) {
    for (v, [lo, hi]) in q.iter_mut().zip(limits) {
        *v = if v.is_finite() {
            v.clamp(*lo, *hi)
        } else {
            0.5 * (lo + hi)
        };
    }
}

impl GoalBabbling {
    /// `x_home` is the observed position at `q_home`; it is added to the goals
    /// if absent (returned flag) — in interest-driven GB x_home is a goal.
    pub fn new(
        params: LearningParams,
        limits: Limits,
        q_home: &[f64],
        x_home: &[f64],
        goals: Vec<Vec<f64>>,
        seed: u64,
    ) -> Result<(Self, bool), BabbleError> {
        let probs = params.problems();
        if !probs.is_empty() {
            return Err(BabbleError::Params(probs));
        }
        let (n, m) = (x_home.len(), q_home.len());
        if limits.len() != m {
            return Err(BabbleError::Setup(format!(
                "{} joint limits for {m} joints",
                limits.len()
            )));
        }
        if let Some(g) = goals.iter().find(|g| g.len() != n) {
            return Err(BabbleError::Setup(format!(
                "goal {g:?} has {} coordinates, expected {n}",
                g.len()
            )));
        }
        let mut goals = goals;
        let home_goal = goals.iter().position(|g| dist(g, x_home) < 1e-9);
        let added = home_goal.is_none();
        let home_goal = home_goal.unwrap_or_else(|| {
            goals.push(x_home.to_vec());
            goals.len() - 1
        });
        let llm = Llm::new(x_home, q_home, params.radius, params.eta)?;
        let mut rng = Rng::seed(seed);
        let max_range = limits.iter().map(|[l, h]| h - l).fold(0.0, f64::max);
        let sigma: Vec<f64> = limits
            .iter()
            .map(|[l, h]| {
                if params.sigma_by_range && max_range > 0.0 {
                    params.sigma * (h - l) / max_range
                } else {
                    params.sigma
                }
            })
            .collect();
        let noise = ExplorationNoise::new(n, sigma, params.kappa, &mut rng);
        let errors = GoalErrors::new(goals.len(), params.window);
        let selector = Selector::new(params.signal, params.lambda, params.alpha);
        let strategy = Strategy::new(goals.len(), params.extrinsic.clone());
        Ok((
            GoalBabbling {
                limits,
                home_goal,
                llm,
                errors,
                selector,
                noise,
                rng,
                current_goal: Some(home_goal),
                path_from: x_home.to_vec(),
                path_goal: home_goal,
                path_step: 0,
                path_len: 0,
                prev_target: x_home.to_vec(),
                prev_obs: x_home.to_vec(),
                prev_q: q_home.to_vec(),
                target: x_home.to_vec(),
                command: q_home.to_vec(),
                pending: false,
                evaluate_goal: None,
                pending_evaluation: false,
                replay: Vec::with_capacity(params.samples_per_epoch),
                strategy,
                log_samples: false,
                goal_mask: None,
                sample_log: Vec::new(),
                samples: 0,
                samples_in_epoch: 0,
                epoch: 0,
                scratch: Scratch::default(),
                episode_best: None,
                measured: vec![NEVER; goals.len()],
                epoch_errors: Vec::new(),
                guard: None,
                goals,
                params,
            },
            added,
        ))
    }

    pub fn params(&self) -> &LearningParams {
        &self.params
    }
    pub fn llm(&self) -> &Llm {
        &self.llm
    }
    pub fn goals(&self) -> &[Vec<f64>] {
        &self.goals
    }
    pub fn home_goal(&self) -> usize {
        self.home_goal
    }
    pub fn errors(&self) -> &GoalErrors {
        &self.errors
    }
    pub fn samples(&self) -> u64 {
        self.samples
    }
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
    pub fn limits(&self) -> &[[f64; 2]] {
        &self.limits
    }

    /// Restarts the learner's random stream (goal choice and exploratory
    /// noise) from `seed`, e.g. after returning to a snapshot, so that the
    /// run does not repeat the path that went wrong.
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Rng::seed(seed);
    }

    /// Turns the training-step log on or off (see `drain_sample_log`).
    pub fn set_sample_log(&mut self, on: bool) {
        self.log_samples = on;
        self.sample_log.clear();
    }

    /// Calls `f(x, q, w, inserted)` for every training step since the last
    /// call (live samples and OEMR replays, in order), then forgets them.
    /// The buffer keeps its capacity: no allocation in steady state.
    pub fn drain_sample_log(&mut self, mut f: impl FnMut(&[f64], &[f64], f64, bool)) {
        let (n, m) = (self.llm.input_dim(), self.llm.output_dim());
        for r in self.sample_log.chunks_exact(n + m + 2) {
            f(&r[..n], &r[n..n + m], r[n + m], r[n + m + 1] != 0.0);
        }
        self.sample_log.clear();
    }

    /// The current per-goal selection scores (interest, or the PMF).
    pub fn scores(&mut self) -> Vec<f64> {
        self.selector.scores(&self.errors).to_vec()
    }

    /// Noise-free estimate Ĝ(x), clamped to the joint limits (radians).
    pub fn estimate_into(
        &self,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        self.llm.predict_into(x, out, s)?;
        clamp_to_limits(out, &self.limits);
        Ok(())
    }

    pub fn estimate(&self, x: &[f64]) -> Result<Vec<f64>, LlmError> {
        let mut out = vec![0.0; self.llm.output_dim()];
        self.estimate_into(x, &mut out, &mut Scratch::default())?;
        Ok(out)
    }

    /// Alg. 1 l. 5–9: the next exploratory command q⁺ₜ = Ĝ(x*ₜ) + Aₜx*ₜ + cₜ,
    /// clamped to the joint limits. Also returns the target x*ₜ.
    pub fn next_command(&mut self) -> &[f64] {
        self.next_command_scaled(1.0)
    }

    /// [`next_command`](Self::next_command) with the exploratory noise
    /// scaled by `s`: q⁺ₜ = Ĝ(x*ₜ) + s·(Aₜx*ₜ + cₜ) (the branching
    /// learner's `sigma_max`).
    pub fn next_command_scaled(&mut self, s: f64) -> &[f64] {
        if let Some(g) = self.evaluate_goal {
            self.llm
                .predict_into(&self.goals[g], &mut self.command, &mut self.scratch)
                .expect("goals are finite and of the task dimension");
            clamp_to_limits(&mut self.command, &self.limits);
            self.pending = true;
            self.pending_evaluation = true;
            return &self.command;
        }
        if self.path_step >= self.path_len {
            let next = match self.strategy.pmf_mut() {
                // Extrinsic phase: Eq. 4.10–4.12.
                Some(pmf) => pmf.select(self.current_goal, &mut self.rng).1,
                None => self.selector.select_among(
                    &self.errors,
                    self.current_goal,
                    self.goal_mask.as_deref(),
                    &mut self.rng,
                ),
            };
            let from = self
                .current_goal
                .map_or_else(|| self.prev_obs.clone(), |g| self.goals[g].clone());
            self.path_len = path::steps_for(
                dist(&from, &self.goals[next]),
                self.params.steps_per_goal,
                self.params.step_length,
            );
            self.path_from = from;
            self.path_goal = next;
            self.path_step = 0;
            self.guard_trial(next);
        }
        self.path_step += 1;
        path::target(
            &self.path_from,
            &self.goals[self.path_goal],
            self.path_step,
            self.path_len,
            &mut self.target,
        );
        // Ĝ is finite for finite targets; a failure here would be a bug.
        self.llm
            .predict_into(&self.target, &mut self.command, &mut self.scratch)
            .expect("targets are finite and of the task dimension");
        self.noise.apply_scaled(&self.target, &mut self.command, s);
        self.noise.step(&mut self.rng);
        clamp_to_limits(&mut self.command, &self.limits);
        self.pending = true;
        self.pending_evaluation = false;
        &self.command
    }

    /// Whether the pending command is a noise-free evaluation of a goal.
    pub fn pending_is_evaluation(&self) -> bool {
        self.pending && self.pending_evaluation
    }

    /// The pending (or last) command q⁺ₜ (radians).
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The target x*ₜ of the pending command.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Alg. 1 l. 10–14 with the observed x⁺ₜ of the pending command: weight
    /// (Eq. 3.4), train (Eq. 3.5), store for OEMR, update E(goal) at a path end.
    pub fn observe(&mut self, x_obs: &[f64]) -> Result<StepOutcome, BabbleError> {
        if !self.pending {
            return Err(BabbleError::NoPendingCommand);
        }
        if x_obs.len() != self.llm.input_dim() || x_obs.iter().any(|v| !v.is_finite()) {
            return Err(LlmError::NonFinite {
                what: "observed position",
                values: x_obs.to_vec(),
            }
            .into());
        }
        self.pending = false;
        if self.pending_evaluation {
            self.pending_evaluation = false;
            let g = self.evaluate_goal.take().expect("evaluation pending");
            let e = dist(x_obs, &self.goals[g]);
            self.record(g, e);
            return Ok(StepOutcome {
                sample: false,
                weight: 0.0,
                inserted_prototype: None,
                goal_error: Some((g, e)),
                epoch_done: false,
            });
        }
        let w = gb_weight(
            &self.target,
            &self.prev_target,
            x_obs,
            &self.prev_obs,
            &self.command,
            &self.prev_q,
            self.params.w_eff_max,
        );
        let out = self.llm.train(x_obs, &self.command, w)?;
        if self.log_samples {
            self.sample_log.extend_from_slice(x_obs);
            self.sample_log.extend_from_slice(&self.command);
            self.sample_log.push(w);
            self.sample_log
                .push(if out.inserted.is_some() { 1.0 } else { 0.0 });
        }
        if self.params.replay && w > 0.0 {
            self.replay.push(Sample {
                x: x_obs.to_vec(),
                q: self.command.clone(),
                w,
            });
        }
        let mut goal_error = None;
        if self.path_step >= self.path_len {
            self.current_goal = Some(self.path_goal);
            match self.params.trial_error {
                TrialError::Exploratory => {
                    let e = dist(x_obs, &self.goals[self.path_goal]);
                    self.record(self.path_goal, e);
                    goal_error = Some((self.path_goal, e));
                }
                TrialError::Performance => self.evaluate_goal = Some(self.path_goal),
            }
        }
        self.prev_target.copy_from_slice(&self.target);
        self.prev_obs.copy_from_slice(x_obs);
        self.prev_q.copy_from_slice(&self.command);
        self.samples += 1;
        self.samples_in_epoch += 1;
        let epoch_done = self.samples_in_epoch >= self.params.samples_per_epoch;
        Ok(StepOutcome {
            sample: true,
            weight: w,
            inserted_prototype: out.inserted,
            goal_error,
            epoch_done,
        })
    }

    /// E(gᵢ) ← `e` (m), measured in this epoch.
    fn record(&mut self, g: usize, e: f64) {
        if !e.is_finite() {
            return;
        }
        self.errors.record(g, e);
        self.measured.resize(self.goals.len(), NEVER);
        self.measured[g] = self.epoch;
    }

    /// The goals to validate at this epoch's end (indices into
    /// [`goals`](Self::goals), ascending), by the scenario's
    /// [`Validation`](crate::goal_babbling::validation::Validation) rule.
    pub fn validation_plan(&mut self, out: &mut Vec<usize>) {
        self.measured.resize(self.goals.len(), NEVER);
        self.params.validation.plan(&self.measured, self.epoch, out);
    }

    /// Per goal, the error the last epoch end worked with (m): measured at
    /// that end, or carried over from the goal's latest trial or
    /// validation; a goal never measured counts at its distance from
    /// x_home (where Ĝ starts). Empty before the first epoch end.
    pub fn epoch_errors(&self) -> &[f64] {
        &self.epoch_errors
    }

    /// Alg. 1 l. 16–17 and §3.5: record the validation errors (one per training
    /// goal, metres; NaN for a goal not validated at this end, see
    /// [`validation_plan`](Self::validation_plan); they update E(gᵢ) and
    /// the FF windows), then OEMR: replay the epoch's samples
    /// `replay_passes` times, in order, and drop them.
    pub fn end_epoch(&mut self, validation_errors: &[f64]) -> Result<(), BabbleError> {
        if validation_errors.len() != self.goals.len() {
            return Err(BabbleError::ValidationCount {
                expected: self.goals.len(),
                got: validation_errors.len(),
            });
        }
        for (g, &e) in validation_errors.iter().enumerate() {
            self.record(g, e);
        }
        let mut filled = std::mem::take(&mut self.epoch_errors);
        filled.clear();
        let home = &self.goals[self.home_goal];
        filled.extend((0..self.goals.len()).map(|g| {
            self.errors
                .latest(g)
                .unwrap_or_else(|| dist(&self.goals[g], home))
        }));
        let validation_errors = &filled[..];
        if self
            .strategy
            .is_best_of_episode(validation_errors, self.epoch)
        {
            match &mut self.episode_best {
                Some(b) => (**b).clone_from(&self.llm),
                None => self.episode_best = Some(Box::new(self.llm.clone())),
            }
        }
        if self.params.replay {
            for _ in 0..self.params.replay_passes {
                for s in &self.replay {
                    let out = self.llm.train(&s.x, &s.q, s.w)?;
                    if self.log_samples {
                        self.sample_log.extend_from_slice(&s.x);
                        self.sample_log.extend_from_slice(&s.q);
                        self.sample_log.push(s.w);
                        self.sample_log
                            .push(if out.inserted.is_some() { 1.0 } else { 0.0 });
                    }
                }
            }
        }
        self.replay.clear();
        self.samples_in_epoch = 0;
        self.epoch += 1;
        self.strategy.end_epoch(&self.goals, &filled, self.epoch);
        self.epoch_errors = filled;
        if self.strategy.take_abandoned() {
            if let Some(best) = self.episode_best.take() {
                self.llm = *best;
            }
        }
        if *self.strategy.mode() == crate::demos::strategy::Mode::Intrinsic {
            self.episode_best = None;
        }
        let errors = std::mem::take(&mut self.epoch_errors);
        self.guard_epoch_end(&errors);
        self.epoch_errors = errors;
        Ok(())
    }
}
