//! Lockstep mode: one command, one state, as fast as the robot answers (the
//! sim in lockstep). For tests, benchmarks and demonstrations; no pacing.

use crate::daemon::Daemon;
use crate::loopstats::Waiting;
use crate::robot::RobotLink;
use anyhow::Result;
use babble_protocol::flags;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long to poll for the robot's answer before blocking: the robot
/// answers within microseconds, a futex wake-up costs more.
const SPIN: Duration = Duration::from_micros(30);

/// `stall_after`: fault injection for the watchdog test (see
/// `realtime::stall`).
pub fn run(
    d: &mut Daemon,
    link: &mut RobotLink,
    mut seq: u64,
    stop: &AtomicBool,
    stall_after: Option<Duration>,
) -> Result<()> {
    let mut last_tick = Instant::now();
    let stall_at = stall_after.map(|s| last_tick + s);
    d.stats.robot_connected.store(true, Ordering::Relaxed);
    while !stop.load(Ordering::Relaxed) {
        if stall_at.is_some_and(|t| Instant::now() >= t) {
            crate::realtime::stall(stop);
            break;
        }
        d.stats.beat_loop();
        d.stats.beat_learner();
        d.maybe_hang();
        d.stats
            .progress_expected
            .store(d.expects_progress(), Ordering::Relaxed);
        if d.sess.at_safe_point() {
            d.stats.waiting_for(Waiting::REQUESTS);
            d.handle_requests()?;
        }
        d.stats.waiting_for(Waiting::LOG_AND_STATUS);
        d.tick()?;
        if d.paused || d.safety_fault.is_some() {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        let Some((q, mode)) = d.next_safe_command() else {
            continue; // holding: the reason is in status
        };
        seq += 1;
        d.stats.waiting_for(Waiting::SEND_COMMAND);
        link.send(seq, mode, &q)?;
        let st = loop {
            d.stats.waiting_for(Waiting::ROBOT_STATE);
            let answer = link.wait_for(seq, Duration::from_secs(1), SPIN)?;
            d.stats.waiting_for(Waiting::SEND_COMMAND);
            if let Some(st) = answer {
                if st.flags & (flags::ESTOP | flags::DISABLED) == 0 {
                    if d.stats.robot_estop.swap(false, Ordering::Relaxed) {
                        tracing::info!("robot enabled again; resuming");
                        d.reason.clear();
                    }
                    break st;
                }
                // Not executed: hold, and ask again until released.
                if !d.stats.robot_estop.swap(true, Ordering::Relaxed) {
                    d.reason = crate::realtime::ESTOP_REASON.into();
                    tracing::warn!("{}", d.reason);
                    d.publish_status(d.mode());
                }
                d.tick()?;
                d.stats.beat_loop();
                d.stats.beat_learner();
                if stop.load(Ordering::Relaxed) {
                    return Ok(());
                }
                std::thread::sleep(Duration::from_millis(50));
                link.send(seq, mode, &q)?;
                continue;
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            d.stats.beat_loop();
            d.stats.beat_learner();
            if d.stats.robot_connected.swap(false, Ordering::Relaxed) {
                d.reason =
                    "robot silent: no state for 1 s; holding and re-sending the last command"
                        .into();
                tracing::warn!("{}", d.reason);
                d.publish_status(d.mode());
                d.cleanup_dead_peers();
            }
            link.send(seq, mode, &q)?;
        };
        if !d.stats.robot_connected.swap(true, Ordering::Relaxed) {
            d.reason.clear();
            tracing::info!("robot answers again; resuming");
        }
        let now = Instant::now();
        d.stats.period.record((now - last_tick).as_nanos() as u64);
        d.stats.ticks.fetch_add(1, Ordering::Relaxed);
        last_tick = now;
        d.q_now.copy_from_slice(st.q.as_slice());
        d.x_now.copy_from_slice(st.x.as_slice());
        d.stats.waiting_for(Waiting::LEARNER);
        if d.observe(st.x.as_slice())? {
            break;
        }
    }
    Ok(())
}
