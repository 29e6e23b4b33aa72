//! The append-only log of everything that changed the learner since its
//! last snapshot: each observation (with the command that produced it, to
//! check the replay), each queued demonstration and each goal edit.
//! Written ahead: a record is appended before the learner applies it, so a
//! crash loses at most the sample whose state had not arrived yet.
//!
//! File layout: magic `BABBLOG\0` · version u32 LE · base generation u64 LE
//! (the snapshot this log continues) · CRC-32 of those 20 bytes u32 LE;
//! then records, each framed by `babble::support::frame` with a u32 length
//! (payload length u32 LE · CRC-32 of the payload u32 LE · payload, bincode
//! 2 with the standard config). Reading stops at the first record
//! that is short or fails its checksum: a crash mid-write leaves a partial
//! last record, which is dropped (and cut off before appending again).

use babble::support::frame::{self, LenWidth};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use thiserror::Error;

/// When appended records are fsynced: as soon as `every` records are
/// unsynced, or when the last fsync is `interval` old (checked on append
/// and by [`Journal::sync_if_due`]). A power cut loses at most that; a
/// process crash loses nothing written (the page cache survives it). With
/// a robot's seconds per sample every record is fsynced as it is written;
/// a lockstep sim run writes thousands per second and syncs in groups.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyncPolicy {
    pub every: u32,
    pub interval: Duration,
}

impl SyncPolicy {
    pub const EVERY_RECORD: SyncPolicy = SyncPolicy {
        every: 1,
        interval: Duration::ZERO,
    };
}

pub const MAGIC: [u8; 8] = *b"BABBLOG\0";
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 8 + 4;
/// No record is larger (a demo goal or an observation is < 300 bytes).
const MAX_RECORD: u64 = 1 << 20;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Record {
    /// The robot observed `x` (m) after the learner commanded `q` (rad).
    Observe {
        q: Vec<f64>,
        x: Vec<f64>,
    },
    /// A demonstrated goal was queued for its try.
    Demo {
        id: u64,
        goal: Vec<f64>,
    },
    /// A goal was added (m) / removed through `control`.
    AddGoal {
        x: Vec<f64>,
    },
    RemoveGoal {
        index: u32,
    },
    /// A client asked for the solution branch of home posture `q` (rad),
    /// named `name` (may be empty).
    SetHome {
        name: String,
        q: Vec<f64>,
    },
    /// A client asked for the test goals at this epoch's end.
    Test,
    /// The movements made before this log's snapshot (by kind, as
    /// `babble_robots::motion::Ledger::counts`), their robot time (s), and
    /// where the arm was last sent (rad): the first record after each
    /// snapshot.
    Movements {
        counts: Vec<u64>,
        robot_time_s: f64,
        at: Vec<f64>,
    },
    /// The arm did not settle on `q` (rad), a movement of kind `kind`
    /// (index into `babble_robots::motion::MOVE_KINDS`): counted, not
    /// learned from; the same command is tried again.
    Unsettled {
        kind: u32,
        q: Vec<f64>,
    },
}

