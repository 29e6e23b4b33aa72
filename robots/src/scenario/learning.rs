//! `[learning]` and `[extrinsic]`: the learning parameters, defaults for
//! every key left out (babble's `LearningParams`).

use super::file::{DiscoverySection, ExtrinsicSection, LearningSection};
use super::problems::Problems;
use babble::discovery::branches::BranchParams;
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
