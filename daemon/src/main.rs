//! babbled: the babble daemon. Hosts the learner, drives the robot over
//! iceoryx2 (lockstep, or a fixed-rate real-time control loop), serves
//! IK/FK/demo/control queries and publishes status.

mod alloc_count;
mod checkpoint;
mod config;
mod daemon;
mod histogram;
mod journal;
mod learner;
mod lockstep;
mod loopstats;
mod queries;
mod realtime;
mod replay;
mod robot;
mod safety;
mod session;
mod status;
mod watchdog;

use anyhow::{anyhow, bail, Context, Result};
use arc_swap::ArcSwap;
use babble::associative::AssociativeGb;
use babble::GoalBabbling;
use babble_robots::scenario::Scenario;
use checkpoint::Store;
use clap::Parser;
use config::{CliSettings, FileConfig, Settings};
use crossbeam::queue::ArrayQueue;
use daemon::{Daemon, Wiring};
use learner::Learner;
use loopstats::LoopStats;
use queries::Model;
use realtime::{RtConfig, Shared, Target};
use session::{ScheduledBranch, Session};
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
    about = "babble daemon: online goal-babbling learner driving a robot over iceoryx2",
    after_help = "Settings come from the command line, then the --config file, then the defaults; deploy/etc/babble/babbled.toml documents every key."
)]
struct Args {
    /// Configuration file (TOML; see deploy/etc/babble/babbled.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Check the configuration (and the scenario it names) and exit.
    #[arg(long)]
    check_config: bool,
    /// Scenario file (robot limits, goals, learning parameters).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Service-name prefix (one babble instance per prefix) [default: babble].
    #[arg(long)]
    prefix: Option<String>,
    /// Directory for checkpoints (created if missing) [default under systemd: $STATE_DIRECTORY].
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// Lockstep: one command, one state, as fast as the robot answers.
    #[arg(long)]
    lockstep: bool,
    /// Control-loop rate in real-time mode (Hz) [default: 100].
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Real-time mode: run the control loop with SCHED_FIFO at this priority (1-99).
    #[arg(long)]
    rt_priority: Option<i32>,
    /// Real-time mode: wake this many µs before each loop deadline and poll
    /// the clock for the rest (costs that much CPU per period; for machines
    /// whose wake-up from idle is slow) [default: 0].
    #[arg(long)]
    loop_spin_us: Option<u64>,
    /// Real-time mode: lock all memory (mlockall).
    #[arg(long)]
    mlockall: bool,
    /// Real-time mode: settled when every joint is within this of the target (rad) [default: 0.002].
    #[arg(long)]
    settle_tol: Option<f64>,
    /// Real-time mode: ...for this long (s) [default: 0.05].
    #[arg(long)]
    dwell_s: Option<f64>,
    /// Stop cleanly after this many epochs.
    #[arg(long)]
    max_epochs: Option<u64>,
    /// Start `babble-sim serve` on the same scenario and prefix as a child.
    #[arg(long)]
    sim: bool,
    /// On a clean stop, write the final status JSON here.
    #[arg(long)]
    status_out: Option<PathBuf>,
    /// fsync the sample log once this many records are unsynced [default: 1000]...
    #[arg(long)]
    log_fsync_every: Option<u32>,
    /// ...or once the last fsync is this many ms old [default: 50; 0: every record].
    #[arg(long)]
    log_fsync_ms: Option<u64>,
    /// Seconds to wait for the robot before giving up [default: 10].
    #[arg(long)]
    connect_timeout_s: Option<f64>,
    /// Testing only: the control loop stops cycling this many seconds after
    /// it starts (proves that the systemd watchdog trips).
    #[arg(long, hide = true)]
    fault_stall_after_s: Option<f64>,
    /// Testing only: corrupt the learner's commands before the safety
    /// layer (`explode`: ×1000; `nan:N`: a NaN once N samples were taken).
    #[arg(long, hide = true)]
    fault_learner: Option<String>,
}