#[derive(Debug, Error)]
pub enum JournalError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a babble sample log (bad magic or header checksum)")]
    Foreign { path: PathBuf },
    #[error("{path}: log version {found} is not supported (this build reads {VERSION})")]
    Version { path: PathBuf, found: u32 },
    #[error("a record does not encode: {0}")]
    Encode(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> JournalError + '_ {
    move |source| JournalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn header(base_gen: u64) -> [u8; HEADER] {
    let mut h = [0u8; HEADER];
    h[..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&VERSION.to_le_bytes());
    h[12..20].copy_from_slice(&base_gen.to_le_bytes());
    let crc = crc32fast::hash(&h[..20]);
    h[20..24].copy_from_slice(&crc.to_le_bytes());
    h
}

/// A log as read back.
#[derive(Debug)]
pub struct ReadLog {
    pub base_gen: u64,
    pub records: Vec<Record>,
    /// Bytes up to the end of the last good record.
    pub valid_len: u64,
    /// Bytes after it (a partial or corrupted tail), dropped.
    pub dropped_bytes: u64,
}

pub fn read(path: &Path) -> Result<ReadLog, JournalError> {
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(io(path))?;
    if bytes.len() < HEADER {
        // A crash while creating the file: nothing was logged in it yet.
        if MAGIC.starts_with(&bytes[..bytes.len().min(8)]) {
            return Ok(ReadLog {
                base_gen: u64::MAX,
                records: Vec::new(),
                valid_len: 0,
                dropped_bytes: bytes.len() as u64,
            });
        }
        return Err(JournalError::Foreign {
            path: path.to_path_buf(),
        });
    }
    let crc = u32::from_le_bytes(bytes[20..24].try_into().unwrap());
    if bytes[..8] != MAGIC || crc32fast::hash(&bytes[..20]) != crc {
        return Err(JournalError::Foreign {
            path: path.to_path_buf(),
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(JournalError::Version {
            path: path.to_path_buf(),
            found: version,
        });
    }
    let base_gen = u64::from_le_bytes(bytes[12..20].try_into().unwrap());
    let mut at = HEADER;
    let mut records = Vec::new();
    while let Ok((payload, used)) = frame::decode(LenWidth::U32, &bytes[at..], MAX_RECORD) {
        let end = at + used;
        match bincode::serde::decode_from_slice::<Record, _>(payload, bincode::config::standard()) {
            Ok((r, n)) if n == payload.len() => records.push(r),
            _ => break,
        }
        at = end;
    }
    Ok(ReadLog {
        base_gen,
        records,
        valid_len: at as u64,
        dropped_bytes: (bytes.len() - at) as u64,
    })
}

/// The log being appended to.
pub struct Journal {
    file: File,
    path: PathBuf,
    policy: SyncPolicy,
    unsynced: u32,
    last_sync: Instant,
    buf: Vec<u8>,
}

impl Journal {
    /// A new, empty log continuing snapshot `base_gen` (file and directory
    /// fsynced before it is used).
    pub fn create(path: &Path, base_gen: u64, policy: SyncPolicy) -> Result<Journal, JournalError> {
        let mut file = File::create(path).map_err(io(path))?;
        file.write_all(&header(base_gen)).map_err(io(path))?;
        file.sync_all().map_err(io(path))?;
        if let Some(dir) = path.parent() {
            File::open(dir)
                .and_then(|d| d.sync_all())
                .map_err(io(dir))?;
        }
        Ok(Self::with(file, path, policy))
    }

    /// Continues an existing log after its last good record (a dropped
    /// tail is cut off first).
    pub fn append_to(
        path: &Path,
        valid_len: u64,
        policy: SyncPolicy,
    ) -> Result<Journal, JournalError> {
        let mut file = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io(path))?;
        file.set_len(valid_len).map_err(io(path))?;
        file.seek(SeekFrom::End(0)).map_err(io(path))?;
        file.sync_all().map_err(io(path))?;
        Ok(Self::with(file, path, policy))
    }

    fn with(file: File, path: &Path, policy: SyncPolicy) -> Journal {
        Journal {
            file,
            path: path.to_path_buf(),
            policy: SyncPolicy {
                every: policy.every.max(1),
                ..policy
            },
            unsynced: 0,
            last_sync: Instant::now(),
            buf: Vec::with_capacity(512),
        }
    }

    /// Appends one record with a single write(2) (so a kill leaves either
    /// all of it or a detectable partial tail), fsynced per the policy.
    pub fn append(&mut self, r: &Record) -> Result<(), JournalError> {
        let payload = bincode::serde::encode_to_vec(r, bincode::config::standard())
            .map_err(|e| JournalError::Encode(e.to_string()))?;
        self.buf.clear();
        frame::encode(LenWidth::U32, &payload, &mut self.buf);
        self.file.write_all(&self.buf).map_err(io(&self.path))?;
        self.unsynced += 1;
        if self.unsynced >= self.policy.every || self.last_sync.elapsed() >= self.policy.interval {
            self.sync()?;
        }
        Ok(())
    }

    /// Records written but not yet fsynced.
    #[cfg(test)]
    pub fn unsynced(&self) -> u32 {
        self.unsynced
    }

    /// The time bound of the policy, for callers that go idle with records
    /// unsynced (the daemon calls it on every tick).
    pub fn sync_if_due(&mut self) -> Result<(), JournalError> {
        if self.unsynced > 0 && self.last_sync.elapsed() >= self.policy.interval {
            self.sync()?;
        }
        Ok(())
    }

    pub fn sync(&mut self) -> Result<(), JournalError> {
        if self.unsynced > 0 {
            self.file.sync_data().map_err(io(&self.path))?;
            self.unsynced = 0;
        }
        self.last_sync = Instant::now();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("babble-journal-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn sample(i: usize) -> Record {
        Record::Observe {
            q: vec![i as f64, -0.5],
            x: vec![0.1 * i as f64, f64::MIN_POSITIVE],
        }
    }

    #[test]
    fn records_round_trip_and_appending_continues() {
        let d = tmp("rt");
        let p = d.join("samples.1.log");
        let mut j = Journal::create(&p, 7, SyncPolicy::EVERY_RECORD).unwrap();
        let mut want = vec![
            sample(0),
            Record::Demo {
                id: 3,
                goal: vec![0.2, 0.3],
            },
            Record::AddGoal { x: vec![0.0, 0.9] },
            Record::RemoveGoal { index: 4 },
            Record::Unsettled {
                kind: 2,
                q: vec![0.1, -0.2],
            },
        ];
        for r in &want {
            j.append(r).unwrap();
        }
        drop(j);
        let l = read(&p).unwrap();
        assert_eq!((l.base_gen, l.dropped_bytes), (7, 0));
        assert_eq!(l.records, want);
        let mut j = Journal::append_to(&p, l.valid_len, SyncPolicy::EVERY_RECORD).unwrap();
        j.append(&sample(9)).unwrap();
        want.push(sample(9));
        assert_eq!(read(&p).unwrap().records, want);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_truncated_tail_is_dropped_at_every_cut() {
        let d = tmp("cut");
        let p = d.join("samples.1.log");
        let mut j = Journal::create(&p, 1, SyncPolicy::EVERY_RECORD).unwrap();
        for i in 0..5 {
            j.append(&sample(i)).unwrap();
        }
        drop(j);
        let full = std::fs::read(&p).unwrap();
        let ends: Vec<u64> = {
            // record boundaries, from a full read of prefixes
            (HEADER..=full.len())
                .filter(|&n| {
                    std::fs::write(&p, &full[..n]).unwrap();
                    read(&p).unwrap().dropped_bytes == 0
                })
                .map(|n| n as u64)
                .collect()
        };
        assert_eq!(ends.len(), 6, "header + 5 records");
        for n in HEADER..full.len() {
            std::fs::write(&p, &full[..n]).unwrap();
            let l = read(&p).unwrap();
            let kept = ends.iter().filter(|&&e| e <= n as u64).count() - 1;
            assert_eq!(l.records.len(), kept, "cut at {n}");
            assert_eq!(l.valid_len + l.dropped_bytes, n as u64);
            // appending after a cut gives a clean log again
            let mut j = Journal::append_to(&p, l.valid_len, SyncPolicy::EVERY_RECORD).unwrap();
            j.append(&sample(42)).unwrap();
            let again = read(&p).unwrap();
            assert_eq!(again.dropped_bytes, 0);
            assert_eq!(again.records.len(), kept + 1);
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// The two bounds of the sync policy: a record count and the age of
    /// the last fsync (0: every record).
    #[test]
    fn records_are_fsynced_by_count_or_by_age() {
        let d = tmp("policy");
        let p = d.join("samples.1.log");
        let hour = Duration::from_secs(3600);
        let mut j = Journal::create(
            &p,
            1,
            SyncPolicy {
                every: 3,
                interval: hour,
            },
        )
        .unwrap();
        j.append(&sample(0)).unwrap();
        j.append(&sample(1)).unwrap();
        assert_eq!(j.unsynced(), 2);
        j.sync_if_due().unwrap();
        assert_eq!(j.unsynced(), 2, "not due for an hour");
        j.append(&sample(2)).unwrap();
        assert_eq!(j.unsynced(), 0, "the third record reaches the count");
        drop(j);
        let reopen = |interval| {
            let policy = SyncPolicy {
                every: 1000,
                interval,
            };
            Journal::append_to(&p, read(&p).unwrap().valid_len, policy).unwrap()
        };
        let mut j = reopen(Duration::ZERO);
        j.append(&sample(3)).unwrap();
        assert_eq!(j.unsynced(), 0, "interval 0: every record");
        drop(j);
        let mut j = reopen(hour);
        j.append(&sample(4)).unwrap();
        assert_eq!(j.unsynced(), 1);
        j.policy.interval = Duration::ZERO; // the hour has passed
        j.sync_if_due().unwrap();
        assert_eq!(j.unsynced(), 0);
        drop(j);
        assert_eq!(read(&p).unwrap().records.len(), 5);
    }

    #[test]
    fn a_flipped_bit_stops_the_replay_there_and_a_foreign_file_is_refused() {
        let d = tmp("flip");
        let p = d.join("samples.1.log");
        let mut j = Journal::create(
            &p,
            1,
            SyncPolicy {
                every: 8,
                interval: Duration::from_secs(3600),
            },
        )
        .unwrap();
        for i in 0..4 {
            j.append(&sample(i)).unwrap();
        }
        j.sync().unwrap();
        drop(j);
        let full = std::fs::read(&p).unwrap();
        let rec = (full.len() - HEADER) / 4;
        for byte in HEADER..full.len() {
            let mut b = full.clone();
            b[byte] ^= 0x10;
            std::fs::write(&p, &b).unwrap();
            let l = read(&p).unwrap();
            assert_eq!(l.records.len(), (byte - HEADER) / rec, "flip at {byte}");
            assert_eq!(
                l.records[..],
                (0..4).map(sample).collect::<Vec<_>>()[..l.records.len()]
            );
        }
        for byte in 0..HEADER {
            let mut b = full.clone();
            b[byte] ^= 0x01;
            std::fs::write(&p, &b).unwrap();
            assert!(read(&p).is_err(), "header flip at {byte}");
        }
        std::fs::write(&p, b"hello, world, this is not a babble log").unwrap();
        assert!(matches!(read(&p), Err(JournalError::Foreign { .. })));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
