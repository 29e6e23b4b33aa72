//! Learning parameters (SPEC §3, §4). Units: metres, radians.

use crate::selection::Signal;
use serde::{Deserialize, Serialize};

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
        if self.window < 2 || self.window % 2 != 0 {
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
        if self.samples_per_epoch == 0 {
            p.push("samples_per_epoch = 0: must be >= 1".into());
        }
        p
    }
}
