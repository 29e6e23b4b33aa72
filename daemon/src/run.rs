//! The daemon's life: the robot connection (lockstep or the real-time
//! loop), the learner, the query thread, and the orderly stop.

use crate::checkpoint::Store;
use crate::config::Settings;
use crate::daemon::{self, Daemon, Wiring};
use crate::health;
use crate::loopstats::{LoopStats, Phase};
use crate::queries::{self, Model};
use crate::realtime::{self, RtConfig, Shared, Target};
use crate::recovery::recover_state;
use crate::session::Session;
use crate::startup::{new_learner, pace, query_params, schedule, start_home};
use crate::supervise::spawn_sim;
use crate::{lockstep, robot, status, watchdog};
use anyhow::{anyhow, bail, Context, Result};
use arc_swap::ArcSwap;
use babble_robots::scenario::Scenario;
use crossbeam::queue::ArrayQueue;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Testing only: faults injected to prove the safety nets.
#[derive(Debug, Default, Clone, Copy)]
pub struct Faults {
    /// `--fault-stall-after-s`: the loop stops cycling (stoppable).
    pub stall_after: Option<Duration>,
    /// `--fault-hang-after-s`: the learner thread blocks for good.
    pub hang_after: Option<Duration>,
    /// `--fault-learner`.
    pub learner: Option<daemon::LearnerFault>,
}

/// Sets its flag when dropped: the daemon has finished, whichever way.
struct Finished(Arc<AtomicBool>);

