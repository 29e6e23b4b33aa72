//! Faults injected into the learner's commands, for the tests that prove
//! the safety layers catch them.

use anyhow::{anyhow, Result};

/// Fault injection for the safety-layer test (`--fault-learner`): what a
/// broken learner might output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnerFault {
    /// Every command scaled by 1000 (far beyond the joint limits).
    Explode,
    /// Joint 1 of every command 0.2 rad beyond its upper limit (what
    /// exploration near a limit produces).
    Beyond,
    /// A NaN in joint 0 once the learner has taken this many samples.
    NanAfter(u64),
}

impl LearnerFault {
    pub fn parse(s: &str) -> Result<LearnerFault> {
        match s.split_once(':') {
            None if s == "explode" => Ok(LearnerFault::Explode),
            None if s == "beyond" => Ok(LearnerFault::Beyond),
            Some(("nan", n)) => n
                .parse()
                .map(LearnerFault::NanAfter)
                .map_err(|_| anyhow!("--fault-learner nan:N needs a sample count, got {n:?}")),
            _ => Err(anyhow!(
                "--fault-learner {s:?}: expected explode, beyond or nan:N"
            )),
        }
    }

    pub(super) fn apply(self, q: &mut [f64], samples: u64, limits: &[[f64; 2]]) {
        match self {
            LearnerFault::Beyond => q[1] = limits[1][1] + 0.2,
            LearnerFault::Explode => q.iter_mut().for_each(|v| *v *= 1e3),
            LearnerFault::NanAfter(n) if samples >= n => q[0] = f64::NAN,
            LearnerFault::NanAfter(_) => {}
        }
    }
}
