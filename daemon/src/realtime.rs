//! Real-time mode: a fixed-rate control loop in its own thread.
//!
//! Each cycle: sleep to an absolute deadline (clock_nanosleep TIMER_ABSTIME),
//! measure period and lateness, count and skip missed cycles (as
//! ros2_control), read states, advance a quintic trajectory toward the
//! current target under the joint velocity limits, send the set-point. When
//! the arm has settled on the target (measured joints within tolerance for a
//! dwell time), the observation goes to the learner; one that did not
//! settle by the settle timeout is counted and tried again, never learned
//! from (`daemon/settle.rs`).
//!
//! Hand-over without locks or allocation: the learner and the loop exchange
//! fixed-size values through lock-free bounded queues (`ArrayQueue`) and the
//! loop wakes the learner with `Thread::unpark` (an atomic and a futex wake).
//! Commands leave through an outbox thread the same way, because iceoryx2
//! 0.10 allocates an `Arc` for every loaned sample it sends (the loop's own
//! reads allocate nothing).
//! Statistics are atomics. After a warm-up second the loop counts its own
//! allocations (counting global allocator) and publishes the count; it must
//! stay 0 (tested).

use crate::alloc_count;
use crate::daemon::Daemon;
use crate::loopstats::{LoopStats, Waiting};
use crate::robot::RobotLink;
use crate::safety;
use anyhow::{anyhow, Result};
use babble_protocol::validate::{Joints, Pos};
use babble_protocol::{flags, mode, JointCommand};
use crossbeam::queue::ArrayQueue;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::Thread;
use std::time::Duration;

#[derive(Debug, Clone)]
pub struct RtConfig {
    pub rate_hz: f64,
    /// SCHED_FIFO priority for the loop thread (None: normal scheduling).
    pub rt_priority: Option<i32>,
    /// Wake this long before each deadline and poll the clock for the rest.
    pub spin: Duration,
    pub mlockall: bool,
    /// Joint velocity limits (rad/s) for trajectories.
    pub max_velocity: Vec<f64>,
    /// Settled: every joint within this of the target (rad)...
    pub settle_tol: f64,
    /// ...for this long (s).
    pub dwell_s: f64,
    /// Take the sample anyway this long after the trajectory ended (s).
    pub settle_timeout_s: f64,
    /// No state for this long: the robot is lost; hold (s).
    pub silence_s: f64,
    /// Every motion to a new target takes at least this long (s).
    pub min_motion_s: f64,
    /// Fault injection for the watchdog test: the loop stops cycling (no
    /// ticks, no commands) this long after it starts.
    pub stall_after: Option<Duration>,
}

#[derive(Debug, Clone, Copy)]
pub struct Target {
    pub q: Joints,
    pub mode: u32,
}

#[derive(Debug, Clone, Copy)]
pub struct Obs {
    pub q: Joints,
    pub x: Pos,
    pub settled: bool,
}

pub struct Shared {
    /// Commands to the outbox thread, which publishes them.
    pub outbox: ArrayQueue<JointCommand>,
    pub outbox_thread: std::sync::OnceLock<Thread>,
    pub to_loop: ArrayQueue<Target>,
    pub to_learner: ArrayQueue<Obs>,
    pub learner: Thread,
    pub stop: Arc<AtomicBool>,
    pub stats: Arc<LoopStats>,
}

pub use babble_protocol::clock::monotonic_ns as now_ns;

fn sleep_until(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: clock_nanosleep with a valid timespec and no remainder pointer;
    // EINTR just ends the sleep early (the loop re-checks the time).
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    };
}