impl Args {
    fn settings(&self) -> Result<Settings> {
        let file = match &self.config {
            Some(p) => FileConfig::load(p)?,
            None => FileConfig::default(),
        };
        let cli = CliSettings {
            scenario: self.scenario.clone(),
            prefix: self.prefix.clone(),
            state_dir: self.state_dir.clone(),
            lockstep: self.lockstep,
            rate_hz: self.rate_hz,
            rt_priority: self.rt_priority,
            loop_spin_us: self.loop_spin_us,
            mlockall: self.mlockall,
            settle_tol: self.settle_tol,
            dwell_s: self.dwell_s,
            connect_timeout_s: self.connect_timeout_s,
            max_epochs: self.max_epochs,
            sim: self.sim,
            status_out: self.status_out.clone(),
            log_fsync_every: self.log_fsync_every,
            log_fsync_ms: self.log_fsync_ms,
        };
        let s = Settings::resolve(
            cli,
            file,
            std::env::var_os("STATE_DIRECTORY")
                // systemd may list several, separated by ':'
                .and_then(|v| {
                    v.to_str()
                        .and_then(|v| v.split(':').next())
                        .map(PathBuf::from)
                }),
        );
        match &self.config {
            Some(p) => s.with_context(|| format!("configuration {}", p.display())),
            None => s,
        }
    }

    fn stall_after(&self) -> Result<Option<Duration>> {
        self.fault_stall_after_s
            .map(|s| {
                Duration::try_from_secs_f64(s)
                    .map_err(|_| anyhow!("--fault-stall-after-s {s}: must be >= 0 seconds"))
            })
            .transpose()
    }
}

