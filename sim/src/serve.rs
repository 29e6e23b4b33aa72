//! `babble-sim serve`: the robot side over iceoryx2. Executes joint commands
//! on the scenario's arm and publishes measured joints and the observed
//! end-effector position.
//!
//! - Lockstep: every command is executed at once and answered by exactly one
//!   state (same sequence number).
//! - Real time: each command moves the joints toward the commanded posture,
//!   limited by the joint velocity limits over the time since the previous
//!   command; one state per command. Without commands the arm holds still and
//!   its state is streamed at 10 Hz (sequence number 0).
//!
//! Commands are validated (version, joint count, finiteness); a refused one
//! is logged and answered with the unchanged posture. A finite command beyond
//! a joint limit is clamped to the limits (and logged).

use anyhow::{anyhow, Result};
use babble_protocol::clock::monotonic_ns;
use babble_protocol::services::{self, COMMAND, STATE};
use babble_protocol::validate::{validate, Joints, Limits, ProtocolError, Valid};
use babble_protocol::{flags, JointCommand, RobotState};
use babble_robots::scenario::Scenario;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

pub struct ServeOptions {
    pub prefix: String,
    pub lockstep: bool,
    /// Observation noise std (m); `None` = the scenario's.
    pub noise_m: Option<f64>,
    pub seed: u64,
    /// Fault injection: a sagging joint 0 (never settles on a target).
    pub sag: Option<Sag>,
    /// systemd's notification socket (`Type=notify`): `READY=1` once the
    /// services are up, `STOPPING=1` on the way out.
    pub notifier: Option<babble_protocol::sd_notify::Notifier>,
}

/// Joint 0 stops `rad` short of each commanded posture (toward the middle
/// of its range), for `for_s` seconds after the first command (None: for
/// good). Real time only.
#[derive(Debug, Clone, Copy)]
pub struct Sag {
    pub rad: f64,
    pub for_s: Option<f64>,
}