/// Quintic time scaling s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (zero velocity and
/// acceleration at both ends; peak velocity 1.875·Δq/T).
fn quintic(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

struct Trajectory {
    q0: [f64; 16],
    q1: [f64; 16],
    t0: u64,
    duration_ns: u64,
    mode: u32,
}

/// Plans the quintic from `from` to `to` (rad) by babble's trajectory rule
/// ([`babble_robots::motion::motion_s`], which the offline runner times its
/// moves with): at least one period and `min_ns` (scenario
/// `robot.motion_time_s`). `v`: velocity limits (rad/s).
fn plan(from: &[f64], to: &Target, v: &[f64], now: u64, period_ns: u64, min_ns: u64) -> Trajectory {
    let n = from.len();
    let mut q0 = [0.0; 16];
    let mut q1 = [0.0; 16];
    q0[..n].copy_from_slice(from);
    q1[..n].copy_from_slice(to.q.as_slice());
    let t = babble_robots::motion::motion_s(&q0[..n], &q1[..n], &v[..n], 0.0);
    Trajectory {
        q0,
        q1,
        t0: now,
        duration_ns: ((t * 1e9) as u64).max(period_ns).max(min_ns),
        mode: to.mode,
    }
}

/// Requests SCHED_FIFO and mlockall as configured; says loudly what failed.
fn realtime_setup(cfg: &RtConfig, stats: &LoopStats) {
    if cfg.mlockall {
        // SAFETY: plain syscall.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            tracing::error!(
                "mlockall refused ({}): memory may be paged out; run as root or raise LimitMEMLOCK",
                std::io::Error::last_os_error()
            );
        }
    }
    if let Some(p) = cfg.rt_priority {
        let param = libc::sched_param { sched_priority: p };
        // SAFETY: sets the calling thread's policy with a valid param.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            stats.realtime_scheduling.store(true, Ordering::Relaxed);
            tracing::info!(priority = p, "control loop runs with SCHED_FIFO");
        } else {
            tracing::error!(
                "SCHED_FIFO priority {p} refused ({}): the loop runs with normal scheduling and will see millisecond jitter; grant CAP_SYS_NICE / LimitRTPRIO or run as root",
                std::io::Error::from_raw_os_error(rc)
            );
        }
    }
}

