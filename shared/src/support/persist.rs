//! Learner persistence: a versioned, checksummed envelope around bincode 2.
//!
//! Layout: magic `BABBLE\0\x01` (8 bytes) · format version u32 LE · kind
//! u32 LE · the payload framed by [`crate::support::frame`] with a u64 length
//! (payload length u64 LE · CRC-32 of the payload u32 LE · payload).

use crate::support::frame::{self, FrameError, LenWidth};

use serde::{de::DeserializeOwned, Serialize};
use thiserror::Error;

pub const MAGIC: [u8; 8] = *b"BABBLE\0\x01";
/// Version 2 added the exploration strategy to the learner's state;
/// version 3 the anchors of the branching learner; version 4 the
/// validation plan (every goal, or the stalest share), the epoch each goal
/// was last measured, and the exploration scale (`sigma_max`); version 5
/// the plain learner's guard against a lost run (its snapshot). Files of
/// earlier versions do not decode into this layout and are refused by
/// name.
pub const FORMAT_VERSION: u32 = 5;
/// Magic, version and kind; the frame follows.
const PREAMBLE: usize = 8 + 4 + 4;
const HEADER: usize = PREAMBLE + LenWidth::U64.header();

/// What a file holds, so that one kind is never loaded as another.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    GoalBabbling = 1,
    /// Associative Goal Babbling: solution branches and their OARBF.
    AssociativeGb = 2,
    /// Goal Babbling with branches it opens itself (`[discovery]`).
    BranchingGb = 3,
    /// The same with the OARBF every branch feeds (`[discovery]` and
    /// `[oarbf]`): the learner, then the net.
    BranchingNet = 4,
}

/// The kind recorded in a state file's header, if it has a whole one.
pub fn kind_of(bytes: &[u8]) -> Option<u32> {
    if bytes.len() < HEADER || bytes[..8] != MAGIC {
        return None;
    }
    Some(u32::from_le_bytes(bytes[12..16].try_into().ok()?))
}

#[derive(Debug, Error)]
pub enum PersistError {
    #[error("not a babble state file (bad magic bytes); was it written by babble?")]
    Foreign,
    #[error("file is truncated: {got} bytes, expected at least {expected}")]
    Truncated { got: usize, expected: usize },
    #[error("format version {found} is not supported (this build reads version {FORMAT_VERSION})")]
    Version { found: u32 },
    #[error("this state file (format version {found}) was written by an earlier babble, whose learner has another layout, and cannot be resumed: move it aside and start the learner afresh")]
    Older { found: u32 },
    #[error("file holds state kind {found}, expected {expected}")]
    Kind { found: u32, expected: u32 },
    #[error("checksum mismatch: the file is corrupted")]
    Checksum,
    #[error("payload does not decode: {0}")]
    Decode(String),
    #[error("state does not encode: {0}")]
    Encode(String),
}

pub fn encode<T: Serialize>(kind: Kind, value: &T) -> Result<Vec<u8>, PersistError> {
    let payload = bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| PersistError::Encode(e.to_string()))?;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(kind as u32).to_le_bytes());
    frame::encode(LenWidth::U64, &payload, &mut out);
    Ok(out)
}

