//! Control-loop statistics shared lock-free between the loop (writer) and
//! the status publisher (reader).

use crate::histogram::Histogram;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

#[derive(Default)]
pub struct LoopStats {
    /// Measured period between consecutive cycles (ns).
    pub period: Histogram,
    /// Wake-up lateness after the absolute deadline (ns).
    pub lateness: Histogram,
    pub overruns: AtomicU64,
    pub ticks: AtomicU64,
    /// Allocations by the loop thread after its warm-up (must stay 0).
    pub allocations_after_warmup: AtomicU64,
    pub robot_connected: AtomicBool,
    /// The robot reports an e-stop or a disabled state (flags::ESTOP,
    /// flags::DISABLED): nothing is commanded.
    pub robot_estop: AtomicBool,
    /// The loop runs with SCHED_FIFO.
    pub realtime_scheduling: AtomicBool,
    /// Heartbeats for the service watchdog: bumped on every cycle of the
    /// control loop and of the learner (the same thread in lockstep).
    pub loop_beat: AtomicU64,
    /// Joint values the safety layer clamped (limits or steps).
    pub safety_clamped: AtomicU64,
    pub learner_beat: AtomicU64,
}

impl LoopStats {
    pub fn overruns(&self) -> u64 {
        self.overruns.load(Ordering::Relaxed)
    }
    pub fn ticks(&self) -> u64 {
        self.ticks.load(Ordering::Relaxed)
    }
    pub fn beat_loop(&self) {
        self.loop_beat.fetch_add(1, Ordering::Relaxed);
    }
    pub fn beat_learner(&self) {
        self.learner_beat.fetch_add(1, Ordering::Relaxed);
    }
}
