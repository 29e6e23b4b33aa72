//! The answers the query thread sends and their reasons, each built whole
//! into its fixed-size text.

use super::model::Model;
use babble::support::brief;
use babble_protocol::ProtocolError;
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
        a.reason = Text::new(&outside_reason(d));
    }
}

/// A target `d_m` (m) from the nearest learned prototype.
pub(super) fn outside_reason(d_m: f64) -> String {
    format!(
        "target is {} from the nearest learned prototype: the answer is an extrapolation",
        brief::mm(d_m)
    )
}

/// The OARBF's feedback loop did not converge.
pub(super) fn feedback_reason(iterations: u32, residual_m: f64) -> String {
    format!(
        "feedback loop stopped after {iterations} iterations, {} from the target (not converged)",
        brief::mm(residual_m)
    )
}

/// An observed demonstration at `x` (m, as received) that validation refused.
pub(super) fn demo_refused(x: &[f64], e: &ProtocolError) -> String {
    format!("observed demonstration {} rejected: {e}", brief::pos(x))
}

/// A failed `save`: the root cause (the operating system's reason); the
/// log has the whole chain with the file, whose path has no bound.
pub fn save_failed_reason(e: &anyhow::Error) -> String {
    format!(
        "save failed: {}; babbled's log names the file",
        e.root_cause()
    )
}

/// babble's brief event lines go into status texts whole.
const _: () = assert!(babble::support::brief::BRIEF_LEN <= babble_protocol::TEXT_LEN);

#[cfg(test)]
mod tests {
    use super::*;
    use babble_protocol::TEXT_LEN;

    /// `s` fits a reason's `Text` whole.
    fn whole(s: &str) {
        assert!(s.len() <= TEXT_LEN, "{} bytes > {TEXT_LEN}: {s}", s.len());
        assert_eq!(Text::new(s).as_string(), s);
    }

    /// Every reason babbled builds for a `Text` fits it whole, each at its
    /// worst-case values: the largest counts and indices, numbers of every
    /// magnitude, the longest names. (The protocol's own refusals are
    /// checked in babble-protocol, the learner's brief events in babble.)
    #[test]
    fn every_reason_fits_whole_at_its_longest() {
        let huge = [f64::MAX, -f64::MAX, f64::NAN, -5e-324, 9.99994];
        // The forward check's replacement keeps both distances.
        let t = observed_reason(9.99994, u16::MAX as usize, 9.99994).as_string();
        assert!(
            t.ends_with("branch 65535's answer was predicted to land 9999.9 mm away"),
            "{t}"
        );
        assert!(
            t.starts_with("the observed posture nearest the target (9999.9 mm away)"),
            "{t}"
        );
        for &v in &huge {
            whole(&observed_reason(v, u16::MAX as usize, v).as_string());
            whole(&outside_reason(v));
            whole(&feedback_reason(u32::MAX, v));
            whole(&crate::health::stall_reason(v.abs(), u8::MAX));
            let e = ProtocolError::Workspace {
                what: "state position",
                index: MAX_DIM - 1,
                value: v,
                lo: v,
                hi: v,
            };
            whole(&demo_refused(&[v; MAX_DIM], &e));
            whole(&format!(
                "safety: {}",
                crate::safety::SafetyFault::FarBeyond {
                    joint: MAX_JOINTS - 1,
                    value: v,
                    lo: v,
                    hi: v
                }
            ));
            whole(&format!(
                "safety: {}",
                crate::safety::SafetyFault::NonFinite {
                    joint: MAX_JOINTS - 1,
                    value: v
                }
            ));
        }
        whole(&format!(
            "safety: {}",
            crate::safety::SafetyFault::Count {
                got: usize::MAX,
                want: usize::MAX
            }
        ));
        whole(crate::session::FIXED_GOALS);
        whole(crate::realtime::ESTOP_REASON);
        // Branch names are at most 32 bytes (validated); epochs a u64.
        let name = "n".repeat(32);
        for (active, new) in [(false, false), (true, false), (false, true)] {
            whole(&crate::session::home_reason(
                usize::MAX,
                &name,
                active,
                new,
                u64::MAX,
            ));
        }
        // A failed save names its cause, not the (unbounded) path.
        let deep = format!("/{}", "d/".repeat(2000));
        let e = anyhow::Error::new(std::io::Error::from_raw_os_error(28))
            .context(format!("writing {deep}state.bin"));
        let r = save_failed_reason(&e);
        whole(&r);
        assert!(
            r.contains("No space left on device") && !r.contains(&deep),
            "{r}"
        );
    }
}
