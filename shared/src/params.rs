//! Learning parameters (SPEC §3, §4). Units: metres, radians.

use crate::demos::strategy::ExtrinsicParams;
use crate::goal_babbling::selection::Signal;
use crate::goal_babbling::validation::Validation;
use serde::{Deserialize, Serialize};

/// How E(gᵢ) is measured after a trial toward gᵢ (SPEC §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrialError {
    /// Distance of the last exploratory (noisy) sample of the path to gᵢ.
    Exploratory,
    /// Performance error: after the path, the noise-free estimate Ĝ(gᵢ) is
    /// executed once (not trained on, not counted as a sample) and its
    /// distance to gᵢ recorded — as the TU Braunschweig reference `pygb` does.
    Performance,
}

impl TrialError {
    pub fn name(self) -> &'static str {
        match self {
            TrialError::Exploratory => "exploratory",
            TrialError::Performance => "performance",
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        [TrialError::Exploratory, TrialError::Performance]
            .into_iter()
            .find(|t| t.name() == s)
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearningParams {
    /// η, learning rate of the LLM gradient step (Eq. 3.5).
    pub eta: f64,
    /// σ, exploratory-noise std (radians; radians per metre for A).
    pub sigma: f64,
    /// Scale σ per joint by (joint range / largest range) (SPEC §3.2 choice).
    pub sigma_by_range: bool,
    /// κ: σΔ = κσ, random-walk step of the exploratory noise.
    pub kappa: f64,
    /// r, LLM radius (metres).
    pub radius: f64,
    /// λ of Eq. 3.3.
    pub lambda: f64,
    /// α of Eq. 4.14.
    pub alpha: f64,
    /// n of Eq. 3.2 (even).
    pub window: usize,
    /// N, intermediate targets per goal.
    pub steps_per_goal: usize,
    /// If set, N = ceil(distance / step_length) instead of `steps_per_goal`.
    pub step_length: Option<f64>,
    /// L, samples per epoch.
    pub samples_per_epoch: usize,
    /// OEMR after every epoch (§3.5).
    pub replay: bool,
    /// Replay passes over the epoch's buffer.
    pub replay_passes: usize,
    pub signal: Signal,
    /// How a trial's error E(gᵢ) is measured.
    pub trial_error: TrialError,
    /// Upper bound on wᵉᶠᶠ (m/rad); `None` = unbounded as in Eq. 3.4.
    /// The reference implementation `pygb` uses 1.
    pub w_eff_max: Option<f64>,
    /// Learning from demonstrated goals (§4.2–4.3).
    pub extrinsic: ExtrinsicParams,
    /// Which goals an epoch's end validates (state files from before this
    /// key validated every goal).
    #[serde(default)]
    pub validation: Validation,
    /// Branch discovery only: exploration that shrinks as the goal set is
    /// learned. Every sample's noise is scaled by 2·RMS / r within
    /// [1, σ_max / σ], where RMS is over the goals of every goal's best
    /// error over the branches (m) and r the LLM radius
    /// ([`crate::discovery::branches::BranchingGb`]). `None`: σ throughout
    /// (the thesis). Radians.
    pub sigma_max: Option<f64>,
}

impl Default for LearningParams {
    fn default() -> Self {
        LearningParams {
            eta: 0.1,
            sigma: 0.05,
            sigma_by_range: false,
            kappa: 0.1,
            radius: 0.1,
            lambda: 0.5,
            alpha: 4.0,
            window: 4,
            steps_per_goal: 5,
            step_length: None,
            samples_per_epoch: 100,
            replay: false,
            replay_passes: 1,
            signal: Signal::Interest,
            trial_error: TrialError::Performance,
            w_eff_max: None,
            extrinsic: ExtrinsicParams::default(),
            validation: Validation::Every,
            sigma_max: None,
        }
    }
}

impl LearningParams {
    /// Every violated constraint, as "key = value: reason".
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        let mut pos = |k: &str, v: f64| {
            if !(v > 0.0 && v.is_finite()) {
                p.push(format!("{k} = {v}: must be a finite number > 0"));
            }
        };
        pos("eta", self.eta);
        pos("sigma", self.sigma);
        pos("radius", self.radius);
        if !(self.kappa >= 0.0 && self.kappa.is_finite()) {
            p.push(format!(
                "kappa = {}: must be a finite number >= 0",
                self.kappa
            ));
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            p.push(format!("lambda = {}: must lie in [0, 1]", self.lambda));
        }
        if !self.alpha.is_finite() {
            p.push(format!("alpha = {}: must be finite", self.alpha));
        }
        if self.window < 2 || !self.window.is_multiple_of(2) {
            p.push(format!("window = {}: must be even and >= 2", self.window));
        }
        if self.steps_per_goal == 0 {
            p.push("steps_per_goal = 0: must be >= 1".into());
        }
        if let Some(s) = self.step_length {
            if !(s > 0.0 && s.is_finite()) {
                p.push(format!("step_length = {s}: must be a finite number > 0"));
            }
        }
        if let Some(w) = self.w_eff_max {
            if !(w > 0.0 && w.is_finite()) {
                p.push(format!("w_eff_max = {w}: must be a finite number > 0"));
            }
        }
        if let Some(s) = self.sigma_max {
            if !(s >= self.sigma && s.is_finite()) {
                p.push(format!(
                    "sigma_max = {s}: must be a finite number >= sigma ({})",
                    self.sigma
                ));
            }
        }
        if self.samples_per_epoch == 0 {
            p.push("samples_per_epoch = 0: must be >= 1".into());
        }
        p.extend(self.validation.problems());
        p.extend(self.extrinsic.problems());
        p
    }
}
