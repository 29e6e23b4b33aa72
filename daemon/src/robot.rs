//! The daemon's link to the robot side: joint commands out, states in.
//! States are validated in one place (`protocol::validate`) before use.

use anyhow::{anyhow, Result};
use babble_protocol::services::{self, COMMAND, STATE};
use babble_protocol::validate::{validate, Joints, Limits, Pos, Valid};
use babble_protocol::{flags, JointCommand, RobotState};
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// A validated state.
#[derive(Debug, Clone, Copy)]
pub struct State {
    pub flags: u32,
    pub q: Joints,
    pub x: Pos,
}

pub struct RobotLink {
    _node: Node<ipc::Service>,
    commands: Option<Publisher<ipc::Service, JointCommand, ()>>,
    command_event: Notifier<ipc::Service>,
    states: Subscriber<ipc::Service, RobotState, ()>,
    state_event: Listener<ipc::Service>,
    joint_limits: Vec<[f64; 2]>,
    workspace: Vec<[f64; 2]>,
    refused: u64,
    estop_reports: u64,
    order: StampOrder,
    /// The last `drain` received at least one valid state.
    fresh: bool,
    pub latest: Option<State>,
}

pub use babble_protocol::clock::monotonic_ns;

impl RobotLink {
    pub fn open(prefix: &str, joint_limits: &[[f64; 2]], workspace: &[[f64; 2]]) -> Result<Self> {
        Self::open_with(prefix, joint_limits, workspace, true)
    }

    /// `publish`: false for a link that only reads states (real-time loop).
    pub fn open_with(
        prefix: &str,
        joint_limits: &[[f64; 2]],
        workspace: &[[f64; 2]],
        publish: bool,
    ) -> Result<Self> {
        let node = services::node::<ipc::Service>("babbled-loop").map_err(|e| anyhow!(e))?;
        let cs =
            services::pubsub::<_, JointCommand>(&node, prefix, COMMAND, services::COMMAND_BUFFER)
                .map_err(|e| anyhow!(e))?;
        let ss = services::pubsub::<_, RobotState>(&node, prefix, STATE, services::STATE_BUFFER)
            .map_err(|e| anyhow!(e))?;
        let ce = services::event(&node, prefix, COMMAND).map_err(|e| anyhow!(e))?;
        let se = services::event(&node, prefix, STATE).map_err(|e| anyhow!(e))?;
        Ok(RobotLink {
            commands: if publish {
                Some(
                    cs.publisher_builder()
                        .create()
                        .map_err(|e| anyhow!("command publisher: {e:?}"))?,
                )
            } else {
                None
            },
            command_event: ce
                .notifier_builder()
                .create()
                .map_err(|e| anyhow!("command notifier: {e:?}"))?,
            states: ss
                .subscriber_builder()
                .create()
                .map_err(|e| anyhow!("state subscriber: {e:?}"))?,
            state_event: se
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("state listener: {e:?}"))?,
            _node: node,
            joint_limits: joint_limits.to_vec(),
            workspace: workspace.to_vec(),
            refused: 0,
            estop_reports: 0,
            order: StampOrder::default(),
            fresh: false,
            latest: None,
        })
    }

    pub fn send(&self, seq: u64, mode: u32, q: &[f64]) -> Result<()> {
        self.send_command(JointCommand::new(seq, mode, q, monotonic_ns()))
    }

    /// Sends a prepared command. (iceoryx2 0.10 allocates one `Arc` per
    /// loaned sample, so the real-time loop sends through [`outbox`].)
    pub fn send_command(&self, c: JointCommand) -> Result<()> {
        let Some(p) = &self.commands else {
            return Err(anyhow!("this link only reads states"));
        };
        p.send_copy(c)
            .map_err(|e| anyhow!("sending a command: {e:?}"))?;
        self.command_event
            .notify()
            .map_err(|e| anyhow!("notifying a command: {e:?}"))?;
        Ok(())
    }

    /// Drains received states (validated) into `latest`; returns the newest
    /// one whose sequence number is `seq`, if it arrived.
    fn drain(&mut self, seq: Option<u64>) -> Result<Option<State>> {
        let limits = Limits {
            joints: self.joint_limits.len(),
            dim: self.workspace.len(),
            joint_limits: &self.joint_limits,
            workspace: &self.workspace,
        };
        let mut hit = None;
        self.fresh = false;
        while let Some(sample) = self
            .states
            .receive()
            .map_err(|e| anyhow!("receiving a state: {e:?}"))?
        {
            match validate(&*sample, &limits) {
                Ok(Valid::State {
                    seq: s,
                    flags: f,
                    stamp_ns,
                    q: Some(q),
                    x: Some(x),
                }) => {
                    if !self.order.accept(stamp_ns) {
                        continue; // older than or equal to one already taken
                    }
                    let st = State { flags: f, q, x };
                    self.latest = Some(st);
                    self.fresh = true;
                    if seq == Some(s) {
                        hit = Some(st);
                    }
                }
                Ok(Valid::State { flags: f, .. }) => {
                    if f & (flags::ESTOP | flags::DISABLED) != 0 {
                        self.estop_reports += 1;
                        let n = self.estop_reports;
                        if n <= 10 || n.is_power_of_two() {
                            tracing::warn!(
                                reports = n,
                                "robot reports e-stop or disabled (flags {f:#x})"
                            );
                        }
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    self.refused += 1;
                    if self.refused <= 10 || self.refused.is_power_of_two() {
                        tracing::warn!(
                            refused = self.refused,
                            "ignored a malformed robot state: {e}"
                        );
                    }
                }
            }
        }
        Ok(hit)
    }

    /// Non-blocking: takes every state received so far into `latest`.
    pub fn poll(&mut self) -> Result<()> {
        self.drain(None)?;
        Ok(())
    }

    /// Whether the last `poll` received at least one valid state.
    pub fn fresh(&self) -> bool {
        self.fresh
    }

    /// Waits up to `timeout` for the state answering command `seq`. With
    /// `spin`, first polls for that long before blocking (lockstep only: the
    /// robot answers within microseconds; a futex wake-up costs more).
    pub fn wait_for(
        &mut self,
        seq: u64,
        timeout: Duration,
        spin: Duration,
    ) -> Result<Option<State>> {
        let deadline = Instant::now() + timeout;
        if !spin.is_zero() {
            let until = Instant::now() + spin;
            while Instant::now() < until && !self.states.has_samples().unwrap_or(true) {
                std::hint::spin_loop();
            }
        }
        loop {
            if let Some(st) = self.drain(Some(seq))? {
                return Ok(Some(st));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            match self
                .state_event
                .timed_wait(|_| {}, left.min(Duration::from_millis(20)))
            {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(anyhow!("waiting for robot states: {e:?}")),
            }
        }
    }

    /// Connects to the robot: repeats command `seq` (posture `q`) until a
    /// state answers it. Samples sent before the robot's subscriber connected
    /// are lost, hence the repetition.
    pub fn handshake(
        &mut self,
        seq: u64,
        q: &[f64],
        timeout: Duration,
        stop: &dyn Fn() -> bool,
    ) -> Result<State> {
        let deadline = Instant::now() + timeout;
        loop {
            if stop() {
                return Err(crate::stop::Stopped("while waiting for the robot").into());
            }
            self.send(seq, babble_protocol::mode::EXPLOIT, q)?;
            if let Some(st) = self.wait_for(seq, Duration::from_millis(100), Duration::ZERO)? {
                return Ok(st);
            }
            if Instant::now() > deadline {
                return Err(anyhow!(
                    "no robot answered within {:.0} s: start `babble-sim serve` (or the Baxter adapter) with the same --prefix, or run babbled with --sim",
                    timeout.as_secs_f64()
                ));
            }
        }
    }
}

/// The non-real-time side of command output: waits to be unparked, then
/// publishes every queued command (ros2_control's RealtimePublisher pattern).
pub fn outbox(
    prefix: &str,
    queue: &crossbeam::queue::ArrayQueue<JointCommand>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    let node = services::node::<ipc::Service>("babbled-outbox").map_err(|e| anyhow!(e))?;
    let publisher =
        services::pubsub::<_, JointCommand>(&node, prefix, COMMAND, services::COMMAND_BUFFER)
            .map_err(|e| anyhow!(e))?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow!("command publisher: {e:?}"))?;
    let notifier = services::event(&node, prefix, COMMAND)
        .map_err(|e| anyhow!(e))?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("command notifier: {e:?}"))?;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::park_timeout(Duration::from_millis(50));
        let mut sent = false;
        while let Some(c) = queue.pop() {
            publisher
                .send_copy(c)
                .map_err(|e| anyhow!("sending a command: {e:?}"))?;
            sent = true;
        }
        if sent {
            notifier
                .notify()
                .map_err(|e| anyhow!("notifying a command: {e:?}"))?;
        }
    }
    Ok(())
}

