//! `babbled --check-config`: everything a start would check before it
//! touches IPC, and a one-line report of what would run.

use crate::config::Settings;
use anyhow::{bail, Result};
use babble_robots::scenario::Scenario;

/// `--check-config`: everything a start would check before touching IPC.
pub fn check_config(s: &Settings) -> Result<()> {
    let sc = Scenario::load(&s.scenario)?;
    if s.state_dir.exists() && !s.state_dir.is_dir() {
        bail!(
            "state_dir {}: exists and is not a directory",
            s.state_dir.display()
        );
    }
    println!(
        "configuration OK: scenario {} ({}, {} joints, {} training goals), prefix '{}', {}, state in {}",
        s.scenario.display(),
        sc.name,
        sc.robot.dof(),
        sc.train.len(),
        s.prefix,
        if s.lockstep {
            "lockstep".to_string()
        } else {
            format!(
                "real-time loop at {} Hz{}",
                s.rate_hz,
                s.rt_priority
                    .map_or(String::new(), |p| format!(" (SCHED_FIFO {p})"))
            )
        },
        s.state_dir.display()
    );
    Ok(())
}
