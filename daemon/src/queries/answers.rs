//! The answers the query thread sends and their reasons, each built whole
//! into its fixed-size text.

use super::model::Model;
use babble_protocol::{
    solver, ControlAnswer, DemoVerdict, KinematicsAnswer, Text, MAX_DIM, MAX_JOINTS,
    PROTOCOL_VERSION,
};

pub fn control_answer(status: u32, reason: &str, values: &[f64]) -> ControlAnswer {
    let mut a = ControlAnswer {
        version: PROTOCOL_VERSION,
        status,
        count: values.len().min(MAX_JOINTS) as u32,
        _pad: 0,
        values: [0.0; MAX_JOINTS],
        reason: Text::new(reason),
    };
    a.values[..a.count as usize].copy_from_slice(&values[..a.count as usize]);
    a
}

pub(super) fn kin_answer(status: u32, reason: &str) -> KinematicsAnswer {
    KinematicsAnswer {
        version: PROTOCOL_VERSION,
        status,
        joints: 0,
        dim: 0,
        q: [0.0; MAX_JOINTS],
        x: [f64::NAN; MAX_DIM],
        iterations: 0,
        converged: 0,
        solver: solver::LLM,
        branch: 0,
        outside_learned: 0,
        _pad: 0,
        reason: Text::new(reason),
    }
}

pub fn demo_verdict(kind: u32, error_m: f64, nd: f64, nnd: f64, reason: &str) -> DemoVerdict {
    DemoVerdict {
        version: PROTOCOL_VERSION,
        verdict: kind,
        error_m,
        nd,
        nnd,
        reason: Text::new(reason),
    }
}

/// The reason of a default IK answer the forward check replaced: both
/// distances (m, printed in mm), in one [`Text`] whole.
pub(super) fn observed_reason(distance_m: f64, branch: usize, predicted_m: f64) -> Text {
    Text::new(&format!(
        "the observed posture nearest the target ({:.1} mm away): branch {branch}'s answer was predicted to land {:.1} mm away",
        distance_m * 1e3,
        predicted_m * 1e3
    ))
}

pub(super) fn outside_note(model: &Model, a: &mut KinematicsAnswer, x: &[f64]) {
    if let Some(d) = model.outside_learned(x) {
        a.outside_learned = 1;
        a.reason = Text::new(&format!(
            "target is {:.0} mm from the nearest learned prototype: the answer is an extrapolation",
            d * 1e3
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reasons travel in a 120-byte `Text`: the forward check's keeps both
    /// distances even for the largest branch index and metres-long
    /// distances, and the goal-set refusal is whole.
    #[test]
    fn reasons_fit_whole() {
        assert!(crate::session::FIXED_GOALS.len() <= babble_protocol::TEXT_LEN);
        let t = observed_reason(9.99994, u16::MAX as usize, 9.99994).as_string();
        assert!(
            t.ends_with("branch 65535's answer was predicted to land 9999.9 mm away"),
            "{t}"
        );
        assert!(
            t.starts_with("the observed posture nearest the target (9999.9 mm away)"),
            "{t}"
        );
    }
}