/// Out-of-order and duplicate robot states: a state is taken only if its
/// time stamp is newer than the last one taken. Ten stale states in a row
/// mean the robot side restarted with a different clock: its new clock is
/// accepted (and said so) rather than holding forever.
#[derive(Debug, Default)]
pub struct StampOrder {
    last_ns: Option<u64>,
    stale_run: u32,
    stale_total: u64,
}

impl StampOrder {
    const RESTART_AFTER: u32 = 10;

    pub fn accept(&mut self, stamp_ns: u64) -> bool {
        if let Some(last) = self.last_ns {
            if stamp_ns <= last {
                self.stale_run += 1;
                self.stale_total += 1;
                if self.stale_run < Self::RESTART_AFTER {
                    let n = self.stale_total;
                    if n <= 10 || n.is_power_of_two() {
                        tracing::warn!(
                            stale = n,
                            "ignored an out-of-order or duplicate robot state (stamp {stamp_ns} ns, last {last} ns)"
                        );
                    }
                    return false;
                }
                tracing::warn!(
                    "{} robot states in a row older than {last} ns: the robot side restarted with another clock; following it",
                    Self::RESTART_AFTER
                );
            }
        }
        self.stale_run = 0;
        self.last_ns = Some(stamp_ns);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::StampOrder;

    #[test]
    fn newer_states_pass_older_and_duplicates_do_not() {
        let mut o = StampOrder::default();
        assert!(o.accept(100));
        assert!(o.accept(200));
        assert!(!o.accept(200), "duplicate");
        assert!(!o.accept(150), "out of order");
        assert!(o.accept(201));
    }

    #[test]
    fn a_restarted_clock_is_followed_after_ten_stale_states() {
        let mut o = StampOrder::default();
        assert!(o.accept(1_000_000));
        for t in 1..10 {
            assert!(!o.accept(t), "{t}");
        }
        assert!(o.accept(10), "the tenth in a row is taken");
        assert!(o.accept(11));
        assert!(!o.accept(5));
    }
}
