//! Learner checkpoints in the state directory: written atomically
//! (temporary file, fsync, rename, fsync of the directory), loaded at start.
//! (Issue #7 adds the replay log and generations.)

use anyhow::{Context, Result};
use babble::persist::{self, Kind};
use babble::GoalBabbling;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

pub fn path(state_dir: &Path) -> PathBuf {
    state_dir.join("learner.bin")
}

pub fn save(state_dir: &Path, gb: &GoalBabbling) -> Result<()> {
    let bytes = persist::encode(Kind::GoalBabbling, gb)?;
    let final_path = path(state_dir);
    let tmp = state_dir.join("learner.bin.tmp");
    {
        let mut f = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        f.write_all(&bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, &final_path)
        .with_context(|| format!("renaming to {}", final_path.display()))?;
    File::open(state_dir)?.sync_all()?;
    Ok(())
}

/// The saved learner, if there is one. A file that does not load is an
/// error naming it: the daemon never silently starts from scratch.
pub fn load(state_dir: &Path) -> Result<Option<GoalBabbling>> {
    let p = path(state_dir);
    if !p.exists() {
        return Ok(None);
    }
    let bytes = fs::read(&p).with_context(|| format!("reading {}", p.display()))?;
    let gb = persist::decode(Kind::GoalBabbling, &bytes).with_context(|| {
        format!(
            "{} does not load; move it aside to start from scratch, or restore a backup",
            p.display()
        )
    })?;
    Ok(Some(gb))
}
