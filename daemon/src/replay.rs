//! Start-up replay: the records logged since the snapshot go through the
//! same session code that produced them, in the same order, so the learner
//! ends where it was. Each observation record carries the command the
//! learner issued before it; replay recomputes that command and compares
//! it bit for bit, so a replay that would diverge (a changed scenario, a
//! non-deterministic build) is caught instead of silently learning garbage.

use crate::journal::Record;
use crate::session::{DemoTry, Session};
use anyhow::{bail, Result};
use babble_robots::motion::{Ledger, MoveKind};

#[derive(Debug, Default, PartialEq)]
pub struct Replayed {
    pub records: usize,
    pub observations: usize,
    pub demos: usize,
    pub goal_edits: usize,
    pub home_requests: usize,
}

/// Records between two looks at `stop`.
const STOP_EVERY: usize = 1024;

/// `stop`: checked every [`STOP_EVERY`] records; a stop ends the replay
/// with [`Stopped`](crate::stop::Stopped) and nothing written (the log is
/// replayed again at the next start).
pub fn replay(sess: &mut Session, records: &[Record], stop: &dyn Fn() -> bool) -> Result<Replayed> {
    let mut r = Replayed::default();
    for (k, rec) in records.iter().enumerate() {
        if k % STOP_EVERY == 0 && stop() {
            return Err(crate::stop::Stopped("during the replay of the sample log").into());
        }
        match rec {
            Record::Observe { q, x } => {
                let (qc, _) = sess.next_command();
                let same = qc.len() == q.len()
                    && qc.iter().zip(q).all(|(a, b)| a.to_bits() == b.to_bits());
                if !same {
                    bail!(
                        "replay diverged at record {k}: the learner now commands {qc:?}, the log says {q:?} \
                         (was the scenario edited since the log was written?); \
                         move the state directory aside, or restore the scenario"
                    );
                }
                if x.len() != sess.gb().llm().input_dim() {
                    bail!(
                        "record {k}: observation of dimension {}, the learner's is {}",
                        x.len(),
                        sess.gb().llm().input_dim()
                    );
                }
                sess.observe(x)
                    .map_err(|e| anyhow::anyhow!("replaying record {k}: {e}"))?;
                r.observations += 1;
            }
            Record::Demo { id, goal } => {
                sess.demo(DemoTry {
                    id: *id,
                    goal: goal.clone(),
                });
                r.demos += 1;
            }
            // Logged before they were applied: one that was refused then
            // is refused again now, identically.
            Record::AddGoal { x } => {
                let _ = sess.add_goal(x);
                r.goal_edits += 1;
            }
            Record::RemoveGoal { index } => {
                let _ = sess.remove_goal(*index as usize);
                r.goal_edits += 1;
            }
            Record::SetHome { name, q } => {
                let _ = sess.request_home(name, q);
                r.home_requests += 1;
            }
            Record::Test => sess.request_test(),
            Record::Unsettled { kind, q } => {
                let Some(kind) = MoveKind::from_index(*kind) else {
                    bail!("record {k}: an unsettled movement of kind {kind}, which this build does not know; move the state directory aside");
                };
                if q.len() != sess.clock_at().len() {
                    bail!(
                        "record {k}: an unsettled movement of {} joints on a {}-joint arm; move the state directory aside",
                        q.len(),
                        sess.clock_at().len()
                    );
                }
                sess.count_try(kind, q);
            }
            Record::Movements {
                counts,
                robot_time_s,
                at,
            } => {
                let mut l = Ledger {
                    robot_time_s: *robot_time_s,
                    ..Ledger::default()
                };
                if counts.len() != l.counts.len() || at.len() != sess.clock_at().len() {
                    bail!(
                        "record {k}: movement counts of {} kinds at a posture of {} joints; this build counts {} kinds of a {}-joint arm; move the state directory aside",
                        counts.len(),
                        at.len(),
                        l.counts.len(),
                        sess.clock_at().len()
                    );
                }
                l.counts.copy_from_slice(counts);
                sess.restore_ledger(l, at);
            }
        }
        r.records += 1;
    }
    // Strategy and branch events were logged when they first happened.
    let _ = sess.gb_mut().take_events();
    let _ = sess.take_branch_events();
    Ok(r)
}
