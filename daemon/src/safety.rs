//! The last check before the robot, after the learner: every joint command
//! babbled sends passes through here. A non-finite value is never sent (the
//! daemon holds and says why); a value beyond a joint limit is clamped into
//! it; in real time, the step between consecutive set-points is clamped to
//! the joint's velocity limit × the loop period. The robot side checks
//! again (babble-sim, the Baxter adapter): two independent layers.
//!
//! Allocation-free (the control loop calls it); positions in radians.

use babble_protocol::reason::Num;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum SafetyFault {
    #[error("the learner produced a non-finite command (joint {joint}: {}); holding, nothing was sent — `resume` retries the same command, restarting from the checkpoint discards it", Num(*.value))]
    NonFinite { joint: usize, value: f64 },
    #[error("the learner produced a command for {got} joints, the robot has {want}; holding")]
    Count { got: usize, want: usize },
    #[error("the learner's command for joint {joint} ({} rad) lies far beyond its limits [{}, {}] (more than the joint's whole range): the learner is broken, holding — nothing was sent", Num(*.value), Num(*.lo), Num(*.hi))]
    FarBeyond {
        joint: usize,
        value: f64,
        lo: f64,
        hi: f64,
    },
}

/// Clamps `q` into `limits` in place. Errors (and changes nothing) if any
/// value is not finite, lies beyond a limit by more than the joint's whole
/// range (no exploration noise does that: the learner is broken), or the
/// count is wrong; otherwise returns how many joints were clamped
/// (exploration near a limit overshoots it routinely).
pub fn clamp_to_limits(q: &mut [f64], limits: &[[f64; 2]]) -> Result<u32, SafetyFault> {
    if q.len() != limits.len() {
        return Err(SafetyFault::Count {
            got: q.len(),
            want: limits.len(),
        });
    }
    if let Some(joint) = q.iter().position(|v| !v.is_finite()) {
        return Err(SafetyFault::NonFinite {
            joint,
            value: q[joint],
        });
    }
    for (joint, (v, [lo, hi])) in q.iter().zip(limits).enumerate() {
        let range = hi - lo;
        if *v < lo - range || *v > hi + range {
            return Err(SafetyFault::FarBeyond {
                joint,
                value: *v,
                lo: *lo,
                hi: *hi,
            });
        }
    }
    let mut clamped = 0;
    for (v, [lo, hi]) in q.iter_mut().zip(limits) {
        let c = v.clamp(*lo, *hi);
        if c != *v {
            *v = c;
            clamped += 1;
        }
    }
    Ok(clamped)
}

/// Real time: limits the step from `prev` (the last set-point sent) to `q`
/// to `max_step[j]` (velocity limit × period, rad) per joint, in place.
/// Returns how many joints were slowed. Both must already be finite.
pub fn clamp_step(q: &mut [f64], prev: &[f64], max_step: &[f64]) -> u32 {
    let mut clamped = 0;
    for ((v, p), s) in q.iter_mut().zip(prev).zip(max_step) {
        // A hair of slack: the planner's own set-points reach the limit
        // exactly and must not be counted.
        if (*v - p).abs() > s * (1.0 + 1e-9) {
            *v = v.clamp(p - s, p + s);
            clamped += 1;
        }
    }
    clamped
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: [[f64; 2]; 3] = [[-1.0, 1.0], [0.0, 2.0], [-0.5, 0.5]];

    #[test]
    fn within_limits_is_untouched_beyond_is_clamped() {
        let mut q = [0.3, 1.0, -0.5];
        assert_eq!(clamp_to_limits(&mut q, &L), Ok(0));
        assert_eq!(q, [0.3, 1.0, -0.5]);
        let mut q = [2.9, -1.5, 0.2];
        assert_eq!(clamp_to_limits(&mut q, &L), Ok(2));
        assert_eq!(q, [1.0, 0.0, 0.2]);
        // Beyond by more than the range: refused, nothing changed.
        for bad in [
            [3.1, 0.0, 0.0],
            [0.0, -2.01, 0.0],
            [1e6, 0.0, 0.0],
            [0.0, 0.0, f64::MIN],
        ] {
            let mut q = bad;
            let e = clamp_to_limits(&mut q, &L).unwrap_err();
            assert!(matches!(e, SafetyFault::FarBeyond { .. }), "{bad:?}");
            assert_eq!(q, bad);
        }
    }

    #[test]
    fn non_finite_or_wrong_count_is_refused_and_nothing_changes() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut q = [5.0, bad, 0.0];
            let e = clamp_to_limits(&mut q, &L).unwrap_err();
            assert!(matches!(e, SafetyFault::NonFinite { joint: 1, .. }));
            assert_eq!(q[0], 5.0, "nothing clamped on refusal");
        }
        let mut q = [0.0; 2];
        assert_eq!(
            clamp_to_limits(&mut q, &L),
            Err(SafetyFault::Count { got: 2, want: 3 })
        );
    }

    #[test]
    fn steps_are_limited_per_joint() {
        let prev = [0.0, 1.0, 0.0];
        let step = [0.01, 0.02, 0.5];
        let mut q = [0.5, 0.99, -0.2];
        assert_eq!(clamp_step(&mut q, &prev, &step), 1);
        assert_eq!(q, [0.01, 0.99, -0.2]);
        let mut q = [-0.01, 1.02, 0.5];
        assert_eq!(clamp_step(&mut q, &prev, &step), 0, "exactly at the limit");
    }

    proptest::proptest! {
        #[test]
        fn accepted_commands_always_lie_within_the_limits(
            raw in proptest::collection::vec(proptest::num::f64::ANY, 3),
        ) {
            let mut q = raw.clone();
            match clamp_to_limits(&mut q, &L) {
                Ok(_) => {
                    for (v, [lo, hi]) in q.iter().zip(&L) {
                        proptest::prop_assert!(v >= lo && v <= hi);
                    }
                }
                Err(_) => {
                    let broken = raw.iter().zip(&L).any(|(v, [lo, hi])| {
                        !v.is_finite() || *v < lo - (hi - lo) || *v > hi + (hi - lo)
                    });
                    proptest::prop_assert!(broken, "refused {:?}", raw);
                }
            }
        }
    }
}
