//! Control-loop statistics shared lock-free between the loop (writer) and
//! the status publisher (reader).

use crate::histogram::Histogram;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, Ordering};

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
    /// Where the daemon is in its life ([`Phase`]).
    pub phase: AtomicU8,
    /// What the learner thread is about to wait for ([`Waiting`]).
    pub waiting: AtomicU8,
    /// Robot states taken by the learner (samples and noise-free tries).
    pub observations: AtomicU64,
    /// The learner should be taking observations: learning, not paused,
    /// not holding for the robot or an e-stop.
    pub progress_expected: AtomicBool,
    /// The status the learner thread published last (for the stall
    /// report, which publishes it with its own reason).
    pub last_status: std::sync::Mutex<Option<babble_protocol::Status>>,
}

/// The daemon's life, for the stop deadline's and the stall report's logs.
pub struct Phase;

impl Phase {
    pub const STARTING: u8 = 0;
    pub const RECOVERING: u8 = 1;
    pub const CONNECTING: u8 = 2;
    pub const LEARNING: u8 = 3;
    pub const STOPPING: u8 = 4;
    pub const LEARNER_SETUP: u8 = 5;
    pub const QUERY_SETUP: u8 = 6;
    pub const STATUS_SETUP: u8 = 7;

    pub fn name(p: u8) -> &'static str {
        match p {
            Self::STARTING => "starting",
            Self::RECOVERING => "recovering (replaying the sample log)",
            Self::CONNECTING => "connecting to the robot",
            Self::LEARNING => "learning",
            Self::STOPPING => "stopping (final status and checkpoint)",
            Self::LEARNER_SETUP => "creating the learner and its first checkpoint",
            Self::QUERY_SETUP => "starting the query thread (its IPC services)",
            Self::STATUS_SETUP => "opening the status service",
            _ => "unknown",
        }
    }
}

/// What the learner thread waits for (set before each step that may
/// block; an atomic store, no system call).
pub struct Waiting;

impl Waiting {
    pub const NOTHING: u8 = 0;
    pub const SEND_COMMAND: u8 = 1;
    pub const ROBOT_STATE: u8 = 2;
    pub const REQUESTS: u8 = 3;
    pub const LOG_AND_STATUS: u8 = 4;
    pub const LEARNER: u8 = 5;
    pub const CONTROL_LOOP: u8 = 6;

    pub fn name(w: u8) -> &'static str {
        match w {
            Self::NOTHING => "nothing",
            Self::SEND_COMMAND => "sending a command to the robot (iceoryx2 publish and notify)",
            Self::ROBOT_STATE => "the robot's state answering the last command",
            Self::REQUESTS => "handling client requests",
            Self::LOG_AND_STATUS => "the sample log and the status publication",
            Self::LEARNER => "the learner's update",
            Self::CONTROL_LOOP => "the control loop's next observation",
            _ => "unknown",
        }
    }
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
    pub fn set_phase(&self, p: u8) {
        self.phase.store(p, Ordering::Relaxed);
    }
    pub fn waiting_for(&self, w: u8) {
        self.waiting.store(w, Ordering::Relaxed);
    }
    pub fn beat_learner(&self) {
        self.learner_beat.fetch_add(1, Ordering::Relaxed);
    }
}
