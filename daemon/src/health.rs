//! The daemon watching its own learning. A learner thread that takes no
//! robot state for [`STALL_AFTER`] while it should (learning, not paused,
//! not holding for a silent robot or an e-stop) is stalled: this thread
//! logs what the learner thread was waiting for, and publishes the
//! learner's last status with the stall as its reason every 0.5 s (its own
//! status publisher, so the report does not depend on the stuck thread).
//! When observations flow again it says so. Nothing here touches the
//! learner; systemd's watchdog (`watchdog.rs`) is the one that restarts.

use crate::loopstats::{LoopStats, Waiting};
use babble_protocol::services::{self, STATUS};
use babble_protocol::{Status, Text};
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// No observation for this long, while one is expected, is a stall.
/// Lockstep takes thousands per second; the real-time learner uses at
/// least this, or four motions' worth.
pub const STALL_AFTER: Duration = Duration::from_secs(5);

const LOOK_EVERY: Duration = Duration::from_millis(100);
const REPORT_EVERY: Duration = Duration::from_millis(500);

/// Starts the health thread for the daemon on `prefix`; join it after
/// setting `stop` (it leaves within [`LOOK_EVERY`]), so that its IPC node
/// is removed.
pub fn spawn(
    prefix: &str,
    stall_after: Duration,
    stats: Arc<LoopStats>,
    stop: Arc<AtomicBool>,
) -> Option<std::thread::JoinHandle<()>> {
    let prefix = prefix.to_string();
    let spawned = std::thread::Builder::new()
        .name("health".into())
        .spawn(move || watch(&prefix, stall_after, &stats, &stop));
    match spawned {
        Ok(h) => Some(h),
        Err(e) => {
            tracing::warn!(
                "no health thread ({e}); a stalled learner is reported by systemd's watchdog only"
            );
            None
        }
    }
}

/// Its own status publisher (a second publisher on `status`).
struct Reporter {
    _node: Node<ipc::Service>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Status, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

fn reporter(prefix: &str) -> Result<Reporter, String> {
    let node = services::node::<ipc::Service>("babbled-health")?;
    let publisher = services::pubsub::<_, Status>(&node, prefix, STATUS, services::STATUS_BUFFER)?
        .publisher_builder()
        .create()
        .map_err(|e| format!("status publisher: {e:?}"))?;
    let notifier = services::event(&node, prefix, STATUS)?
        .notifier_builder()
        .create()
        .map_err(|e| format!("status notifier: {e:?}"))?;
    Ok(Reporter {
        _node: node,
        publisher,
        notifier,
    })
}

/// The text a stalled status carries.
pub fn stall_reason(for_s: f64, waiting: u8) -> String {
    format!(
        "stalled: no robot state taken for {} s while learning; waiting for {}",
        babble_protocol::reason::Num(for_s.round()),
        Waiting::name(waiting)
    )
}

fn watch(prefix: &str, stall_after: Duration, stats: &LoopStats, stop: &AtomicBool) {
    let rep = match reporter(prefix) {
        Ok(r) => Some(r),
        Err(e) => {
            tracing::warn!("stall reports go to the log only: {e}");
            None
        }
    };
    let mut seen = stats.observations.load(Ordering::Relaxed);
    let mut since = Instant::now();
    let mut stalled = false;
    let mut last_report = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(LOOK_EVERY);
        let now = stats.observations.load(Ordering::Relaxed);
        let expected = stats.progress_expected.load(Ordering::Relaxed);
        if now != seen || !expected {
            if stalled && now != seen {
                tracing::info!(
                    "learning again after a stall of {:.1} s",
                    since.elapsed().as_secs_f64()
                );
            }
            stalled = false;
            seen = now;
            since = Instant::now();
            continue;
        }
        if since.elapsed() < stall_after {
            continue;
        }
        let waiting = stats.waiting.load(Ordering::Relaxed);
        let reason = stall_reason(since.elapsed().as_secs_f64(), waiting);
        if !stalled {
            tracing::error!(
                waiting_for = Waiting::name(waiting),
                "{reason} (observations {now}); the daemon still stops on SIGTERM"
            );
            stalled = true;
        }
        if last_report.elapsed() >= REPORT_EVERY {
            last_report = Instant::now();
            if let (Some(r), Some(mut s)) = (&rep, stats.last_status.lock().ok().and_then(|g| *g)) {
                s.reason = Text::new(&reason);
                let _ = r.publisher.send_copy(s);
                let _ = r.notifier.notify();
            }
        }
    }
}