pub fn serve(sc: &Scenario, opt: &ServeOptions, stop: &AtomicBool) -> Result<()> {
    let node = services::node::<ipc::Service>("babble-sim").map_err(|e| anyhow!(e))?;
    let cmd_srv =
        services::pubsub::<_, JointCommand>(&node, &opt.prefix, COMMAND, services::COMMAND_BUFFER)
            .map_err(|e| anyhow!(e))?;
    let state_srv =
        services::pubsub::<_, RobotState>(&node, &opt.prefix, STATE, services::STATE_BUFFER)
            .map_err(|e| anyhow!(e))?;
    let cmd_ev = services::event(&node, &opt.prefix, COMMAND).map_err(|e| anyhow!(e))?;
    let state_ev = services::event(&node, &opt.prefix, STATE).map_err(|e| anyhow!(e))?;
    let commands = cmd_srv
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("command subscriber: {e:?}"))?;
    let states = state_srv
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("state publisher: {e:?}"))?;
    let wake = cmd_ev
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("command listener: {e:?}"))?;
    let notify = state_ev
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("state notifier: {e:?}"))?;
    let demos = DemoSchedule::new(&node, sc, &opt.prefix)?;

    let limits = Limits {
        joints: sc.robot.dof(),
        dim: sc.robot.dim(),
        joint_limits: sc.robot.limits(),
        workspace: &sc.workspace,
    };
    let noise = opt.noise_m.unwrap_or(sc.noise_m);
    let mut rng = babble::support::seeds::sim_noise(opt.seed);
    let mut q = sc.home.clone();
    let mut x = vec![0.0; sc.robot.dim()];
    let mut last = Instant::now();
    let mut refused = 0u64;
    // Commands received, by mode (sample, exploit, trajectory, other).
    let mut received = [0u64; 4];
    let mut last_published = Instant::now();
    let mut first_command: Option<Instant> = None;
    let mut sag_over = false;
    // A simulated e-stop: SIGUSR1 engages it, SIGUSR2 releases it. While
    // engaged the arm ignores commands and holds; states carry flags::ESTOP.
    let (estop_on, estop_off) = (
        std::sync::Arc::new(AtomicBool::new(false)),
        std::sync::Arc::new(AtomicBool::new(false)),
    );
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, estop_on.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGUSR2, estop_off.clone())?;
    let estop = std::cell::Cell::new(false);
    // One state: measured joints and the observed (noisy) end-effector position.
    let mut publish = |seq: u64, q: &[f64]| -> Result<()> {
        sc.robot.fk(q, &mut x);
        if noise > 0.0 {
            for v in x.iter_mut() {
                *v += noise * rng.normal();
            }
        }
        let st = RobotState::new(
            seq,
            flags::JOINTS_VALID
                | flags::POSITION_VALID
                | if estop.get() { flags::ESTOP } else { 0 },
            q,
            &x,
            monotonic_ns(),
        );
        states
            .send_copy(st)
            .map_err(|e| anyhow!("sending state: {e:?}"))?;
        notify
            .notify()
            .map_err(|e| anyhow!("notifying state: {e:?}"))?;
        Ok(())
    };
    tracing::info!(prefix = %opt.prefix, lockstep = opt.lockstep, noise_m = noise, "babble-sim serving {}", sc.name);
    let tell = |msg: &str| {
        if let Some(n) = &opt.notifier {
            if let Err(e) = n.notify(msg) {
                tracing::warn!("sd_notify {msg:?}: {e}");
            }
        }
    };
    tell(&format!(
        "READY=1\nSTATUS=serving {} on prefix '{}'",
        sc.name, opt.prefix
    ));
    while !stop.load(Ordering::Relaxed) {
        if estop_on.swap(false, Ordering::Relaxed) && !estop.get() {
            tracing::warn!("e-stop engaged (SIGUSR1): ignoring commands, holding");
            estop.set(true);
        }
        if estop_off.swap(false, Ordering::Relaxed) && estop.get() {
            tracing::warn!("e-stop released (SIGUSR2)");
            estop.set(false);
        }
        if let Some(d) = &demos {
            d.poll()?;
        }
        let mut arrived = false;
        if opt.lockstep {
            // The daemon's next command usually follows within tens of
            // microseconds; poll briefly before blocking (lockstep only).
            let until = Instant::now() + Duration::from_micros(60);
            while Instant::now() < until && !arrived {
                arrived = commands.has_samples().unwrap_or(true);
                if !arrived {
                    std::hint::spin_loop();
                }
            }
        }
        // A command seen while polling is answered first; its wake-up
        // event is drained after the answer (below), so neither the
        // daemon's notify nor this read lies on the round trip.
        if !arrived {
            match wake.timed_wait(|_| {}, Duration::from_millis(50)) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(anyhow!("waiting for commands: {e:?}")),
            }
        }
        while let Some(sample) = commands
            .receive()
            .map_err(|e| anyhow!("receiving a command: {e:?}"))?
        {
            let cmd = *sample;
            drop(sample);
            received[(cmd.mode as usize).min(3)] += 1;
            // Where the command asks the arm to go; None: refused, hold.
            let target = match validate(&cmd, &limits) {
                Ok(Valid::Command { q: target, .. }) => Some(target),
                Ok(_) => unreachable!("a command validates to a command"),
                Err(ProtocolError::JointLimit { .. }) => {
                    // Finite and of the right size, but beyond a limit: the
                    // arm goes as far as its limits allow.
                    refused += 1;
                    if refused <= 10 || refused.is_power_of_two() {
                        tracing::warn!(
                            seq = cmd.seq,
                            clamped = refused,
                            "command outside the joint limits; clamped"
                        );
                    }
                    let n = q.len();
                    let mut t = cmd.q;
                    for (v, [lo, hi]) in t[..n].iter_mut().zip(sc.robot.limits()) {
                        *v = v.clamp(*lo, *hi);
                    }
                    Some(Joints::from_slice(&t[..n]))
                }
                Err(e) => {
                    refused += 1;
                    if refused <= 10 || refused.is_power_of_two() {
                        tracing::warn!(
                            seq = cmd.seq,
                            refused,
                            "refused command: {e}; holding posture"
                        );
                    }
                    None
                }
            };
            if let Some(target) = target.filter(|_| !estop.get()) {
                if opt.lockstep {
                    q.copy_from_slice(target.as_slice());
                } else {
                    let dt = last.elapsed().as_secs_f64().min(0.1);
                    let since = *first_command.get_or_insert_with(Instant::now);
                    let mut to = target;
                    let sagging = opt
                        .sag
                        .filter(|s| s.for_s.is_none_or(|t| since.elapsed().as_secs_f64() < t));
                    if opt.sag.is_some() && sagging.is_none() && !sag_over {
                        sag_over = true;
                        tracing::info!("fault injection over: joint 0 no longer sags");
                    }
                    if let Some(s) = sagging {
                        let [lo, hi] = sc.robot.limits()[0];
                        let mut t = to.as_slice().to_vec();
                        t[0] = if t[0] > 0.5 * (lo + hi) {
                            t[0] - s.rad
                        } else {
                            t[0] + s.rad
                        }
                        .clamp(lo, hi);
                        to = Joints::from_slice(&t);
                    }
                    for ((qi, t), v) in q.iter_mut().zip(to.as_slice()).zip(&sc.max_velocity) {
                        let step = v * dt;
                        *qi += (t - *qi).clamp(-step, step);
                    }
                }
            }
            last = Instant::now();
            publish(cmd.seq, &q)?;
            last_published = Instant::now();
        }
        if arrived {
            match wake.try_wait(|_| {}) {
                Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
                Err(e) => return Err(anyhow!("draining command wake-ups: {e:?}")),
            }
        }
        // Real time: stream the held posture at 10 Hz while no commands come,
        // so a controller can see where the arm is before commanding it.
        if !opt.lockstep && last_published.elapsed() >= Duration::from_millis(100) {
            publish(0, &q)?;
            last_published = Instant::now();
        }
    }
    tracing::info!(
        samples = received[0],
        exploit = received[1],
        trajectory = received[2],
        other = received[3],
        refused,
        "babble-sim stopping: {} commands received",
        received.iter().sum::<u64>()
    );
    tell("STOPPING=1");
    Ok(())
}

