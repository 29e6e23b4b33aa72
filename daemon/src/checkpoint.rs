//! Durable learner state in the state directory: snapshot generations plus
//! the sample log since each (see `journal.rs`).
//!
//! - `learner.<gen>.bin`: a snapshot (persist envelope: magic, format
//!   version, kind, CRC-32), written atomically: temporary file, fsync,
//!   rename, fsync of the directory.
//! - `samples.<gen>.log`: every record applied after snapshot `<gen>`.
//!
//! Two generations are kept. Snapshot `g` plus log `g` reproduce snapshot
//! `g+1`, so a corrupted newest snapshot costs nothing as long as the
//! previous generation and both logs are intact. A pre-generation
//! `learner.bin` is read as generation 0.

use crate::journal::{self, Journal, Record, SyncPolicy};
use crate::learner::Learner;
use anyhow::{bail, Context, Result};
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn snapshot_path(dir: &Path, gen: u64) -> PathBuf {
    if gen == 0 {
        dir.join("learner.bin")
    } else {
        dir.join(format!("learner.{gen:08}.bin"))
    }
}

pub fn log_path(dir: &Path, gen: u64) -> PathBuf {
    dir.join(format!("samples.{gen:08}.log"))
}

/// Generations present in `dir` as (snapshots, logs), ascending.
fn generations(dir: &Path) -> Result<(Vec<u64>, Vec<u64>)> {
    let (mut snaps, mut logs) = (Vec::new(), Vec::new());
    for e in fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let name = e?.file_name();
        let Some(name) = name.to_str() else { continue };
        if name == "learner.bin" {
            snaps.push(0);
        } else if let Some(g) = name
            .strip_prefix("learner.")
            .and_then(|r| r.strip_suffix(".bin"))
            .and_then(|g| g.parse().ok())
        {
            snaps.push(g);
        } else if let Some(g) = name
            .strip_prefix("samples.")
            .and_then(|r| r.strip_suffix(".log"))
            .and_then(|g| g.parse().ok())
        {
            logs.push(g);
        }
    }
    snaps.sort_unstable();
    logs.sort_unstable();
    Ok((snaps, logs))
}

fn write_snapshot(dir: &Path, gen: u64, learner: &Learner) -> Result<()> {
    let bytes = learner.encode()?;
    let final_path = snapshot_path(dir, gen);
    let tmp = dir.join("learner.bin.tmp");
    {
        let mut f = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        f.write_all(&bytes)
            .and_then(|_| f.sync_all())
            .with_context(|| format!("writing {}", tmp.display()))?;
    }
    fs::rename(&tmp, &final_path)
        .with_context(|| format!("renaming to {}", final_path.display()))?;
    File::open(dir)?.sync_all()?;
    Ok(())
}

fn read_snapshot(path: &Path) -> Result<Learner> {
    let bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Learner::decode(&bytes)?)
}

/// Moves a file that cannot be used out of the way, keeping it for
/// inspection (`<name>.corrupt`).
fn set_aside(path: &Path, why: &str) {
    if !path.exists() {
        return; // already set aside
    }
    let to = PathBuf::from(format!("{}.corrupt", path.display()));
    match fs::rename(path, &to) {
        Ok(()) => tracing::error!("{}: {why}; kept as {}", path.display(), to.display()),
        Err(e) => tracing::error!("{}: {why}; could not move it aside: {e}", path.display()),
    }
}

/// What start-up found: the snapshot to start from, the records to replay
/// on top of it (in order), and the log to continue appending to.
pub struct Recovered {
    pub learner: Learner,
    pub snapshot: PathBuf,
    pub records: Vec<Record>,
    /// Generation of the log that appends continue in, and its good length.
    pub gen: u64,
    pub log_valid_len: u64,
    /// Records dropped from a partial or corrupted tail.
    pub dropped_bytes: u64,
}

