//! Stopping when told. SIGTERM and SIGINT set one flag; every loop of the
//! daemon checks it (waiting for a robot, the replay, learning, holding,
//! paused). Two things cannot check it: a thread blocked inside a library
//! call that never returns, and code that takes longer than expected. The
//! deadline thread started here covers both: if the daemon has not
//! finished [`STOP_DEADLINE`] after the signal, it logs where the main
//! thread was and ends the process at once, as a SIGKILL would. The sample
//! log then holds every record written so far (the next start replays it);
//! only the final checkpoint is skipped.

use crate::loopstats::{LoopStats, Phase};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// From the signal to the forced exit. The daemon's orderly stop (final
/// status, checkpoint, joining its threads) takes a few milliseconds.
pub const STOP_DEADLINE: Duration = Duration::from_millis(800);

/// Exit status of a stop forced by the deadline.
pub const FORCED_EXIT: i32 = 3;

/// A stop requested before learning began: not a failure. `babbled` logs
/// it and exits 0.
#[derive(Debug)]
pub struct Stopped(pub &'static str);

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "stopped {} (signal)", self.0)
    }
}

impl std::error::Error for Stopped {}

/// Starts the deadline thread. `stop` is set by SIGTERM/SIGINT only (not
/// by an orderly stop such as `--max-epochs`); `done` is set once the
/// daemon has finished its orderly stop (or its error path).
pub fn deadline(stop: Arc<AtomicBool>, done: Arc<AtomicBool>, stats: Arc<LoopStats>) {
    let spawned = std::thread::Builder::new()
        .name("stop-deadline".into())
        .spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if done.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let asked = Instant::now();
            while asked.elapsed() < STOP_DEADLINE {
                if done.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            tracing::error!(
                phase = Phase::name(stats.phase.load(Ordering::Relaxed)),
                waiting_for =
                    crate::loopstats::Waiting::name(stats.waiting.load(Ordering::Relaxed)),
                "did not stop within {} ms of the signal; exiting now (status {FORCED_EXIT}). \
                 The sample log holds every record written; the next start replays it",
                STOP_DEADLINE.as_millis()
            );
            // SAFETY: _exit(2) ends the process without running destructors
            // or atexit handlers, which may block on what the stuck thread
            // holds; the kernel closes files and the --sim child gets its
            // PR_SET_PDEATHSIG.
            unsafe { libc::_exit(FORCED_EXIT) };
        });
    if let Err(e) = spawned {
        tracing::warn!("no stop-deadline thread ({e}); a stuck stop is not forced");
    }
}