/// The control-loop thread.
pub fn control_loop(
    prefix: String,
    joint_limits: Vec<[f64; 2]>,
    workspace: Vec<[f64; 2]>,
    cfg: RtConfig,
    sh: Arc<Shared>,
) -> Result<()> {
    let mut link = RobotLink::open_with(&prefix, &joint_limits, &workspace, false)?;
    realtime_setup(&cfg, &sh.stats);
    let outbox_thread = loop {
        if let Some(t) = sh.outbox_thread.get() {
            break t.clone();
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    // Never blocks: a full queue drops its oldest command (only the newest
    // set-point matters).
    let send = |c: JointCommand| {
        let _ = sh.outbox.force_push(c);
        outbox_thread.unpark();
    };
    let n = joint_limits.len();
    let period_ns = (1e9 / cfg.rate_hz) as u64;
    let silence_ns = (cfg.silence_s * 1e9) as u64;
    let dwell_ns = (cfg.dwell_s * 1e9) as u64;
    let min_motion_ns = (cfg.min_motion_s * 1e9) as u64;
    let settle_timeout_ns = (cfg.settle_timeout_s * 1e9) as u64;
    let warmup_ticks = (cfg.rate_hz as u64).max(10);
    let mut seq = 0u64;
    let mut traj: Option<Trajectory> = None;
    let mut pending: Option<Target> = None;
    let mut hold: Option<[f64; 16]> = None;
    let mut settled_since: Option<u64> = None;
    let mut last_state_ns = 0u64;
    let mut setpoint = [0.0f64; 16];
    // Safety layer, second use: every set-point within the joint limits and
    // at most velocity limit × period from the previous one.
    let mut last_sent = [0.0f64; 16];
    let mut max_step = [0.0f64; 16];
    for (s, v) in max_step.iter_mut().zip(&cfg.max_velocity) {
        *s = v * period_ns as f64 * 1e-9;
    }
    let safe = |sp: &mut [f64], prev: &[f64]| -> bool {
        match safety::clamp_to_limits(sp, &joint_limits) {
            Ok(c) => {
                let c = c + safety::clamp_step(sp, prev, &max_step[..n]);
                if c > 0 {
                    sh.stats
                        .safety_clamped
                        .fetch_add(c as u64, Ordering::Relaxed);
                }
                true
            }
            Err(_) => false, // never sent; the learner checks targets first
        }
    };
    let mut prev = now_ns();
    let mut next = prev + period_ns;
    let mut allocs_at_warmup = 0u64;
    let mut ticks = 0u64;
    let stall_at = cfg.stall_after.map(|d| prev + d.as_nanos() as u64);
    let spin_ns = cfg.spin.as_nanos() as u64;
    while !sh.stop.load(Ordering::Relaxed) {
        sleep_until(next.saturating_sub(spin_ns));
        let mut now = now_ns();
        while now < next && spin_ns > 0 {
            std::hint::spin_loop();
            now = now_ns();
        }
        if stall_at.is_some_and(|t| now >= t) {
            stall(&sh.stop);
            break;
        }
        sh.stats.beat_loop();
        sh.stats.lateness.record(now.saturating_sub(next));
        sh.stats.period.record(now - prev);
        prev = now;
        if now > next + period_ns {
            let missed = (now - next) / period_ns;
            sh.stats.overruns.fetch_add(missed, Ordering::Relaxed);
            next += missed * period_ns;
        }
        next += period_ns;
        ticks += 1;
        sh.stats.ticks.store(ticks, Ordering::Relaxed);
        if ticks == warmup_ticks {
            allocs_at_warmup = alloc_count::this_thread();
        } else if ticks > warmup_ticks {
            sh.stats.allocations_after_warmup.store(
                alloc_count::this_thread() - allocs_at_warmup,
                Ordering::Relaxed,
            );
        }

        link.poll()?;
        let Some(st) = link.latest else {
            // Nothing heard yet: the robot side streams states when idle.
            continue;
        };
        if link.fresh() {
            last_state_ns = now;
        }
        let connected = now - last_state_ns < silence_ns;
        if !connected {
            if sh.stats.robot_connected.swap(false, Ordering::Relaxed) {
                // Abort the motion; it is re-planned from the measured posture.
                if let Some(t) = traj.take() {
                    pending = Some(Target {
                        q: Joints::from_slice(&t.q1[..n]),
                        mode: t.mode,
                    });
                }
            }
            continue; // hold: send nothing
        }
        sh.stats.robot_connected.store(true, Ordering::Relaxed);
        let enabled = st.flags & (flags::ESTOP | flags::DISABLED) == 0;
        if !enabled {
            if !sh.stats.robot_estop.swap(true, Ordering::Relaxed) {
                // Abort the motion; re-planned from the measured posture
                // once the robot is enabled again.
                if let Some(t) = traj.take() {
                    pending = Some(Target {
                        q: Joints::from_slice(&t.q1[..n]),
                        mode: t.mode,
                    });
                }
            }
            continue; // hold: send nothing
        }
        sh.stats.robot_estop.store(false, Ordering::Relaxed);
        if traj.is_none() {
            if pending.is_none() {
                pending = sh.to_loop.pop();
            }
            if let Some(t) = pending.take() {
                traj = Some(plan(
                    st.q.as_slice(),
                    &t,
                    &cfg.max_velocity,
                    now,
                    period_ns,
                    min_motion_ns,
                ));
                last_sent[..n].copy_from_slice(st.q.as_slice());
                settled_since = None;
            }
        }
        let mut finished = false;
        if let Some(t) = &traj {
            let elapsed = now - t.t0;
            let s = quintic(elapsed as f64 / t.duration_ns as f64);
            for j in 0..n {
                setpoint[j] = t.q0[j] + s * (t.q1[j] - t.q0[j]);
            }
            if safe(&mut setpoint[..n], &last_sent[..n]) {
                last_sent[..n].copy_from_slice(&setpoint[..n]);
                seq += 1;
                send(JointCommand::new(
                    seq,
                    if elapsed >= t.duration_ns {
                        t.mode
                    } else {
                        mode::TRAJECTORY
                    },
                    &setpoint[..n],
                    now,
                ));
            }
            if elapsed >= t.duration_ns {
                let err =
                    st.q.as_slice()
                        .iter()
                        .zip(&t.q1[..n])
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                if err <= cfg.settle_tol {
                    let since = *settled_since.get_or_insert(now);
                    finished = now - since >= dwell_ns;
                } else {
                    settled_since = None;
                }
                let timed_out = elapsed >= t.duration_ns + settle_timeout_ns;
                if finished || timed_out {
                    let obs = Obs {
                        q: st.q,
                        x: st.x,
                        settled: finished,
                    };
                    if sh.to_learner.push(obs).is_err() {
                        // Cannot happen with one target outstanding; never block.
                    }
                    sh.learner.unpark();
                    hold = Some(t.q1);
                    finished = true;
                }
            }
        } else if let Some(h) = &hold {
            // Keep streaming the last target so the robot never times out.
            let mut sp = *h;
            if safe(&mut sp[..n], &last_sent[..n]) {
                last_sent[..n].copy_from_slice(&sp[..n]);
                seq += 1;
                send(JointCommand::new(seq, mode::TRAJECTORY, &sp[..n], now));
            }
        }
        if finished {
            traj = None;
        }
    }
    Ok(())
}

/// Fault injection (`--fault-stall-after-s`): stop cycling until asked to
/// stop, as a loop stuck in a driver call would.
pub fn stall(stop: &AtomicBool) {
    tracing::warn!("fault injection: the control loop stalls now (--fault-stall-after-s)");
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub const ESTOP_REASON: &str =
    "robot reports e-stop or disabled: holding (no commands sent) until it is released";

/// The learner side of real-time mode (runs on the daemon's main thread).
///
/// `settle_tol` (rad): an observation that did not settle within it is
/// not learned from ([`Daemon::unsettled`]).
pub fn learn(d: &mut Daemon, sh: &Shared, settle_tol: f64) -> Result<()> {
    let mut outstanding = false;
    // The command under way (rad) and its mode.
    let mut sent = (Joints::from_slice(&[]), 0u32);
    let mut overruns_seen = 0u64;
    let mut last_overrun_check = std::time::Instant::now();
    while !sh.stop.load(Ordering::Relaxed) {
        sh.stats.waiting_for(Waiting::CONTROL_LOOP);
        std::thread::park_timeout(Duration::from_millis(20));
        sh.stats.beat_learner();
        d.maybe_hang();
        sh.stats
            .progress_expected
            .store(d.expects_progress(), Ordering::Relaxed);
        // Before publishing: a hold status must carry its reason.
        let connected = sh.stats.robot_connected.load(Ordering::Relaxed);
        let estop = sh.stats.robot_estop.load(Ordering::Relaxed);
        if !connected && d.reason.is_empty() {
            d.reason = "robot silent: no state for 0.5 s; holding (no commands sent)".into();
            tracing::warn!("{}", d.reason);
            d.cleanup_dead_peers();
        } else if connected && estop && d.reason.is_empty() {
            d.reason = ESTOP_REASON.into();
            tracing::warn!("{}", d.reason);
        } else if connected && !estop && !d.reason.is_empty() {
            tracing::info!("robot answers again and is enabled; resuming");
            d.reason.clear();
        }
        d.tick()?;
        // Overrun bursts: logged here, at most once a second, never by the loop.
        if last_overrun_check.elapsed() >= Duration::from_secs(1) {
            let o = sh.stats.overruns();
            if o > overruns_seen {
                tracing::warn!(
                    new = o - overruns_seen,
                    total = o,
                    "control loop missed cycles"
                );
            }
            overruns_seen = o;
            last_overrun_check = std::time::Instant::now();
        }
        if let Some(obs) = sh.to_learner.pop() {
            outstanding = false;
            d.q_now.copy_from_slice(obs.q.as_slice());
            d.x_now.copy_from_slice(obs.x.as_slice());
            sh.stats.waiting_for(Waiting::LEARNER);
            let stop = if obs.settled {
                d.observe(obs.x.as_slice())?
            } else {
                d.unsettled(obs.q.as_slice(), sent.0.as_slice(), sent.1, settle_tol)?
            };
            if stop {
                return Ok(());
            }
        }
        if !outstanding {
            sh.stats.waiting_for(Waiting::REQUESTS);
            d.handle_requests()?;
            if !d.paused {
                if let Some((q, m)) = d.next_safe_command() {
                    sent = (Joints::from_slice(&q), m);
                    sh.to_loop
                        .push(Target { q: sent.0, mode: m })
                        .map_err(|_| anyhow!("target queue full"))?;
                    outstanding = true;
                }
            }
        }
    }
    Ok(())
}

/// Waits for the first observation (the arm at its start posture).
pub fn first_observation(sh: &Shared, timeout: Duration) -> Result<Obs> {
    let deadline = std::time::Instant::now() + timeout;
    loop {
        if let Some(o) = sh.to_learner.pop() {
            return Ok(o);
        }
        if sh.stop.load(Ordering::Relaxed) {
            return Err(crate::stop::Stopped("while moving to the start posture").into());
        }
        if std::time::Instant::now() > deadline {
            return Err(anyhow!(
                "the arm did not reach its start posture within {:.0} s: is a robot running on this prefix? (start `babble-sim serve` with the same --prefix, or run babbled with --sim)",
                timeout.as_secs_f64()
            ));
        }
        std::thread::park_timeout(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(q: &[f64]) -> Target {
        Target {
            q: Joints::from_slice(q),
            mode: mode::SAMPLE,
        }
    }

    #[test]
    fn a_plan_respects_velocity_limits_and_the_shortest_motion_time() {
        let ms = 1_000_000u64;
        // 0.3 rad at 1 rad/s, planned for 0.75 rad/s: quintic peak velocity
        // 1.875 x mean -> 1.875 * 0.3 / 0.75 = 0.75 s.
        let t = plan(
            &[0.0, 0.0],
            &target(&[0.3, -0.1]),
            &[1.0, 1.0],
            0,
            10 * ms,
            0,
        );
        assert_eq!(t.duration_ns, 750_000_000);
        // The peak set-point step stays within 0.75 * v * period.
        let mut prev = 0.0f64;
        let mut max_step = 0.0f64;
        for k in 1..=76 {
            let s = quintic((k * 10 * ms) as f64 / t.duration_ns as f64);
            let q = 0.3 * s;
            max_step = max_step.max(q - prev);
            prev = q;
        }
        assert!(max_step <= 0.75 * 1.0 * 0.010 + 1e-12, "{max_step}");
        // A 3 s motion time (thesis Baxter) stretches short moves only.
        let t = plan(
            &[0.0, 0.0],
            &target(&[0.3, -0.1]),
            &[1.0, 1.0],
            0,
            10 * ms,
            3000 * ms,
        );
        assert_eq!(t.duration_ns, 3000 * ms);
        let t = plan(&[0.0], &target(&[3.0]), &[1.0], 0, 10 * ms, 3000 * ms);
        assert_eq!(t.duration_ns, 7_500_000_000);
        // Never shorter than one period.
        let t = plan(&[0.0], &target(&[0.0]), &[1.0], 0, 10 * ms, 0);
        assert_eq!(t.duration_ns, 10 * ms);
    }
}