/// Loads the newest snapshot that decodes and reads the logs after it.
/// `Ok(None)`: an empty state directory. A directory whose snapshots all
/// fail is an error naming them: never a silent fresh start.
pub fn recover(dir: &Path) -> Result<Option<Recovered>> {
    let (snaps, logs) = generations(dir)?;
    if snaps.is_empty() {
        if !logs.is_empty() {
            bail!(
                "{}: sample logs but no snapshot (learner.*.bin); restore the snapshot or move the directory aside to start from scratch",
                dir.display()
            );
        }
        return Ok(None);
    }
    let mut failures = Vec::new();
    let mut base = None;
    for &g in snaps.iter().rev() {
        let p = snapshot_path(dir, g);
        match read_snapshot(&p) {
            Ok(l) => {
                base = Some((g, l, p));
                break;
            }
            Err(e) => failures.push((p, format!("{e:#}"))),
        }
    }
    let Some((g0, learner, snapshot)) = base else {
        // Nothing is touched: the operator decides.
        bail!(
            "no snapshot in {} loads ({}); restore one from a backup, or move the directory aside to start from scratch",
            dir.display(),
            failures
                .iter()
                .map(|(p, e)| format!("{}: {e}", p.display()))
                .collect::<Vec<_>>()
                .join("; ")
        );
    };
    for (p, why) in &failures {
        set_aside(p, &format!("{why}; falling back to {}", snapshot.display()));
    }
    // Logs g0, g0+1, ... as long as the chain holds.
    let newest = snaps.iter().chain(&logs).copied().max().unwrap_or(g0);
    let mut records = Vec::new();
    let mut gen = g0;
    let mut log_valid_len = None;
    let mut dropped_bytes = 0;
    for g in g0..=newest {
        let p = log_path(dir, g);
        if !p.exists() {
            if g == g0 {
                // A crash between a snapshot and its log: an empty log.
                Journal::create(&p, g, SyncPolicy::EVERY_RECORD)?;
                log_valid_len = Some(fs::metadata(&p)?.len());
                gen = g;
            }
            break;
        }
        let l = journal::read(&p)?;
        let header_ok = l.base_gen == g || (l.base_gen == u64::MAX && l.records.is_empty());
        if !header_ok {
            bail!(
                "{} continues generation {}, expected {g}; move the state directory aside",
                p.display(),
                l.base_gen
            );
        }
        if l.base_gen == u64::MAX {
            // The log's header itself was cut: rewrite it empty.
            Journal::create(&p, g, SyncPolicy::EVERY_RECORD)?;
            gen = g;
            log_valid_len = Some(fs::metadata(&p)?.len());
            break;
        }
        records.extend(l.records);
        gen = g;
        log_valid_len = Some(l.valid_len);
        dropped_bytes += l.dropped_bytes;
        if l.dropped_bytes > 0 {
            // Nothing after a damaged record can be applied.
            break;
        }
    }
    // Anything newer than where the chain ended cannot be used.
    for &g in snaps.iter().filter(|&&g| g > gen) {
        set_aside(&snapshot_path(dir, g), "newer than the last usable log");
    }
    for &g in logs.iter().filter(|&&g| g > gen) {
        set_aside(&log_path(dir, g), "follows a damaged or missing log");
    }
    Ok(Some(Recovered {
        learner,
        snapshot,
        records,
        gen,
        log_valid_len: log_valid_len.expect("set when the loop ends"),
        dropped_bytes,
    }))
}

/// The state being written: the current generation's log, and new
/// snapshots on request.
pub struct Store {
    dir: PathBuf,
    gen: u64,
    journal: Journal,
    policy: SyncPolicy,
}

impl Store {
    /// A fresh state directory: snapshot 1 of the new learner and its log.
    pub fn create(dir: &Path, learner: &Learner, policy: SyncPolicy) -> Result<Store> {
        write_snapshot(dir, 1, learner)?;
        let journal = Journal::create(&log_path(dir, 1), 1, policy)?;
        Ok(Store {
            dir: dir.to_path_buf(),
            gen: 1,
            journal,
            policy,
        })
    }

    /// Continues after recovery: appends go to log `gen` (cut to its good
    /// length).
    pub fn resume(dir: &Path, gen: u64, valid_len: u64, policy: SyncPolicy) -> Result<Store> {
        let journal = Journal::append_to(&log_path(dir, gen), valid_len, policy)?;
        Ok(Store {
            dir: dir.to_path_buf(),
            gen,
            journal,
            policy,
        })
    }

    pub fn log(&mut self, r: &Record) -> Result<()> {
        Ok(self.journal.append(r)?)
    }

    pub fn sync(&mut self) -> Result<()> {
        Ok(self.journal.sync()?)
    }

    /// fsync the log if records have waited the policy's interval.
    pub fn sync_if_due(&mut self) -> Result<()> {
        Ok(self.journal.sync_if_due()?)
    }

    /// The newest snapshot's path.
    pub fn path(&self) -> PathBuf {
        snapshot_path(&self.dir, self.gen)
    }

    /// A new generation: snapshot `gen+1`, its empty log, then the
    /// generation before the current one is deleted (two are kept). Call
    /// only where the learner alone is the whole state (a safe point).
    pub fn snapshot(&mut self, learner: &Learner) -> Result<()> {
        self.journal.sync()?;
        let next = self.gen + 1;
        write_snapshot(&self.dir, next, learner)?;
        self.journal = Journal::create(&log_path(&self.dir, next), next, self.policy)?;
        let old = self.gen.checked_sub(1);
        self.gen = next;
        if let Some(old) = old {
            for p in [snapshot_path(&self.dir, old), log_path(&self.dir, old)] {
                match fs::remove_file(&p) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => tracing::warn!("removing {}: {e}", p.display()),
                }
            }
        }
        Ok(())
    }
}
