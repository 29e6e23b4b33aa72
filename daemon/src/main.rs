//! babbled: the babble daemon. Hosts the learner, drives the robot over
//! iceoryx2, serves IK/FK/demo/control queries and publishes status.

mod checkpoint;
mod histogram;
mod queries;
mod robot;
mod session;
mod status;

use anyhow::{anyhow, bail, Context, Result};
use arc_swap::ArcSwap;
use babble::protocol::services::{self, STATUS};
use babble::protocol::validate::Control;
use babble::protocol::{
    answer, run_mode, verdict, Status, Text, MAX_DIM, MAX_JOINTS, PROTOCOL_VERSION,
};
use babble::GoalBabbling;
use babble_sim::experiment::run_seed;
use babble_sim::scenario::Scenario;
use clap::Parser;
use histogram::Histogram;
use iceoryx2::prelude::*;
use queries::{control_answer, demo_verdict, Model, ToLoop};
use session::{DemoTry, Event, Session, Verdict};
use std::path::PathBuf;
use std::process::{Child, Command};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Lockstep only: how long to poll for the robot's answer before blocking.
const LOCKSTEP_SPIN: Duration = Duration::from_micros(30);

/// Period of automatic checkpoints.
const CHECKPOINT_EVERY: Duration = Duration::from_secs(5);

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
    /// Control-loop rate for real-time mode (Hz).
    #[arg(long, default_value_t = 100.0)]
    rate_hz: f64,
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

