//! babbled: the babble daemon. Hosts the learner, drives the robot over
//! iceoryx2 (lockstep, or a fixed-rate real-time control loop), serves
//! IK/FK/demo/control queries and publishes status.

mod alloc_count;
mod checkpoint;
mod daemon;
mod histogram;
mod lockstep;
mod loopstats;
mod queries;
mod realtime;
mod robot;
mod session;
mod status;

use anyhow::{anyhow, bail, Context, Result};
use arc_swap::ArcSwap;
use babble::GoalBabbling;
use babble_sim::experiment::run_seed;
use babble_sim::scenario::Scenario;
use clap::Parser;
use crossbeam::queue::ArrayQueue;
use daemon::{Daemon, Wiring};
use loopstats::LoopStats;
use queries::Model;
use realtime::{RtConfig, Shared, Target};
use session::Session;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[global_allocator]
static ALLOC: alloc_count::Counting = alloc_count::Counting;

#[derive(Parser, Debug)]
#[command(
    name = "babbled",
    version,
    about = "babble daemon: online goal-babbling learner driving a robot over iceoryx2"
)]
struct Args {
    /// Scenario file (robot limits, goals, learning parameters).
    #[arg(long)]
    scenario: PathBuf,
    /// Service-name prefix (one babble instance per prefix).
    #[arg(long, default_value = "babble")]
    prefix: String,
    /// Directory for checkpoints (created if missing).
    #[arg(long)]
    state_dir: PathBuf,
    /// Lockstep: one command, one state, as fast as the robot answers.
    #[arg(long)]
    lockstep: bool,
    /// Control-loop rate in real-time mode (Hz).
    #[arg(long, default_value_t = 100.0)]
    rate_hz: f64,
    /// Real-time mode: run the control loop with SCHED_FIFO at this priority (1-99).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// Real-time mode: lock all memory (mlockall).
    #[arg(long)]
    mlockall: bool,
    /// Real-time mode: settled when every joint is within this of the target (rad).
    #[arg(long, default_value_t = 2e-3)]
    settle_tol: f64,
    /// Real-time mode: ...for this long (s).
    #[arg(long, default_value_t = 0.05)]
    dwell_s: f64,
    /// Stop cleanly after this many epochs.
    #[arg(long)]
    max_epochs: Option<u64>,
    /// Start `babble-sim serve` on the same scenario and prefix as a child.
    #[arg(long)]
    sim: bool,
    /// On a clean stop, write the final status JSON here.
    #[arg(long)]
    status_out: Option<PathBuf>,
    /// Seconds to wait for the robot before giving up.
    #[arg(long, default_value_t = 10.0)]
    connect_timeout_s: f64,
}

struct SimChild(Child);

impl Drop for SimChild {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let deadline = Instant::now() + Duration::from_secs(3);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_sim(args: &Args) -> Result<SimChild> {
    let exe = std::env::current_exe()?;
    let local = exe.with_file_name("babble-sim");
    let program = if local.exists() {
        local
    } else {
        PathBuf::from("babble-sim")
    };
    let mut cmd = Command::new(&program);
    cmd.args(["serve", "--scenario"])
        .arg(&args.scenario)
        .args(["--prefix", &args.prefix]);
    if args.lockstep {
        cmd.arg("--lockstep");
    }
    let child = cmd.spawn().with_context(|| {
        format!(
            "starting {} (build it with `cargo build -p babble-sim`)",
            program.display()
        )
    })?;
    tracing::info!(pid = child.id(), "started babble-sim as the robot");
    Ok(SimChild(child))
}

fn main() {
    tracing_subscriber::fmt()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .init();
    if let Err(e) = run(Args::parse()) {
        eprintln!("babbled: {e:#}");
        std::process::exit(1);
    }
}

fn new_learner(sc: &Scenario, saved: Option<GoalBabbling>, x_home: &[f64]) -> Result<GoalBabbling> {
    Ok(match saved {
        Some(gb) => gb,
        None => {
            let seed = run_seed(sc.seed, sc.learning.signal, 0);
            let (gb, added) = GoalBabbling::new(
                sc.learning.clone(),
                sc.robot.limits().to_vec(),
                &sc.home,
                x_home,
                sc.train.clone(),
                seed,
            )?;
            if added {
                tracing::info!("x_home {x_home:?} added as a training goal");
            }
            gb
        }
    })
}

fn run(args: Args) -> Result<()> {
    let sc = Scenario::load(&args.scenario)?;
    if !args.lockstep && !(args.rate_hz > 0.0 && args.rate_hz <= 10_000.0) {
        bail!("--rate-hz {}: must lie in (0, 10000]", args.rate_hz);
    }
    std::fs::create_dir_all(&args.state_dir)
        .with_context(|| format!("creating state directory {}", args.state_dir.display()))?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let _sim = if args.sim {
        Some(spawn_sim(&args)?)
    } else {
        None
    };
    let saved = checkpoint::load(&args.state_dir)?;
    if let Some(gb) = &saved {
        tracing::info!(
            epoch = gb.epoch(),
            samples = gb.samples(),
            "resuming from {}",
            checkpoint::path(&args.state_dir).display()
        );
    }
    let start_q = saved
        .as_ref()
        .map_or(sc.home.clone(), |gb| gb.command().to_vec());
    let stats = Arc::new(LoopStats::default());
    let (chans, from_queries, verdicts) = queries::channels();
    let wiring = |model| Wiring {
        prefix: args.prefix.clone(),
        state_dir: args.state_dir.clone(),
        max_epochs: args.max_epochs,
        joint_limits: sc.robot.limits().to_vec(),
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
    let start_daemon = |saved,
                        chans,
                        q: &[f64],
                        x: &[f64]|
     -> Result<(Daemon, std::thread::JoinHandle<Result<()>>)> {
        let gb = new_learner(&sc, saved, x)?;
        let model = Arc::new(ArcSwap::from_pointee(Model {
            llm: gb.llm().clone(),
            joint_limits: sc.robot.limits().to_vec(),
        }));
        let handle = start_queries(model.clone(), chans)?;
        let d = Daemon::new(
            Session::new(gb, sc.test.clone()),
            wiring(model),
            q.to_vec(),
            x.to_vec(),
        )?;
        Ok((d, handle))
    };
    let (mut d, qthread, rt) = if args.lockstep {
        let mut link = robot::RobotLink::open(&args.prefix, sc.robot.limits(), &sc.workspace)?;
        let st = link.handshake(
            1,
            &start_q,
            Duration::from_secs_f64(args.connect_timeout_s),
            &|| stop.load(Ordering::Relaxed),
        )?;
        tracing::info!("robot connected on prefix '{}' (lockstep)", args.prefix);
        let (mut d, q) = start_daemon(saved, chans, st.q.as_slice(), st.x.as_slice())?;
        let r = lockstep::run(&mut d, &mut link, 1, &stop);
        (d, q, r.map(|_| None))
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
            mlockall: args.mlockall,
            max_velocity: sc.max_velocity.clone(),
            settle_tol: args.settle_tol,
            dwell_s: args.dwell_s,
            settle_timeout_s: 2.0,
            silence_s: 0.5,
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
        sh.to_loop
            .push(Target {
                q: babble::protocol::validate::Joints::from_slice(&start_q),
                mode: babble::protocol::mode::EXPLOIT,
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
        let r = realtime::learn(&mut d, &sh);
        (d, q, r.map(|_| Some((rt, outbox))))
    };
    stop.store(true, Ordering::Relaxed);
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
