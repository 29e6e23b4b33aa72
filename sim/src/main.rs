//! babble-sim: the simulated robot side (`serve`), the offline experiment
//! runner (`experiment`), the scenario generator (`scenario`), and the
//! `check` and `fk` helpers for scenario files.

use anyhow::{bail, Context, Result};
use babble::Signal;
use babble_robots::scenario::Scenario;
use babble_sim::experiment::{format_report, run_experiment};
use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::PathBuf;

mod scenario_cmd;
mod sweep_cmd;

#[derive(Parser)]
#[command(
    name = "babble-sim",
    version,
    about = "babble's robot simulator and offline experiment runner"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run goal-selection signals on a scenario, many runs each, and print a
    /// table like the thesis's Table 3.4.1 with Welch t-tests.
    Experiment {
        /// Scenario file (TOML), e.g. sim/scenarios/planar10.toml
        #[arg(long)]
        scenario: PathBuf,
        /// Comma-separated signals: random, interest, competence, progress,
        /// interest-competence, interest-progress, probabilistic. The first is
        /// t-tested against each other one. [default:
        /// interest,random,competence,progress; for a scenario with
        /// [[demos]]: the scenario's learning.signal, and one signal only]
        #[arg(long)]
        signals: Option<String>,
        #[arg(long, default_value_t = 20)]
        runs: usize,
        /// Epochs per run [default: 500]. A scenario with [[demos]] runs the
        /// intrinsic phase until the demos' epoch and the extrinsic phase
        /// until it ends (extrinsic.max_epochs caps it), so --epochs does
        /// not apply to it.
        #[arg(long)]
        epochs: Option<usize>,
        /// Stop each run once it has made this many movements of every kind
        /// (training, checks, validations, ...) [default: no budget; with a
        /// budget --epochs only caps the run].
        #[arg(long)]
        budget_movements: Option<u64>,
        /// Stop each run once its movements took this much robot time
        /// (seconds, by babbled's trajectory rule and settle time).
        #[arg(long)]
        budget_robot_time: Option<f64>,
        /// Measure the curves every N epochs (and at the end) instead of
        /// after every epoch: the runs learn the same and end with the same
        /// figures; the measurement is most of a whole-workspace epoch's
        /// time.
        #[arg(long, default_value_t = 1)]
        curve_every: usize,
        /// Write the full report as JSON here.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar even on a terminal.
        #[arg(long)]
        quiet: bool,
    },
    /// Sweeps for a cluster scheduler: plan a sweep file's jobs, run one
    /// job or shard (a Slurm array task), merge the results
    /// (docs/sweeps.md).
    #[command(subcommand)]
    Sweep(sweep_cmd::SweepCmd),
    /// Serve the scenario's arm over iceoryx2 as the robot side for babbled.
    Serve {
        #[arg(long, required_unless_present = "config")]
        scenario: Option<PathBuf>,
        /// Take `scenario`, `prefix` and `mode` from babbled's configuration
        /// file (so the robot side always matches the daemon); flags override.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Service-name prefix (one babble instance per prefix) [default: babble].
        #[arg(long)]
        prefix: Option<String>,
        /// Execute each command at once and answer it with exactly one state.
        #[arg(long)]
        lockstep: bool,
        /// Observation noise std in metres (default: the scenario's noise_m).
        #[arg(long)]
        noise_m: Option<f64>,
        /// Fault injection (tests): joint 0 stops this far (rad) short of
        /// every commanded posture, as a joint sagging under a load, so
        /// the arm never settles on a target.
        #[arg(long)]
        fault_sag_rad: Option<f64>,
        /// ...for this long (s) after the first command [default: for good].
        #[arg(long, requires = "fault_sag_rad")]
        fault_sag_s: Option<f64>,
    },
    /// Validate a scenario file and print what it resolves to.
    Check {
        #[arg(long)]
        scenario: PathBuf,
        /// One JSON document of what the scenario resolves to: joint limits
        /// (rad, from the URDF for URDF arms), workspace bounds, home, goals.
        #[arg(long)]
        json: bool,
    },
    /// Write a complete scenario for an arm (a URDF chain or a planar
    /// arm): goals on a grid over its reachable region, test goals, a home
    /// posture and learning parameters derived from its reach
    /// (docs/scenarios.md, "Generated scenarios").
    Scenario(scenario_cmd::ScenarioArgs),
    /// Print the tip position (m) of a posture (rad) of a scenario's robot.
    Fk {
        #[arg(long)]
        scenario: PathBuf,
        /// One JSON document: {"q": […], "x": […], "in_limits": bool}.
        #[arg(long)]
        json: bool,
        /// Read postures from standard input instead, one per line (joint
        /// values separated by spaces), and write one position per line
        /// (metres, space-separated) until end of input: the same FK for
        /// programs in other languages (bench/vs_explauto.sh).
        #[arg(long, conflicts_with_all = ["json", "q"])]
        stdin: bool,
        /// The joint values, after `--`: `fk --scenario F -- 0 -1.57 …`.
        #[arg(required_unless_present = "stdin", allow_negative_numbers = true)]
        q: Vec<f64>,
    },
}