fn status_message(
    sess: &Session,
    mode: u32,
    connected: bool,
    q: &[f64],
    x: &[f64],
    reason: &str,
    last_demo: &str,
    period: &Histogram,
    rate_hz: f64,
    ticks: u64,
) -> Status {
    let mut s = Status {
        version: PROTOCOL_VERSION,
        mode,
        epoch: sess.gb.epoch(),
        samples: sess.gb.samples(),
        val_rmse_m: sess.val_rmse_m,
        test_rmse_m: sess.test_rmse_m,
        prototypes: sess.gb.llm().len() as u32,
        units: 0,
        branch: 0,
        robot_connected: connected as u32,
        joints: q.len().min(MAX_JOINTS) as u32,
        dim: x.len().min(MAX_DIM) as u32,
        q: [0.0; MAX_JOINTS],
        x: [0.0; MAX_DIM],
        rate_hz,
        period_p50_us: period.quantile(0.5) as f64 / 1e3,
        period_p99_us: period.quantile(0.99) as f64 / 1e3,
        lateness_p99_us: f64::NAN,
        overruns: 0,
        ticks,
        reason: Text::new(reason),
        last_demo: Text::new(last_demo),
    };
    s.q[..s.joints as usize].copy_from_slice(&q[..s.joints as usize]);
    s.x[..s.dim as usize].copy_from_slice(&x[..s.dim as usize]);
    s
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

fn run(args: Args) -> Result<()> {
    let sc = Scenario::load(&args.scenario)?;
    if !args.lockstep {
        bail!("real-time mode (--rate-hz without --lockstep) is not in this build yet; run with --lockstep");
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

    let mut link = robot::RobotLink::open(&args.prefix, sc.robot.limits(), &sc.workspace)?;
    let saved = checkpoint::load(&args.state_dir)?;
    let mut seq = 1u64;
    let first = saved
        .as_ref()
        .map_or(sc.home.clone(), |gb| gb.command().to_vec());
    let st = link.handshake(
        seq,
        &first,
        Duration::from_secs_f64(args.connect_timeout_s),
        &|| stop.load(Ordering::Relaxed),
    )?;
    tracing::info!("robot connected on prefix '{}'", args.prefix);
    let gb = match saved {
        Some(gb) => {
            tracing::info!(
                epoch = gb.epoch(),
                samples = gb.samples(),
                "resumed from {}",
                checkpoint::path(&args.state_dir).display()
            );
            gb
        }
        None => {
            let seed = run_seed(sc.seed, sc.learning.signal, 0);
            let (gb, added) = GoalBabbling::new(
                sc.learning.clone(),
                sc.robot.limits().to_vec(),
                &sc.home,
                st.x.as_slice(),
                sc.train.clone(),
                seed,
            )?;
            if added {
                tracing::info!("x_home {:?} added as a training goal", st.x.as_slice());
            }
            gb
        }
    };
    let mut sess = Session::new(gb, sc.test.clone());

    // Query thread.
    let model: queries::SharedModel = Arc::new(ArcSwap::from_pointee(Model {
        llm: sess.gb.llm().clone(),
        joint_limits: sc.robot.limits().to_vec(),
    }));
    let (chans, from_queries, verdict_tx) = queries::channels();
    let (ready_tx, ready_rx) = crossbeam::channel::bounded(1);
    let qthread = {
        let (prefix, jl, ws, model, stop) = (
            args.prefix.clone(),
            sc.robot.limits().to_vec(),
            sc.workspace.clone(),
            model.clone(),
            stop.clone(),
        );
        std::thread::Builder::new()
            .name("queries".into())
            .spawn(move || queries::run(prefix, jl, ws, model, chans, stop, ready_tx))?
    };
    ready_rx
        .recv()
        .map_err(|_| anyhow!("query thread died"))?
        .map_err(|e| anyhow!(e))?;

    let node = services::node::<ipc::Service>("babbled-status").map_err(|e| anyhow!(e))?;
    let status_pub =
        services::pubsub::<_, Status>(&node, &args.prefix, STATUS, services::STATUS_BUFFER)
            .map_err(|e| anyhow!(e))?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow!("status publisher: {e:?}"))?;
    let status_ev = services::event(&node, &args.prefix, STATUS)
        .map_err(|e| anyhow!(e))?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow!("status notifier: {e:?}"))?;

    let period = Histogram::default();
    let mut paused = false;
    let mut connected = true;
    let mut reason = String::new();
    let mut last_demo = String::new();
    let mut last_status = Instant::now() - Duration::from_secs(1);
    let mut last_snapshot = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut last_tick = Instant::now();
    let mut ticks = 0u64;
    let mut q_now = st.q.as_slice().to_vec();
    let mut x_now = st.x.as_slice().to_vec();
    let rate = f64::NAN; // lockstep: no fixed rate
    let mut result: Result<()> = Ok(());

    'main: while !stop.load(Ordering::Relaxed) {
        // Requests from the query thread, handled at safe points only.
        if sess.at_safe_point() {
            while let Ok(msg) = from_queries.try_recv() {
                match msg {
                    ToLoop::Demo { id, goal } => sess.demo(DemoTry { id, goal }),
                    ToLoop::Control(c, reply) => {
                        let a = match c {
                            Control::Pause => {
                                paused = true;
                                tracing::info!("paused by a client");
                                control_answer(answer::OK, "paused", &[])
                            }
                            Control::Resume => {
                                paused = false;
                                tracing::info!("resumed by a client");
                                control_answer(answer::OK, "resumed", &[])
                            }
                            Control::Save => match checkpoint::save(&args.state_dir, &sess.gb) {
                                Ok(()) => control_answer(
                                    answer::OK,
                                    &format!(
                                        "saved {}",
                                        checkpoint::path(&args.state_dir).display()
                                    ),
                                    &[],
                                ),
                                Err(e) => control_answer(
                                    answer::REJECTED,
                                    &format!("save failed: {e:#}"),
                                    &[],
                                ),
                            },
                            Control::SetHome { .. } => control_answer(
                                answer::UNAVAILABLE,
                                "solution branches (home postures) arrive with the OARBF, issue #5",
                                &[],
                            ),
                            Control::AddGoal(x) => match sess.gb.add_goal(x.as_slice()) {
                                Ok(i) => {
                                    control_answer(answer::OK, &format!("goal {i}"), &[i as f64])
                                }
                                Err(e) => control_answer(answer::REJECTED, &e.to_string(), &[]),
                            },
                            Control::RemoveGoal(i) => match sess.gb.remove_goal(i as usize) {
                                Ok(()) => {
                                    control_answer(answer::OK, &format!("removed goal {i}"), &[])
                                }
                                Err(e) => control_answer(answer::REJECTED, &e.to_string(), &[]),
                            },
                            Control::ListGoals => {
                                let flat: Vec<f64> =
                                    sess.gb.goals().iter().flatten().copied().collect();
                                control_answer(
                                    answer::OK,
                                    &format!("{} goals", sess.gb.goals().len()),
                                    &flat,
                                )
                            }
                        };
                        let _ = reply.send(a);
                    }
                }
            }
        }
        let mode = if paused {
            run_mode::PAUSED
        } else if !connected {
            run_mode::HOLD
        } else {
            run_mode::INTRINSIC
        };
        if last_status.elapsed() >= Duration::from_millis(250) {
            let s = status_message(
                &sess, mode, connected, &q_now, &x_now, &reason, &last_demo, &period, rate, ticks,
            );
            let _ = status_pub.send_copy(s);
            let _ = status_ev.notify();
            last_status = Instant::now();
        }
        if paused {
            std::thread::sleep(Duration::from_millis(20));
            continue;
        }
        // One lockstep cycle: command, state, learn.
        let (q, mode_code) = {
            let (q, m) = sess.next_command();
            (q.to_vec(), m)
        };
        seq += 1;
        link.send(seq, mode_code, &q)?;
        let st = loop {
            match link.wait_for(seq, Duration::from_secs(1), LOCKSTEP_SPIN)? {
                Some(st) => break st,
                None => {
                    if stop.load(Ordering::Relaxed) {
                        break 'main;
                    }
                    if connected {
                        connected = false;
                        reason = "robot silent: no state for 1 s; holding and re-sending the last command".into();
                        tracing::warn!("{reason}");
                        let s = status_message(
                            &sess,
                            run_mode::HOLD,
                            false,
                            &q_now,
                            &x_now,
                            &reason,
                            &last_demo,
                            &period,
                            rate,
                            ticks,
                        );
                        let _ = status_pub.send_copy(s);
                        let _ = status_ev.notify();
                    }
                    link.send(seq, mode_code, &q)?;
                }
            }
        };
        if !connected {
            connected = true;
            reason.clear();
            tracing::info!("robot answers again; resuming");
        }
        ticks += 1;
        let now = Instant::now();
        period.record((now - last_tick).as_nanos() as u64);
        last_tick = now;
        q_now.copy_from_slice(st.q.as_slice());
        x_now.copy_from_slice(st.x.as_slice());
        match sess.observe(st.x.as_slice()) {
            Ok(None) => {}
            Ok(Some(Event::Epoch {
                epoch,
                samples,
                val_rmse_m,
                test_rmse_m,
            })) => {
                tracing::info!(
                    epoch,
                    samples,
                    prototypes = sess.gb.llm().len(),
                    "epoch {epoch}: validation RMSE {:.2} mm, test RMSE {:.2} mm",
                    val_rmse_m * 1e3,
                    test_rmse_m * 1e3
                );
                let s = status_message(
                    &sess,
                    run_mode::INTRINSIC,
                    connected,
                    &q_now,
                    &x_now,
                    &reason,
                    &last_demo,
                    &period,
                    rate,
                    ticks,
                );
                let _ = status_pub.send_copy(s);
                let _ = status_ev.notify();
                last_status = Instant::now();
                // At most every CHECKPOINT_EVERY (fsync costs milliseconds);
                // also on `save` and at a clean stop. Issue #7 adds the log.
                if last_checkpoint.elapsed() >= CHECKPOINT_EVERY {
                    if let Err(e) = checkpoint::save(&args.state_dir, &sess.gb) {
                        tracing::error!("checkpoint failed: {e:#}");
                    }
                    last_checkpoint = Instant::now();
                }
                if args.max_epochs.is_some_and(|m| epoch >= m) {
                    tracing::info!("reached --max-epochs {epoch}; stopping");
                    break;
                }
            }
            Ok(Some(Event::Demo {
                id,
                goal,
                verdict: v,
            })) => {
                let msg = match &v {
                    Verdict::Known { error_m } => {
                        last_demo = format!("{goal:?}: known ({:.1} mm)", error_m * 1e3);
                        demo_verdict(
                            verdict::KNOWN,
                            *error_m,
                            0.0,
                            0.0,
                            "reached already: exploiting, nothing to learn",
                        )
                    }
                    Verdict::Novel {
                        error_m,
                        nd,
                        nnd,
                        added_as_goal,
                    } => {
                        last_demo = format!(
                            "{goal:?}: novel ({:.1} mm, ND {nd:.2}, NND {nnd:.2})",
                            error_m * 1e3
                        );
                        demo_verdict(
                            verdict::NOVEL,
                            *error_m,
                            *nd,
                            *nnd,
                            &format!("novel: added as training goal {added_as_goal}"),
                        )
                    }
                    Verdict::NoStatistics => {
                        last_demo = format!("{goal:?}: no statistics yet");
                        demo_verdict(verdict::REJECTED, f64::NAN, 0.0, 0.0, "no error statistics yet (first epoch not finished); demonstrate again shortly")
                    }
                };
                tracing::info!("demonstrated goal {last_demo}");
                let _ = verdict_tx.send((id, msg));
            }
            Err(e) => {
                result = Err(anyhow!("learner refused an observation: {e}"));
                break;
            }
        }
        if last_snapshot.elapsed() >= Duration::from_millis(5) {
            model.store(Arc::new(Model {
                llm: sess.gb.llm().clone(),
                joint_limits: sc.robot.limits().to_vec(),
            }));
            last_snapshot = Instant::now();
        }
    }
    stop.store(true, Ordering::Relaxed);
    let final_status = status_message(
        &sess,
        run_mode::STOPPED,
        connected,
        &q_now,
        &x_now,
        &reason,
        &last_demo,
        &period,
        rate,
        ticks,
    );
    let _ = status_pub.send_copy(final_status);
    let _ = status_ev.notify();
    if sess.at_safe_point() {
        checkpoint::save(&args.state_dir, &sess.gb)?;
    }
    if let Some(p) = &args.status_out {
        std::fs::write(
            p,
            serde_json::to_string_pretty(&status::to_json(&final_status))? + "\n",
        )
        .with_context(|| format!("writing {}", p.display()))?;
    }
    match qthread.join() {
        Ok(r) => r?,
        Err(_) => bail!("query thread panicked"),
    }
    tracing::info!("stopped cleanly");
    result
}