impl Drop for Finished {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// `stop`: set by SIGTERM and SIGINT (registered by `main` first thing),
/// and by the daemon itself to end its threads. `signalled`: set by the
/// signals only; the stop deadline counts from it (an orderly stop, as
/// after `--max-epochs`, takes the time it needs).
pub fn run(
    args: Settings,
    stop: Arc<AtomicBool>,
    signalled: Arc<AtomicBool>,
    faults: Faults,
) -> Result<()> {
    let stats = Arc::new(LoopStats::default());
    let finished = Finished(Arc::new(AtomicBool::new(false)));
    crate::stop::deadline(signalled, finished.0.clone(), stats.clone());
    let (stall_after, fault) = (faults.stall_after, faults.learner);
    let stopped = || stop.load(Ordering::Relaxed);
    let sc = Scenario::load(&args.scenario)?;
    let mut watchdog = watchdog::Watchdog::from_env()?;
    std::fs::create_dir_all(&args.state_dir)
        .with_context(|| format!("creating state directory {}", args.state_dir.display()))?;
    let _sim = if args.sim {
        Some(spawn_sim(&args)?)
    } else {
        None
    };
    stats.set_phase(Phase::RECOVERING);
    let saved = recover_state(&args, &sc, &stopped)?;
    if stopped() {
        return Err(crate::stop::Stopped("during start-up").into());
    }
    stats.set_phase(Phase::CONNECTING);
    let start_q = saved
        .as_ref()
        .map_or(start_home(&sc), |(sess, _)| sess.gb().command().to_vec());
    let (chans, from_queries, verdicts) = queries::channels();
    let wiring = |model| Wiring {
        prefix: args.prefix.clone(),
        max_epochs: args.max_epochs,
        max_movements: args.max_movements,
        joint_limits: sc.robot.limits().to_vec(),
        home: start_home(&sc),
        query: query_params(&sc),
        model,
        from_queries: from_queries.clone(),
        verdicts: verdicts.clone(),
        stats: stats.clone(),
        rate_hz: if args.lockstep {
            f64::NAN
        } else {
            args.rate_hz
        },
    };
    let start_queries =
        |model: queries::SharedModel, chans| -> Result<std::thread::JoinHandle<Result<()>>> {
            let (ready_tx, ready_rx) = crossbeam::channel::bounded(1);
            let (prefix, jl, ws, stop) = (
                args.prefix.clone(),
                sc.robot.limits().to_vec(),
                sc.workspace.clone(),
                stop.clone(),
            );
            let h = std::thread::Builder::new()
                .name("queries".into())
                .spawn(move || queries::run(prefix, jl, ws, model, chans, stop, ready_tx))?;
            ready_rx
                .recv()
                .map_err(|_| anyhow!("query thread died"))?
                .map_err(|e| anyhow!(e))?;
            Ok(h)
        };

    // Once the arm is at its start posture: the learner (x_home observed
    // there), the model snapshot, the query thread and the daemon state.
    let start_daemon = |saved: Option<(Session, Store)>,
                        chans,
                        q: &[f64],
                        x: &[f64]|
     -> Result<(Daemon, std::thread::JoinHandle<Result<()>>)> {
        stats.set_phase(Phase::LEARNER_SETUP);
        let (sess, store) = match saved {
            Some(s) => s,
            None => {
                let l = new_learner(&sc, x)?;
                let store = Store::create(&args.state_dir, &l, args.sync_policy())?;
                (
                    Session::new(l, sc.test.clone(), schedule(&sc), pace(&sc, args.dwell_s)),
                    store,
                )
            }
        };
        let model = Arc::new(ArcSwap::from_pointee(Model::of(
            &sess.learner,
            None,
            query_params(&sc),
            sc.robot.limits(),
            q,
            x,
        )));
        stats.set_phase(Phase::QUERY_SETUP);
        let handle = start_queries(model.clone(), chans)?;
        stats.set_phase(Phase::STATUS_SETUP);
        let d = Daemon::new(sess, store, wiring(model), q.to_vec(), x.to_vec())?;
        Ok((d, handle))
    };
    let (mut d, qthread, rt, health) = if args.lockstep {
        let mut link = robot::RobotLink::open(&args.prefix, sc.robot.limits(), &sc.workspace)?;
        tracing::info!(
            "waiting for the robot on prefix '{}' (lockstep)",
            args.prefix
        );
        let st = link.handshake(
            1,
            &start_q,
            Duration::from_secs_f64(args.connect_timeout_s),
            &|| stop.load(Ordering::Relaxed),
        )?;
        tracing::info!("robot connected on prefix '{}' (lockstep)", args.prefix);
        let (mut d, q) = start_daemon(saved, chans, st.q.as_slice(), st.x.as_slice())?;
        d.fault_injection = fault;
        d.hang_at = faults.hang_after.map(|h| std::time::Instant::now() + h);
        watchdog.ready(&ready_status(&d, &args.prefix), stats.clone(), stop.clone());
        stats.set_phase(Phase::LEARNING);
        let h = health::spawn(
            &args.prefix,
            health::STALL_AFTER,
            stats.clone(),
            stop.clone(),
        );
        let r = lockstep::run(&mut d, &mut link, 1, &stop, stall_after);
        (d, q, r.map(|_| None), h)
    } else {
        let sh = Arc::new(Shared {
            outbox: ArrayQueue::new(4),
            outbox_thread: std::sync::OnceLock::new(),
            to_loop: ArrayQueue::new(2),
            to_learner: ArrayQueue::new(2),
            learner: std::thread::current(),
            stop: stop.clone(),
            stats: stats.clone(),
        });
        let cfg = RtConfig {
            rate_hz: args.rate_hz,
            rt_priority: args.rt_priority,
            spin: Duration::from_micros(args.loop_spin_us),
            mlockall: args.mlockall,
            max_velocity: sc.max_velocity.clone(),
            settle_tol: args.settle_tol,
            dwell_s: args.dwell_s,
            settle_timeout_s: args.settle_timeout_s,
            silence_s: 0.5,
            min_motion_s: sc.motion_time_s,
            stall_after,
        };
        let outbox = {
            let (prefix, sh) = (args.prefix.clone(), sh.clone());
            std::thread::Builder::new()
                .name("outbox".into())
                .spawn(move || robot::outbox(&prefix, &sh.outbox, &sh.stop))?
        };
        let _ = sh.outbox_thread.set(outbox.thread().clone());
        let rt = {
            let (prefix, jl, ws, sh) = (
                args.prefix.clone(),
                sc.robot.limits().to_vec(),
                sc.workspace.clone(),
                sh.clone(),
            );
            std::thread::Builder::new()
                .name("control-loop".into())
                .spawn(move || realtime::control_loop(prefix, jl, ws, cfg, sh))?
        };
        tracing::info!(
            "waiting for the robot on prefix '{}' (real time)",
            args.prefix
        );
        sh.to_loop
            .push(Target {
                q: babble_protocol::validate::Joints::from_slice(&start_q),
                mode: babble_protocol::mode::EXPLOIT,
            })
            .map_err(|_| anyhow!("target queue"))?;
        let first = match realtime::first_observation(
            &sh,
            Duration::from_secs_f64(args.connect_timeout_s + 60.0),
        ) {
            Ok(o) => o,
            Err(e) => {
                stop.store(true, Ordering::Relaxed);
                let _ = rt.join();
                let _ = outbox.join();
                return Err(e);
            }
        };
        tracing::info!(
            "robot connected on prefix '{}'; arm at its start posture ({} Hz loop)",
            args.prefix,
            args.rate_hz
        );
        let (mut d, q) = start_daemon(saved, chans, first.q.as_slice(), first.x.as_slice())?;
        d.fault_injection = fault;
        d.hang_at = faults.hang_after.map(|h| std::time::Instant::now() + h);
        watchdog.ready(&ready_status(&d, &args.prefix), stats.clone(), stop.clone());
        stats.set_phase(Phase::LEARNING);
        // A sample is one motion: allow several before calling it a stall.
        let per_sample = args.settle_timeout_s + sc.motion_time_s + args.dwell_s;
        let stall = health::STALL_AFTER.max(Duration::from_secs_f64(4.0 * per_sample));
        let h = health::spawn(&args.prefix, stall, stats.clone(), stop.clone());
        let r = realtime::learn(&mut d, &sh, args.settle_tol);
        (d, q, r.map(|_| Some((rt, outbox))), h)
    };
    stop.store(true, Ordering::Relaxed);
    stats.set_phase(Phase::STOPPING);
    watchdog.stopping();
    if let Some(h) = health {
        let _ = h.join();
    }
    let rt_thread = match rt {
        Ok(t) => t,
        Err(e) => {
            let _ = qthread.join();
            return Err(e);
        }
    };
    if let Some((t, o)) = rt_thread {
        match t.join() {
            Ok(r) => r?,
            Err(_) => bail!("control-loop thread panicked"),
        }
        match o.join() {
            Ok(r) => r?,
            Err(_) => bail!("outbox thread panicked"),
        }
        let allocs = stats.allocations_after_warmup.load(Ordering::Relaxed);
        tracing::info!(
            allocations_after_warmup = allocs,
            overruns = stats.overruns(),
            ticks = stats.ticks(),
            "control loop stopped"
        );
    }
    let final_status = d.finish()?;
    if let Some(p) = &args.status_out {
        let mut j = status::to_json(&final_status);
        j["loop"]["allocations_after_warmup"] = stats
            .allocations_after_warmup
            .load(Ordering::Relaxed)
            .into();
        j["loop"]["realtime_scheduling"] = stats.realtime_scheduling.load(Ordering::Relaxed).into();
        j["loop"]["period_max_us"] = (stats.period.max() as f64 / 1e3).into();
        j["loop"]["lateness_max_us"] = (stats.lateness.max() as f64 / 1e3).into();
        j["safety_clamped"] = stats.safety_clamped.load(Ordering::Relaxed).into();
        std::fs::write(p, serde_json::to_string_pretty(&j)? + "\n")
            .with_context(|| format!("writing {}", p.display()))?;
    }
    match qthread.join() {
        Ok(r) => r?,
        Err(_) => bail!("query thread panicked"),
    }
    tracing::info!("stopped cleanly");
    Ok(())
}

/// `STATUS=` text for `systemctl status` once ready.
fn ready_status(d: &Daemon, prefix: &str) -> String {
    format!(
        "learning: epoch {}, {} samples, prefix '{prefix}'",
        d.sess.learner.epoch(),
        d.sess.learner.samples(),
    )
}
