//! Parameters of the extrinsic scheme and their checks.

use serde::{Deserialize, Serialize};

/// Parameters of the extrinsic scheme (SPEC §3.5). Units: metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtrinsicParams {
    /// Run an extrinsic phase for novel demonstrated goals. Off: a novel
    /// demonstrated goal joins G_train at once and intrinsic learning goes on
    /// (scheme 1 of SPEC §3.7; the ablation of Table 4.4.1).
    pub enabled: bool,
    /// w0 of Eq. 4.12 (> 0).
    pub w0: f64,
    /// wa of Eq. 4.12 (> w0).
    pub wa: f64,
    /// The intrinsic phase's error level is the largest G_train validation
    /// RMSE over its last `baseline_epochs` epochs; the extrinsic phase
    /// switches back to intrinsic when the G_train RMSE exceeds it by more
    /// than `deterioration_tolerance`.
    pub baseline_epochs: usize,
    /// Relative margin over the intrinsic level before the error on G_train
    /// counts as deteriorated (0.1: 10 % worse).
    pub deterioration_tolerance: f64,
    /// An episode (extrinsic plus recovering epochs) ends after this many
    /// epochs even if goals are still novel (they may be unreachable).
    pub max_epochs: u64,
    /// A demonstrated goal closer than this to a goal of G is that goal.
    pub merge_distance_m: f64,
}

impl Default for ExtrinsicParams {
    fn default() -> Self {
        ExtrinsicParams {
            enabled: true,
            w0: 1.0,
            wa: 5.0,
            baseline_epochs: 10,
            deterioration_tolerance: 0.1,
            max_epochs: 1000,
            merge_distance_m: 1e-3,
        }
    }
}

impl ExtrinsicParams {
    /// Every violated constraint, as "key = value: reason".
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if !(self.w0 > 0.0 && self.w0.is_finite()) {
            p.push(format!(
                "extrinsic.w0 = {}: must be a finite number > 0",
                self.w0
            ));
        }
        if !(self.wa > self.w0 && self.wa.is_finite()) {
            p.push(format!(
                "extrinsic.wa = {}: must be finite and > w0 = {} (Eq. 4.12)",
                self.wa, self.w0
            ));
        }
        if !(self.deterioration_tolerance >= 0.0 && self.deterioration_tolerance.is_finite()) {
            p.push(format!(
                "extrinsic.deterioration_tolerance = {}: must be a finite number >= 0",
                self.deterioration_tolerance
            ));
        }
        if self.baseline_epochs == 0 {
            p.push("extrinsic.baseline_epochs = 0: must be >= 1".into());
        }
        if self.max_epochs == 0 {
            p.push("extrinsic.max_epochs = 0: must be >= 1".into());
        }
        if !(self.merge_distance_m >= 0.0 && self.merge_distance_m.is_finite()) {
            p.push(format!(
                "extrinsic.merge_distance_m = {}: must be a finite number >= 0 metres",
                self.merge_distance_m
            ));
        }
        p
    }
}