/// The keys of babbled's configuration file that the robot side must
/// agree on. The daemon's `--check-config` validates the whole file; the sim
/// reads only these and ignores the daemon's other keys.
#[derive(Default)]
struct DaemonConfig {
    scenario: Option<PathBuf>,
    prefix: Option<String>,
    lockstep: bool,
}

impl DaemonConfig {
    fn load(path: &std::path::Path) -> Result<DaemonConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading configuration {}", path.display()))?;
        let t: toml::Table =
            toml::from_str(&text).with_context(|| format!("{}: not valid TOML", path.display()))?;
        let string = |k: &str| -> Result<Option<String>> {
            match t.get(k) {
                None => Ok(None),
                Some(toml::Value::String(s)) => Ok(Some(s.clone())),
                Some(v) => bail!("{}: `{k}` must be a string, not {v}", path.display()),
            }
        };
        let base = path.parent().unwrap_or(std::path::Path::new("."));
        let lockstep = match string("mode")?.as_deref() {
            None | Some("realtime") => false,
            Some("lockstep") => true,
            Some(m) => bail!(
                "{}: mode {m:?}: expected \"realtime\" or \"lockstep\"",
                path.display()
            ),
        };
        Ok(DaemonConfig {
            scenario: string("scenario")?.map(|s| base.join(s)),
            prefix: string("prefix")?,
            lockstep,
        })
    }
}

