//! A movement that never settled (real time: the arm was not within
//! `settle_tol_rad` of its target when the settle timeout ran out) is not
//! a sample. Its posture and tip may be of a moving, obstructed or sagging
//! arm, so the learner never sees it. The movement is counted (the arm
//! made it) and logged, and the same command is tried again, up to
//! [`SETTLE_TRIES`] times in a row; then babbled holds with the reason
//! until `resume`, which starts three more tries of the same command.

use super::Daemon;
use crate::journal::Record;
use anyhow::Result;
use babble_protocol::reason::Num;

/// Tries of one command before babbled holds.
pub const SETTLE_TRIES: u32 = 3;

/// The hold reason after [`SETTLE_TRIES`] unsettled tries (fits a
/// `Text` at its worst values: tested).
pub fn unsettled_reason(tries: u32, joint: usize, error_rad: f64, tol_rad: f64) -> String {
    format!(
        "the arm did not settle on its target in {tries} tries (joint {joint} {} rad off, settle_tol_rad {}); nothing learned from them: check the controller, load or obstacles, then `babblectl resume`",
        Num(error_rad),
        Num(tol_rad)
    )
}

impl Daemon {
    /// The command under way ended unsettled: `q` (rad) is where the arm
    /// stood, `target` what it was sent, `mode` its `protocol::mode`, `tol`
    /// the settle tolerance (rad). Logs and counts the try, and queues the
    /// same command again, or holds after [`SETTLE_TRIES`]. Returns true
    /// when the daemon should stop (--max-movements reached).
    pub fn unsettled(&mut self, q: &[f64], target: &[f64], mode: u32, tol: f64) -> Result<bool> {
        let (joint, error) = q
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .enumerate()
            .fold((0, 0.0), |m, (j, e)| if e > m.1 { (j, e) } else { m });
        // Write-ahead: the log holds the try before the ledger counts it.
        let (kind, commanded) = self.sess.unsettled();
        self.store.log(&Record::Unsettled {
            kind: kind as u32,
            q: commanded.clone(),
        })?;
        self.sess.count_try(kind, &commanded);
        self.unsettled_tries += 1;
        let tries = self.unsettled_tries;
        let next = if tries >= SETTLE_TRIES {
            "holding"
        } else {
            "trying again"
        };
        tracing::warn!(
            tries,
            joint,
            error_rad = error,
            kind = kind.name(),
            "the arm did not settle on its target (settle timeout); not learned from, {next}"
        );
        self.unsent = Some((target.to_vec(), mode));
        if tries >= SETTLE_TRIES {
            let why = unsettled_reason(tries, joint, error, tol);
            tracing::error!("{why}");
            self.safety_fault = Some(why);
            self.unsettled_tries = 0;
            self.publish_status(self.mode());
        }
        let moved = self.sess.ledger.total();
        Ok(self.max_movements.is_some_and(|m| moved >= m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use babble_protocol::{Text, MAX_JOINTS, TEXT_LEN};

    #[test]
    fn the_hold_reason_fits_whole_at_its_worst() {
        let r = unsettled_reason(u32::MAX, MAX_JOINTS - 1, -1.234_567_890_123e-300, f64::MAX);
        assert!(r.len() <= TEXT_LEN, "{} bytes: {r}", r.len());
        assert_eq!(Text::new(&r).as_string(), r);
        let r = unsettled_reason(3, 0, 0.05, 0.002);
        assert!(
            r.contains("3 tries") && r.contains("joint 0") && r.contains("resume"),
            "{r}"
        );
    }
}
