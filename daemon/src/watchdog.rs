//! The service-manager side of the daemon: `READY=1`, `WATCHDOG=1` while
//! the control loop is healthy, `STOPPING=1` on shutdown (sd_notify(3)).
//!
//! Health is proof of progress, not of life: the control loop and the
//! learner each bump a heartbeat counter on every cycle (atomics, lock-free;
//! the loop does no system call for it). This thread pets the watchdog only
//! if *both* counters moved since its previous look, so a stuck loop (or a
//! stuck learner) stops the `WATCHDOG=1` messages and systemd's
//! `WatchdogSec=` restarts the service, while a daemon that is merely
//! holding for a silent robot keeps cycling and is left alone.

use crate::loopstats::LoopStats;
use babble_protocol::sd_notify::Notifier;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Looks this many times per watchdog interval.
const LOOKS_PER_INTERVAL: u32 = 4;

pub struct Watchdog {
    notifier: Option<Arc<Notifier>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Watchdog {
    pub fn from_env() -> anyhow::Result<Watchdog> {
        let notifier = Notifier::from_env()
            .map_err(|e| anyhow::anyhow!("$NOTIFY_SOCKET / $WATCHDOG_USEC: {e}"))?
            .map(Arc::new);
        if let Some(n) = &notifier {
            tracing::info!(
                watchdog_ms = n.watchdog().map(|d| d.as_millis() as u64),
                "service manager notification enabled"
            );
        }
        Ok(Watchdog {
            notifier,
            thread: None,
        })
    }

    fn send(&self, msg: &str) {
        if let Some(n) = &self.notifier {
            if let Err(e) = n.notify(msg) {
                tracing::warn!("sd_notify {msg:?}: {e}");
            }
        }
    }

    /// `READY=1`, then (when systemd watches us) the petting thread.
    pub fn ready(&mut self, status: &str, stats: Arc<LoopStats>, stop: Arc<AtomicBool>) {
        self.send(&format!("READY=1\nSTATUS={status}"));
        let Some(n) = self.notifier.clone() else {
            return;
        };
        self.thread = Some(
            std::thread::Builder::new()
                .name("watchdog".into())
                .spawn(move || pet(&n, &stats, &stop))
                .expect("spawning the watchdog thread"),
        );
    }

    /// `STOPPING=1` (also sent by the petting thread as soon as a stop is
    /// requested, so a stalled loop still reports it).
    pub fn stopping(&mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        } else {
            self.send("STOPPING=1");
        }
    }
}

fn pet(n: &Notifier, stats: &LoopStats, stop: &AtomicBool) {
    let interval = n.watchdog();
    let look = interval.map_or(Duration::from_millis(100), |i| {
        (i / LOOKS_PER_INTERVAL).max(Duration::from_millis(1))
    });
    let beats = || {
        (
            stats.loop_beat.load(Ordering::Relaxed),
            stats.learner_beat.load(Ordering::Relaxed),
        )
    };
    let mut last = beats();
    let mut last_progress = Instant::now();
    let mut stalled = false;
    let mut next = Instant::now() + look;
    loop {
        // Short sleeps so a stop is reported at once.
        while Instant::now() < next {
            if stop.load(Ordering::Relaxed) {
                if let Err(e) = n.notify("STOPPING=1") {
                    tracing::warn!("sd_notify STOPPING=1: {e}");
                }
                return;
            }
            std::thread::sleep((next - Instant::now()).min(Duration::from_millis(10)));
        }
        next += look;
        if interval.is_none() {
            continue;
        }
        let now = beats();
        let moved = now.0 != last.0 && now.1 != last.1;
        if moved {
            last = now;
            last_progress = Instant::now();
            if stalled {
                tracing::info!("control loop and learner cycle again; petting the watchdog");
                stalled = false;
            }
            if let Err(e) = n.notify("WATCHDOG=1") {
                tracing::warn!("sd_notify WATCHDOG=1: {e}");
            }
        } else if !stalled && last_progress.elapsed() >= look * 2 {
            let which = match (now.0 != last.0, now.1 != last.1) {
                (false, false) => "control loop and learner",
                (false, true) => "control loop",
                _ => "learner",
            };
            tracing::error!(
                stalled_ms = last_progress.elapsed().as_millis() as u64,
                "{which} stopped cycling: no longer petting the watchdog (systemd will restart the service)"
            );
            stalled = true;
        }
    }
}