/// Writes a report as pretty JSON to `path`, if one was asked for.
fn write_json(path: Option<&std::path::Path>, report: &impl serde::Serialize) -> Result<()> {
    if let Some(path) = path {
        let text = serde_json::to_string_pretty(report)?;
        std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .init();
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Experiment {
            scenario,
            signals,
            runs,
            epochs,
            budget_movements,
            budget_robot_time,
            curve_every,
            json,
            threads,
            quiet,
        } => {
            let sc = Scenario::load(&scenario)?;
            // [oarbf] with given [[branches]]: the associative runner; with
            // [discovery] the branches found feed the net in the plain one.
            let assoc = sc.oarbf.is_some() && sc.discovery.is_none();
            let demo_mode = !sc.demos.is_empty() || assoc;
            if assoc && epochs.is_some() {
                bail!(
                    "--epochs does not apply to {}: its [[branches]] epochs set the schedule",
                    scenario.display()
                );
            }
            if demo_mode && epochs.is_some() {
                bail!("--epochs does not apply to {}: it has [[demos]], so the intrinsic phase lasts until their epoch and the extrinsic phase until it ends (set extrinsic.max_epochs to cap it)", scenario.display());
            }
            let budgeted = budget_movements.is_some() || budget_robot_time.is_some();
            if budgeted && (demo_mode || assoc) {
                bail!("--budget-movements / --budget-robot-time apply to the learning runner (no [[demos]], no [[branches]]); {} has a schedule of its own", scenario.display());
            }
            let epochs = epochs.unwrap_or(if budgeted { usize::MAX } else { 500 });
            let signals = signals.unwrap_or_else(|| {
                if demo_mode {
                    sc.learning.signal.name().to_string()
                } else {
                    "interest,random,competence,progress".into()
                }
            });
            let signals: Vec<Signal> = signals
                .split(',')
                .map(|s| s.trim().parse::<Signal>())
                .collect::<Result<_, _>>()
                .map_err(anyhow::Error::msg)
                .context("--signals")?;
            if signals.is_empty() || runs == 0 || epochs == 0 {
                bail!("--signals, --runs and --epochs must not be empty or zero");
            }
            let mut seen = std::collections::HashSet::new();
            if let Some(d) = signals.iter().find(|s| !seen.insert(**s)) {
                bail!("--signals names '{d}' twice");
            }
            if let Some(t) = threads {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(t.max(1))
                    .build_global()?;
            }
            if demo_mode && signals.len() != 1 {
                bail!("--signals: a scenario with [[demos]] runs one intrinsic signal (the ablation is built in); got {}", signals.len());
            }
            if sc.home_added {
                eprintln!(
                    "note: x_home {:?} is not among goals.train; added it as a training goal",
                    sc.x_home
                );
            }
            if assoc {
                let report = babble_sim::assoc::run_assoc_experiment(
                    &sc,
                    signals[0],
                    runs,
                    !quiet && std::io::stderr().is_terminal(),
                );
                print!("{}", babble_sim::assoc::format_assoc_report(&report));
                write_json(json.as_deref(), &report)?;
                return Ok(());
            }
            if demo_mode {
                let report = babble_sim::demos::run_demo_experiment(
                    &sc,
                    signals[0],
                    runs,
                    !quiet && std::io::stderr().is_terminal(),
                );
                print!("{}", babble_sim::demos::format_demo_report(&report));
                write_json(json.as_deref(), &report)?;
                return Ok(());
            }
            if budget_movements == Some(0) {
                bail!("--budget-movements 0: a run needs at least one movement");
            }
            if let Some(t) = budget_robot_time {
                if !(t > 0.0 && t.is_finite()) {
                    bail!("--budget-robot-time {t}: must be a finite number of seconds > 0");
                }
            }
            let budget = babble_sim::arm::Budget {
                epochs,
                movements: budget_movements,
                robot_time_s: budget_robot_time,
                curve_every,
            };
            if curve_every == 0 {
                bail!("--curve-every 0: give the number of epochs between the curves' points, at least 1");
            }
            let report = run_experiment(
                &sc,
                &signals,
                runs,
                &budget,
                !quiet && std::io::stderr().is_terminal(),
            );
            print!("{}", format_report(&report));
            write_json(json.as_deref(), &report)?;
        }
        Cmd::Serve {
            scenario,
            config,
            prefix,
            lockstep,
            noise_m,
            fault_sag_rad,
            fault_sag_s,
        } => {
            let shared = match &config {
                Some(p) => DaemonConfig::load(p)?,
                None => DaemonConfig::default(),
            };
            let scenario = scenario.or(shared.scenario).ok_or_else(|| {
                anyhow::anyhow!(
                    "no scenario: pass --scenario or set `scenario` in the --config file"
                )
            })?;
            let prefix = prefix.or(shared.prefix).unwrap_or_else(|| "babble".into());
            let lockstep = lockstep || shared.lockstep;
            let sc = Scenario::load(&scenario)?;
            if let Some(n) = noise_m {
                if !(n >= 0.0 && n.is_finite()) {
                    bail!("--noise-m {n}: must be a finite number >= 0 (metres)");
                }
            }
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                signal_hook::flag::register(sig, stop.clone())?;
            }
            babble_protocol::services::give_up_when(stop.clone());
            stop_deadline(stop.clone());
            let _ = babble_protocol::repair::spawn_janitor();
            let opt = babble_sim::serve::ServeOptions {
                prefix,
                lockstep,
                noise_m,
                seed: sc.seed,
                sag: match fault_sag_rad {
                    Some(r) if r.is_finite() && r > 0.0 => Some(babble_sim::serve::Sag {
                        rad: r,
                        for_s: fault_sag_s,
                    }),
                    Some(r) => {
                        anyhow::bail!("--fault-sag-rad {r}: must be a finite number > 0 (rad)")
                    }
                    None => None,
                },
                notifier: babble_protocol::sd_notify::Notifier::from_env()
                    .context("$NOTIFY_SOCKET")?,
            };
            babble_sim::serve::serve(&sc, &opt, &stop)?;
        }
        Cmd::Sweep(cmd) => sweep_cmd::sweep(cmd)?,
        Cmd::Scenario(args) => {
            let command = std::env::args()
                .skip(1)
                .map(|a| if a.contains(' ') { format!("{a:?}") } else { a })
                .collect::<Vec<_>>()
                .join(" ");
            scenario_cmd::scenario(args, format!("babble-sim {command}"))?;
        }
        Cmd::Fk {
            scenario,
            stdin: true,
            ..
        } => scenario_cmd::fk_stream(&scenario)?,
        Cmd::Fk {
            scenario, json, q, ..
        } => scenario_cmd::fk(&scenario, &q, json)?,
        Cmd::Check {
            scenario,
            json: true,
        } => {
            let sc = Scenario::load(&scenario)?;
            println!(
                "{}",
                serde_json::json!({
                    "name": sc.name,
                    "joints": sc.robot.dof(),
                    "dim": sc.robot.dim(),
                    "joint_limits": sc.robot.limits(),
                    "workspace": sc.workspace,
                    "home": sc.home,
                    "x_home": sc.x_home,
                    // The timing of a move (babble_robots::motion).
                    "max_velocity": sc.max_velocity,
                    "motion_time_s": sc.motion_time_s,
                    "plan_velocity_share": babble_robots::motion::PLAN_VELOCITY_SHARE,
                    "settle_s": babble_robots::motion::DEFAULT_SETTLE_S,
                    "train": sc.train,
                    "test": sc.test,
                })
            );
        }
        Cmd::Check { scenario, .. } => {
            let sc = Scenario::load(&scenario)?;
            println!(
                "{}: {} joints, {}-D task space, {} training goals{}, {} test goals, x_home = {:?}\nlearning: {:?}",
                sc.name,
                sc.robot.dof(),
                sc.robot.dim(),
                sc.train.len(),
                if sc.home_added { " (x_home added)" } else { "" },
                sc.test.len(),
                sc.x_home,
                sc.learning
            );
        }
    }
    Ok(())
}

/// From SIGTERM/SIGINT to the forced exit of `serve`. Its orderly stop takes
/// milliseconds; a thread blocked inside iceoryx2 (a wait during start-up)
/// cannot check the flag, and a sim stopped by its daemon's death
/// (`PR_SET_PDEATHSIG`) must not outlive it.
const STOP_DEADLINE: std::time::Duration = std::time::Duration::from_millis(800);

/// Exit status of a stop forced by [`STOP_DEADLINE`] (as babbled's).
const FORCED_EXIT: i32 = 3;

fn stop_deadline(stop: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    let spawned = std::thread::Builder::new()
        .name("stop-deadline".into())
        .spawn(move || {
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            std::thread::sleep(STOP_DEADLINE);
            eprintln!(
                "babble-sim: did not stop within {} ms of the signal; exiting now (status {FORCED_EXIT})",
                STOP_DEADLINE.as_millis()
            );
            // SAFETY: _exit(2) ends the process without running destructors,
            // which may block on what the stuck thread holds.
            unsafe { libc::_exit(FORCED_EXIT) };
        });
    if let Err(e) = spawned {
        tracing::warn!("no stop-deadline thread ({e}); a stuck stop is not forced");
    }
}
