//! The scenario file as written: TOML sections, every key optional where
//! a default exists. Unknown keys are errors, so a misspelt key is never
//! silently ignored. Checking and defaults are in the sibling modules.

use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) name: String,
    #[serde(default = "default_seed")]
    pub(super) seed: u64,
    pub(super) robot: RobotSection,
    pub(super) goals: GoalsSection,
    #[serde(default)]
    pub(super) learning: LearningSection,
    /// Goals a human demonstrates, as the robot's perception observes them.
    #[serde(default)]
    pub(super) demos: Vec<DemoSection>,
    /// Learning from demonstrated goals (§4.2–4.3).
    #[serde(default)]
    pub(super) extrinsic: ExtrinsicSection,
    /// The Online Associative RBF network (§5.1–5.2).
    pub(super) oarbf: Option<OarbfSection>,
    /// Solution branches: home postures explored one after the other.
    #[serde(default)]
    pub(super) branches: Vec<BranchSection>,
    /// Branches the learner opens itself over a whole reachable region.
    pub(super) discovery: Option<DiscoverySection>,
}

/// Every key defaults to `BranchParams::for_radius(learning.radius)`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct DiscoverySection {
    pub(super) reach_m: Option<f64>,
    pub(super) max_branches: Option<usize>,
    pub(super) patience_epochs: Option<u32>,
    pub(super) blowup_factor: Option<f64>,
    pub(super) memory_cell_m: Option<f64>,
    pub(super) memory_cells: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct OarbfSection {
    pub(super) beta_x: f64,
    pub(super) beta_q: Option<f64>,
    pub(super) e_th: Option<f64>,
    pub(super) fixed_point_tol: Option<f64>,
    pub(super) seed_window: Option<f64>,
    pub(super) retarget_rounds: Option<usize>,
    pub(super) retarget_above: Option<f64>,
    pub(super) max_iterations: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BranchSection {
    pub(super) name: String,
    /// Home posture (rad).
    pub(super) home: Vec<f64>,
    /// Epochs explored from this home before the next branch takes over.
    pub(super) epochs: u64,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct ExtrinsicSection {
    pub(super) enabled: Option<bool>,
    pub(super) w0: Option<f64>,
    pub(super) wa: Option<f64>,
    pub(super) baseline_epochs: Option<usize>,
    pub(super) deterioration_tolerance: Option<f64>,
    pub(super) max_epochs: Option<u64>,
    pub(super) merge_distance_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DemoSection {
    /// Position (m).
    pub(super) goal: Vec<f64>,
    /// Observed once the daemon has finished this many epochs.
    pub(super) epoch: u64,
}

pub(super) fn default_seed() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RobotSection {
    pub(super) kind: String,
    /// `kind = "urdf"`: the URDF file, relative to the scenario file.
    pub(super) urdf: Option<String>,
    /// `kind = "urdf"`: the chain's base link.
    pub(super) base: Option<String>,
    pub(super) links: Option<Vec<f64>>,
    /// The chain's tip link. Baxter: "left_gripper" (default) or "left_hand".
    pub(super) tip: Option<String>,
    pub(super) joint_limits: Option<Vec<Vec<f64>>>,
    pub(super) home: Vec<f64>,
    /// Std of Gaussian observation noise per coordinate (metres).
    #[serde(default)]
    pub(super) noise_m: f64,
    /// Joint velocity limits (rad/s), one per joint; default 1.0 each.
    pub(super) max_velocity: Option<Vec<f64>>,
    /// Real time: every motion to a new target takes at least this long
    /// (s); the thesis's Baxter took ~3 s per sample through MoveIt.
    #[serde(default)]
    pub(super) motion_time_s: f64,
    /// Axis-aligned workspace bounds (m), one [low, high] per coordinate;
    /// default ± the arm's reach.
    pub(super) workspace: Option<Vec<Vec<f64>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GoalsSection {
    pub(super) train: Vec<Vec<f64>>,
    #[serde(default)]
    pub(super) test: Vec<Vec<f64>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct LearningSection {
    pub(super) eta: Option<f64>,
    pub(super) sigma: Option<f64>,
    pub(super) sigma_by_range: Option<bool>,
    pub(super) sigma_max: Option<f64>,
    pub(super) kappa: Option<f64>,
    pub(super) radius: Option<f64>,
    pub(super) lambda: Option<f64>,
    pub(super) alpha: Option<f64>,
    pub(super) window: Option<usize>,
    pub(super) steps_per_goal: Option<usize>,
    pub(super) step_length: Option<f64>,
    pub(super) samples_per_epoch: Option<usize>,
    pub(super) replay: Option<bool>,
    pub(super) replay_passes: Option<usize>,
    pub(super) signal: Option<String>,
    pub(super) trial_error: Option<String>,
    pub(super) w_eff_max: Option<f64>,
    pub(super) protocol: Option<String>,
    pub(super) validation_share: Option<f64>,
    pub(super) stale_epochs: Option<u32>,
    pub(super) test_every_epochs: Option<u64>,
}
