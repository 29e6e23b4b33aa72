//! `[learning]` and `[extrinsic]`: the learning parameters, defaults for
//! every key left out (babble's `LearningParams`).

use super::file::{DiscoverySection, ExtrinsicSection, LearningSection};
use super::problems::Problems;
use babble::discovery::branches::BranchParams;
use babble::goal_babbling::validation::Validation;
use babble::{LearningParams, Signal};

pub(super) fn params(
    l: &LearningSection,
    x: &ExtrinsicSection,
    p: &mut Problems,
) -> LearningParams {
    let mut learning = LearningParams::default();
    macro_rules! take {
        ($($k:ident),*) => { $( if let Some(v) = l.$k { learning.$k = v; } )* };
    }
    take!(
        eta,
        sigma,
        sigma_by_range,
        kappa,
        radius,
        lambda,
        alpha,
        window,
        steps_per_goal,
        samples_per_epoch,
        replay,
        replay_passes
    );
    macro_rules! take_x {
        ($($k:ident),*) => { $( if let Some(v) = x.$k { learning.extrinsic.$k = v; } )* };
    }
    take_x!(
        enabled,
        w0,
        wa,
        baseline_epochs,
        deterioration_tolerance,
        max_epochs,
        merge_distance_m
    );
    learning.step_length = l.step_length;
    learning.sigma_max = l.sigma_max;
    learning.w_eff_max = l.w_eff_max;
    if let Some(t) = &l.trial_error {
        match babble::params::TrialError::parse(t) {
            Some(te) => learning.trial_error = te,
            None => p.push(format!(
                "learning.trial_error = \"{t}\": expected \"performance\" or \"exploratory\""
            )),
        }
    }
    if let Some(s) = &l.signal {
        match s.parse::<Signal>() {
            Ok(sig) => learning.signal = sig,
            Err(e) => p.push(format!("learning.signal = \"{s}\": {e}")),
        }
    }
    p.extend(learning.problems().into_iter().map(|e| {
        if e.starts_with("extrinsic.") {
            e
        } else {
            format!("learning.{e}")
        }
    }));
    learning
}

/// The lean protocol's defaults: an epoch's end validates the goals not
/// measured (by a trial or a validation) for [`LEAN_STALE_EPOCHS`] epochs,
/// at most [`LEAN_SHARE`] of the goals.
pub const LEAN_SHARE: f64 = 0.1;
pub const LEAN_STALE_EPOCHS: u32 = 10;

/// How the arm's time is spent on measuring, not learning:
/// `learning.protocol`.
/// - `"thesis"`: every goal validated and the test executed every epoch
///   (Algorithm 1; the thesis tables);
/// - `"lean"` (the default): validation by [`Validation::Stale`]
///   (`validation_share`, `stale_epochs`), the test only when asked or
///   every `test_every_epochs`.
///
/// Sets `learning.validation`; returns every how many epochs babbled
/// executes the test goals (`None`: only when asked).
pub(super) fn protocol(
    l: &LearningSection,
    learning: &mut LearningParams,
    p: &mut Problems,
) -> Option<u64> {
    let lean_key = l.validation_share.is_some() || l.stale_epochs.is_some();
    let test_every = match l.protocol.as_deref().unwrap_or("lean") {
        "thesis" => {
            if lean_key {
                p.push("learning.validation_share / stale_epochs: only for protocol = \"lean\" (the thesis protocol validates every goal every epoch)");
            }
            learning.validation = Validation::Every;
            Some(1)
        }
        "lean" => {
            learning.validation = Validation::Stale {
                share: l.validation_share.unwrap_or(LEAN_SHARE),
                stale_epochs: l.stale_epochs.unwrap_or(LEAN_STALE_EPOCHS),
            };
            None
        }
        other => {
            p.push(format!(
                "learning.protocol = \"{other}\": expected \"lean\" or \"thesis\""
            ));
            None
        }
    };
    match l.test_every_epochs {
        Some(0) => {
            p.push("learning.test_every_epochs = 0: must be >= 1 (leave it out to test only when asked)");
            test_every
        }
        Some(n) => Some(n),
        None => test_every,
    }
}

/// `[discovery]`: branch discovery, every key left out from the rule
/// [`BranchParams::for_radius`] applied to the learning radius.
pub(super) fn discovery(d: &DiscoverySection, radius: f64, p: &mut Problems) -> BranchParams {
    let mut b = BranchParams::for_radius(radius);
    macro_rules! take {
        ($($k:ident),*) => { $( if let Some(v) = d.$k { b.$k = v; } )* };
    }
    take!(
        reach_m,
        max_branches,
        patience_epochs,
        blowup_factor,
        memory_cell_m,
        memory_cells
    );
    p.extend(b.problems());
    b
}
