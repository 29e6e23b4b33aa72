//! `--sim`: `babble-sim serve` as the daemon's child robot, stopped with
//! the daemon: by SIGTERM on a clean stop, and by the kernel
//! (`PR_SET_PDEATHSIG`) when the daemon dies any other way, SIGKILL
//! included, so no sim is left running without its daemon.

use crate::config::Settings;
use anyhow::{Context, Result};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// The running sim; dropping it stops it (SIGTERM, then SIGKILL after 3 s).
pub struct SimChild(Child);

impl Drop for SimChild {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(3);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub fn spawn_sim(args: &Settings) -> Result<SimChild> {
    let exe = std::env::current_exe()?;
    let local = exe.with_file_name("babble-sim");
    let program = if local.exists() {
        local
    } else {
        PathBuf::from("babble-sim")
    };
    let mut cmd = Command::new(&program);
    cmd.args(["serve", "--scenario"])
        .arg(&args.scenario)
        .args(["--prefix", &args.prefix]);
    if args.lockstep {
        cmd.arg("--lockstep");
    }
    // The child is not the service systemd watches.
    cmd.env_remove("NOTIFY_SOCKET")
        .env_remove("WATCHDOG_USEC")
        .env_remove("WATCHDOG_PID");
    // The sim gets SIGTERM when the thread that started it ends. This is
    // the main thread, which lives as long as the daemon.
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: the closure runs between fork and exec and makes only
    // async-signal-safe calls (prctl, getppid), allocating nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // Died between fork and prctl: nobody would signal the sim.
            if libc::getppid() != parent {
                return Err(std::io::Error::from_raw_os_error(libc::ESRCH));
            }
            Ok(())
        });
    }
    let child = cmd.spawn().with_context(|| {
        format!(
            "starting {} (build it with `cargo build -p babble-sim`)",
            program.display()
        )
    })?;
    tracing::info!(pid = child.id(), "started babble-sim as the robot");
    Ok(SimChild(child))
}
