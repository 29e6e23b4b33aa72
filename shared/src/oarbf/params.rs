//! Settings of the feedback-loop queries and what one query reports.

use serde::{Deserialize, Serialize};

/// Query settings of the feedback loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QueryParams {
    /// E_th: stop when the driven half is reproduced within this distance
    /// (metres for IK, radians for FK), or when the fed-back half moves by
    /// less than `fixed_point_tol` (normalised units, [−1, 1] over a
    /// joint's range) between iterations. Most IK queries end at the fixed
    /// point (the net's own x̂ of a learned posture rarely reproduces x*
    /// within 1 mm); the loop contracts about 10× per iteration there, so
    /// 10⁻⁴ leaves the answer ~10⁻⁵ of a range from the exact fixed point:
    /// on the 309-unit benchmark net (`sim/examples/oarbf_query.rs`) IK
    /// RMSE 7.334 mm against 7.329 mm at 10⁻⁶ with the seeded start and
    /// retargeting (8.443 / 8.451 mm without retargeting, 4.346 / 4.348 mm
    /// from q_prev itself), 6.6 instead of 9.9 iterations.
    pub e_th: f64,
    pub fixed_point_tol: f64,
    pub max_iterations: usize,
    /// IK start (the choice the previous state makes, §5.1): the loop
    /// starts from the learned posture nearest q_prev among the units
    /// whose task part reaches x* within `seed_window` of the best
    /// (−βx‖x* − cx‖² ≥ best − seed_window), instead of from q_prev
    /// itself. 0 starts from q_prev. Table 5.3.1: consistency 90–94 % →
    /// 100 % in all 10 runs (windows 3–12 alike), docs/results/table-5.3.1.md.
    #[serde(default = "default_seed_window")]
    pub seed_window: f64,
    /// IK: when the loop ends with the net's own x̂ more than
    /// `retarget_above` (metres) from x*, up to this many more loops from
    /// the posture reached, each driven with the previous drive + (x* − x̂),
    /// keeping the answer whose x̂ is nearest x*. 0: off (§5.1's loop).
    #[serde(default = "default_retarget_rounds")]
    pub retarget_rounds: usize,
    #[serde(default = "default_retarget_above")]
    pub retarget_above: f64,
}

fn default_retarget_rounds() -> usize {
    1
}

fn default_retarget_above() -> f64 {
    0.005
}

fn default_seed_window() -> f64 {
    3.0
}

impl Default for QueryParams {
    fn default() -> Self {
        QueryParams {
            e_th: 1e-3,
            fixed_point_tol: 1e-4,
            max_iterations: 200,
            seed_window: default_seed_window(),
            retarget_rounds: default_retarget_rounds(),
            retarget_above: default_retarget_above(),
        }
    }
}

/// One query's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOutcome {
    pub iterations: usize,
    pub converged: bool,
    /// ‖driven − its reconstruction‖ at the end (metres or radians).
    pub residual: f64,
}