/// The robot's perception of a human: publishes the scenario's `[[demos]]`
/// on `demo_observed` once the daemon's status reports their epoch.
struct DemoSchedule {
    pending: std::cell::RefCell<Vec<(Vec<f64>, u64)>>,
    status: iceoryx2::port::subscriber::Subscriber<ipc::Service, babble_protocol::Status, ()>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, babble_protocol::Position, ()>,
    wake: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

impl DemoSchedule {
    fn new(node: &Node<ipc::Service>, sc: &Scenario, prefix: &str) -> Result<Option<Self>> {
        if sc.demos.is_empty() {
            return Ok(None);
        }
        let status = services::pubsub::<_, babble_protocol::Status>(
            node,
            prefix,
            services::STATUS,
            services::STATUS_BUFFER,
        )
        .map_err(|e| anyhow!(e))?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("status subscriber: {e:?}"))?;
        let publisher = services::pubsub::<_, babble_protocol::Position>(
            node,
            prefix,
            services::DEMO_OBSERVED,
            services::STATE_BUFFER,
        )
        .map_err(|e| anyhow!(e))?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("demo_observed publisher: {e:?}"))?;
        let wake = services::event(node, prefix, services::QUERY)
            .map_err(|e| anyhow!(e))?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("query notifier: {e:?}"))?;
        Ok(Some(DemoSchedule {
            pending: std::cell::RefCell::new(sc.demos.clone()),
            status,
            publisher,
            wake,
        }))
    }

    fn poll(&self) -> Result<()> {
        let mut epoch = None;
        while let Some(s) = self
            .status
            .receive()
            .map_err(|e| anyhow!("status receive: {e:?}"))?
        {
            epoch = Some(s.epoch);
        }
        let Some(epoch) = epoch else { return Ok(()) };
        let mut pending = self.pending.borrow_mut();
        let due: Vec<Vec<f64>> = pending
            .iter()
            .filter(|(_, e)| *e <= epoch)
            .map(|(g, _)| g.clone())
            .collect();
        pending.retain(|(_, e)| *e > epoch);
        for g in due {
            tracing::info!(epoch, "a human demonstrates goal {g:?}");
            self.publisher
                .send_copy(babble_protocol::Position::new(&g))
                .map_err(|e| anyhow!("demo_observed send: {e:?}"))?;
            self.wake
                .notify()
                .map_err(|e| anyhow!("query notify: {e:?}"))?;
        }
        Ok(())
    }
}