pub fn decode<T: DeserializeOwned>(kind: Kind, bytes: &[u8]) -> Result<T, PersistError> {
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return if bytes.len() < 8 && MAGIC.starts_with(bytes) {
            Err(PersistError::Truncated {
                got: bytes.len(),
                expected: HEADER,
            })
        } else {
            Err(PersistError::Foreign)
        };
    }
    if bytes.len() < HEADER {
        return Err(PersistError::Truncated {
            got: bytes.len(),
            expected: HEADER,
        });
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let version = u32_at(8);
    let found = u32_at(12);
    if (2..FORMAT_VERSION).contains(&version) {
        return Err(PersistError::Older { found: version });
    }
    if version != FORMAT_VERSION {
        return Err(PersistError::Version { found: version });
    }
    if found != kind as u32 {
        return Err(PersistError::Kind {
            found,
            expected: kind as u32,
        });
    }
    let payload = match frame::decode(LenWidth::U64, &bytes[PREAMBLE..], u64::MAX) {
        Ok((payload, _)) => payload,
        Err(FrameError::Short { need, .. }) => {
            return Err(PersistError::Truncated {
                got: bytes.len(),
                expected: (PREAMBLE as u64 + need).min(usize::MAX as u64) as usize,
            })
        }
        Err(FrameError::Checksum | FrameError::TooLong { .. }) => {
            return Err(PersistError::Checksum)
        }
    };
    let (v, used) = bincode::serde::decode_from_slice(payload, bincode::config::standard())
        .map_err(|e| PersistError::Decode(e.to_string()))?;
    if used != payload.len() {
        return Err(PersistError::Decode(format!(
            "{} trailing bytes",
            payload.len() - used
        )));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::goal_babbling::learner::GoalBabbling;
    use crate::params::LearningParams;

    fn fk(q: &[f64]) -> Vec<f64> {
        let (a, b) = (q[0], q[0] + q[1]);
        vec![0.5 * a.cos() + 0.5 * b.cos(), 0.5 * a.sin() + 0.5 * b.sin()]
    }

    fn trained() -> GoalBabbling {
        let q_home = [0.3, 1.2];
        let params = LearningParams {
            replay: true,
            samples_per_epoch: 30,
            ..Default::default()
        };
        let goals = vec![vec![0.6, 0.4], vec![0.3, 0.7]];
        let (mut gb, _) = GoalBabbling::new(
            params,
            vec![[-3.0, 3.0], [0.0, 3.0]],
            &q_home,
            &fk(&q_home),
            goals,
            3,
        )
        .unwrap();
        // With a lost-run guard, which the rising errors below set off.
        gb.guard(0.001, 3.0);
        for i in 0..240 {
            let q = gb.next_command().to_vec();
            if gb.observe(&fk(&q)).unwrap().epoch_done {
                let errs = vec![0.01 * i as f64; gb.goals().len()];
                gb.end_epoch(&errs).unwrap();
            }
        }
        assert!(
            gb.guard_counts().0 > 0,
            "the guard returned to its snapshot"
        );
        // Leave a pending command and a partly filled replay buffer.
        gb.next_command();
        gb
    }

    #[test]
    fn round_trip_is_bit_identical_and_continues_identically() {
        let mut a = trained();
        let bytes = encode(Kind::GoalBabbling, &a).unwrap();
        let mut b: GoalBabbling = decode(Kind::GoalBabbling, &bytes).unwrap();
        assert!(a == b);
        for x in [[0.6, 0.4], [0.1, 0.9], [2.0, -2.0]] {
            let (pa, pb) = (a.estimate(&x).unwrap(), b.estimate(&x).unwrap());
            assert_eq!(
                pa.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                pb.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
        // Same future: RNG, noise and path state came along.
        let xa = fk(a.command());
        a.observe(&xa).unwrap();
        b.observe(&xa).unwrap();
        for _ in 0..100 {
            let qa = a.next_command().to_vec();
            let qb = b.next_command().to_vec();
            assert_eq!(qa, qb);
            a.observe(&fk(&qa)).unwrap();
            b.observe(&fk(&qb)).unwrap();
        }
        assert!(a == b);
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let a = trained();
        let bytes = encode(Kind::GoalBabbling, &a).unwrap();
        for cut in [0, 3, 8, 20, HEADER, bytes.len() / 2, bytes.len() - 1] {
            let r = decode::<GoalBabbling>(Kind::GoalBabbling, &bytes[..cut]);
            assert!(
                matches!(r, Err(PersistError::Truncated { .. })),
                "cut {cut}: {r:?}"
            );
        }
        assert!(matches!(
            decode::<GoalBabbling>(Kind::GoalBabbling, b"PK\x03\x04 zip file here, not ours"),
            Err(PersistError::Foreign)
        ));
        let mut flipped = bytes.clone();
        let last = flipped.len() - 5;
        flipped[last] ^= 0x10;
        assert!(matches!(
            decode::<GoalBabbling>(Kind::GoalBabbling, &flipped),
            Err(PersistError::Checksum)
        ));
        let mut v2 = bytes.clone();
        v2[8] = 99;
        assert!(matches!(
            decode::<GoalBabbling>(Kind::GoalBabbling, &v2),
            Err(PersistError::Version { found: 99 })
        ));
        // Earlier versions have another layout and say so.
        for v in 2..FORMAT_VERSION {
            let mut old = bytes.clone();
            old[8] = v as u8;
            let e = decode::<GoalBabbling>(Kind::GoalBabbling, &old).unwrap_err();
            assert!(
                matches!(e, PersistError::Older { found } if found == v),
                "{e:?}"
            );
            assert!(e.to_string().contains("start the learner afresh"), "{e}");
        }
        let mut k = bytes.clone();
        k[12] = 9;
        assert!(matches!(
            decode::<GoalBabbling>(Kind::GoalBabbling, &k),
            Err(PersistError::Kind { .. })
        ));
        // A valid envelope around garbage: a decode error, not a panic.
        let mut junk = encode(Kind::GoalBabbling, &vec![7u8; 40]).unwrap();
        junk.truncate(junk.len());
        assert!(decode::<GoalBabbling>(Kind::GoalBabbling, &junk).is_err());
    }
}