/// `--check-config`: everything a start would check before touching IPC.
fn check_config(s: &Settings) -> Result<()> {
    let sc = Scenario::load(&s.scenario)?;
    if s.state_dir.exists() && !s.state_dir.is_dir() {
        bail!(
            "state_dir {}: exists and is not a directory",
            s.state_dir.display()
        );
    }
    println!(
        "configuration OK: scenario {} ({}, {} joints, {} training goals), prefix '{}', {}, state in {}",
        s.scenario.display(),
        sc.name,
        sc.robot.dof(),
        sc.train.len(),
        s.prefix,
        if s.lockstep {
            "lockstep".to_string()
        } else {
            format!(
                "real-time loop at {} Hz{}",
                s.rate_hz,
                s.rt_priority
                    .map_or(String::new(), |p| format!(" (SCHED_FIFO {p})"))
            )
        },
        s.state_dir.display()
    );
    Ok(())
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

fn spawn_sim(args: &Settings) -> Result<SimChild> {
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
    // The child is not the service systemd watches.
    cmd.env_remove("NOTIFY_SOCKET")
        .env_remove("WATCHDOG_USEC")
        .env_remove("WATCHDOG_PID");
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
    let args = Args::parse();
    let r = args.settings().and_then(|s| {
        if args.check_config {
            check_config(&s)
        } else {
            let fault = args
                .fault_learner
                .as_deref()
                .map(daemon::LearnerFault::parse)
                .transpose()?;
            run(s, args.stall_after()?, fault)
        }
    });
    if let Err(e) = r {
        eprintln!("babbled: {e:#}");
        std::process::exit(1);
    }
}

/// The posture a fresh learner starts from (rad): the first scheduled
/// branch's home with an associative learner, else the scenario's home.
fn start_home(sc: &Scenario) -> Vec<f64> {
    match (&sc.oarbf, sc.branches.first()) {
        (Some(_), Some(b)) => b.home.clone(),
        _ => sc.home.clone(),
    }
}

/// The scenario's branch schedule.
fn schedule(sc: &Scenario) -> Vec<ScheduledBranch> {
    sc.branches
        .iter()
        .map(|b| ScheduledBranch {
            name: b.name.clone(),
            home: b.home.clone(),
            epochs: b.epochs,
        })
        .collect()
}

/// OARBF query settings (defaults without an `[oarbf]` section).
fn query_params(sc: &Scenario) -> babble::oarbf::QueryParams {
    sc.oarbf.as_ref().map(|o| o.query).unwrap_or_default()
}

/// A fresh learner (x_home: observed at the start posture, m): associative
/// Goal Babbling when the scenario has `[oarbf]` (its first branch, or one
/// named "home" at the scenario's home posture), else plain Goal Babbling.
fn new_learner(sc: &Scenario, x_home: &[f64]) -> Result<Learner> {
    let seed = babble::seeds::run(sc.seed, sc.learning.signal, 0);
    if let Some(o) = &sc.oarbf {
        let name = sc
            .branches
            .first()
            .map_or("home".to_string(), |b| b.name.clone());
        let mut a = AssociativeGb::new(
            sc.learning.clone(),
            sc.robot.limits().to_vec(),
            &[(name.clone(), start_home(sc), x_home.to_vec())],
            sc.train.clone(),
            &sc.workspace,
            o.beta_x,
            seed,
        )?;
        if let Some(b) = o.beta_q {
            a.set_beta_q(b)?;
        }
        tracing::info!(
            "associative learner (OARBF, beta_x {}, beta_q {}): branch 0 ({name:?}) at its home posture",
            o.beta_x,
            a.net().beta_q()
        );
        return Ok(Learner::Assoc(a));
    }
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
    Ok(Learner::Single(gb))
}

/// The scenario's learning (and OARBF spread) parameters that differ from
/// those a saved learner was built with, as `key saved -> scenario`.
fn changed_parameters(learner: &Learner, sc: &Scenario) -> Vec<String> {
    let mut out = Vec::new();
    let saved = serde_json::to_value(learner.gb().params()).unwrap_or_default();
    let now = serde_json::to_value(&sc.learning).unwrap_or_default();
    if let (Some(a), Some(b)) = (saved.as_object(), now.as_object()) {
        for (k, v) in a {
            if b.get(k) != Some(v) {
                out.push(format!(
                    "learning.{k} {v} -> {}",
                    b.get(k).cloned().unwrap_or_default()
                ));
            }
        }
    }
    if let (Some(a), Some(o)) = (learner.assoc(), &sc.oarbf) {
        let net = a.net();
        let beta_q = o.beta_q.unwrap_or(babble::oarbf::eq_5_2_beta_q(
            net.input_dim(),
            net.joints(),
            o.beta_x,
        ));
        if net.beta_x() != o.beta_x {
            out.push(format!("oarbf.beta_x {} -> {}", net.beta_x(), o.beta_x));
        }
        if net.beta_q() != beta_q {
            out.push(format!("oarbf.beta_q {} -> {beta_q}", net.beta_q()));
        }
    }
    out
}

/// The session as it was: the newest loadable snapshot plus the log after
/// it, replayed. `None`: an empty state directory.
fn recover_state(s: &Settings, sc: &Scenario) -> Result<Option<(Session, Store)>> {
    let Some(r) = checkpoint::recover(&s.state_dir)? else {
        tracing::info!(
            "{}: no saved state; starting a new learner",
            s.state_dir.display()
        );
        return Ok(None);
    };
    match (&r.learner, &sc.oarbf) {
        (Learner::Single(_), Some(_)) => bail!(
            "{} holds a plain Goal-Babbling learner, but {} has an [oarbf] section (solution branches); use the scenario it was learned with, or move the state directory aside to start afresh",
            r.snapshot.display(),
            s.scenario.display()
        ),
        (Learner::Assoc(_), None) => bail!(
            "{} holds an associative learner (OARBF, solution branches), but {} has no [oarbf] section; use the scenario it was learned with, or move the state directory aside to start afresh",
            r.snapshot.display(),
            s.scenario.display()
        ),
        _ => {}
    }
    let changed = changed_parameters(&r.learner, sc);
    if !changed.is_empty() {
        tracing::warn!(
            "{}: learned with other parameters than {} gives now ({}); the saved ones stay in force. To learn with the new ones, move the state directory aside and start afresh",
            r.snapshot.display(),
            s.scenario.display(),
            changed.join(", ")
        );
    }
    let mut sess = Session::new(r.learner, sc.test.clone(), schedule(sc));
    let (epoch0, samples0) = (sess.learner.epoch(), sess.learner.samples());
    let log = checkpoint::log_path(&s.state_dir, r.gen);
    if r.dropped_bytes > 0 {
        tracing::warn!(
            "{}: dropped a partial or damaged tail of {} bytes (a crash mid-write); kept {} records",
            log.display(),
            r.dropped_bytes,
            r.records.len()
        );
    }
    let rep = replay::replay(&mut sess, &r.records)?;
    tracing::info!(
        epoch = sess.learner.epoch(),
        samples = sess.learner.samples(),
        "resumed from {} (epoch {epoch0}, sample {samples0}) + {} logged records ({} observations, {} demonstrations, {} goal edits, {} home requests) up to {}",
        r.snapshot.display(),
        rep.records,
        rep.observations,
        rep.demos,
        rep.goal_edits,
        rep.home_requests,
        log.display()
    );
    let mut store = Store::resume(&s.state_dir, r.gen, r.log_valid_len, s.sync_policy())?;
    // Bound the next start-up's replay.
    if rep.records > 0 && sess.can_snapshot() {
        store.snapshot(&sess.learner)?;
    }
    Ok(Some((sess, store)))
}

fn run(
    args: Settings,
    stall_after: Option<Duration>,
    fault: Option<daemon::LearnerFault>,
) -> Result<()> {
    let sc = Scenario::load(&args.scenario)?;
    let mut watchdog = watchdog::Watchdog::from_env()?;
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
    let saved = recover_state(&args, &sc)?;
    let start_q = saved
        .as_ref()
        .map_or(start_home(&sc), |(sess, _)| sess.gb().command().to_vec());
    let stats = Arc::new(LoopStats::default());
    let (chans, from_queries, verdicts) = queries::channels();
    let wiring = |model| Wiring {
        prefix: args.prefix.clone(),
        max_epochs: args.max_epochs,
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
        let (sess, store) = match saved {
            Some(s) => s,
            None => {
                let l = new_learner(&sc, x)?;
                let store = Store::create(&args.state_dir, &l, args.sync_policy())?;
                (Session::new(l, sc.test.clone(), schedule(&sc)), store)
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
        let handle = start_queries(model.clone(), chans)?;
        let d = Daemon::new(sess, store, wiring(model), q.to_vec(), x.to_vec())?;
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
        d.fault_injection = fault;
        watchdog.ready(&ready_status(&d, &args.prefix), stats.clone(), stop.clone());
        let r = lockstep::run(&mut d, &mut link, 1, &stop, stall_after);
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
            spin: Duration::from_micros(args.loop_spin_us),
            mlockall: args.mlockall,
            max_velocity: sc.max_velocity.clone(),
            settle_tol: args.settle_tol,
            dwell_s: args.dwell_s,
            settle_timeout_s: 2.0,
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
        watchdog.ready(&ready_status(&d, &args.prefix), stats.clone(), stop.clone());
        let r = realtime::learn(&mut d, &sh);
        (d, q, r.map(|_| Some((rt, outbox))))
    };
    stop.store(true, Ordering::Relaxed);
    watchdog.stopping();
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

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(path: &str, edit: &dyn Fn(String) -> String) -> Scenario {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let text = std::fs::read_to_string(root.join(path)).unwrap();
        Scenario::parse(&edit(text), path).unwrap()
    }

    /// A restart with an edited scenario names what the saved learner keeps.
    #[test]
    fn changed_parameters_names_each_difference() {
        let same = |t: String| t;
        let sc = scenario("tests/scenarios/planar10-branches.toml", &same);
        let learner = new_learner(&sc, &sc.x_home).unwrap();
        assert!(changed_parameters(&learner, &sc).is_empty());
        let edited = scenario("tests/scenarios/planar10-branches.toml", &|t| {
            assert_eq!(t.matches("\neta = 0.3 ").count(), 1);
            assert_eq!(t.matches("\nbeta_x = 20.0 ").count(), 1);
            t.replace("\neta = 0.3 ", "\neta = 0.25 ")
                .replace("\nbeta_x = 20.0 ", "\nbeta_q = 5.0\nbeta_x = 20.0 ")
        });
        assert_eq!(
            changed_parameters(&learner, &edited),
            ["learning.eta 0.3 -> 0.25", "oarbf.beta_q 4 -> 5"]
        );
        // A new learner takes the scenario's explicit beta_q.
        let sharp = new_learner(&edited, &edited.x_home).unwrap();
        assert_eq!(sharp.assoc().unwrap().net().beta_q(), 5.0);
        assert!(changed_parameters(&sharp, &edited).is_empty());
        let plain = scenario("sim/scenarios/planar10.toml", &same);
        let learner = new_learner(&plain, &plain.x_home).unwrap();
        assert!(changed_parameters(&learner, &plain).is_empty());
    }
}
