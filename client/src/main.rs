//! babblectl: the operator's CLI for a running babbled.
//!
//! Exit codes: 0 done; 1 the daemon refused (reason on stderr); 2 usage
//! error (nothing sent); 3 no daemon answers on the prefix.

mod conn;
mod plot;

use babble_protocol::{
    answer, op, solver, status_json, verdict, IkRequest, KinematicsAnswer, Status, MAX_DIM,
    MAX_JOINTS, PROTOCOL_VERSION,
};
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use conn::Conn;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// Why babblectl stops; each maps to an exit code.
#[derive(Debug)]
pub enum Failure {
    Rejected(String),
    Usage(String),
    NoDaemon(String),
}

impl Failure {
    fn code(&self) -> i32 {
        match self {
            Failure::Rejected(_) => 1,
            Failure::Usage(_) => 2,
            Failure::NoDaemon(_) => 3,
        }
    }
}

#[derive(Parser)]
#[command(
    name = "babblectl",
    version,
    about = "Operate a running babbled: demo goals, IK/FK, status, control, plots"
)]
struct Cli {
    /// Service prefix of the daemon instance.
    #[arg(long, default_value = "babble", global = true)]
    prefix: String,
    /// Print one JSON document on stdout.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Mode, epoch, RMSE, model size, robot connection, loop statistics.
    Status {
        /// Redraw live until Ctrl-C.
        #[arg(long)]
        watch: bool,
    },
    /// Inject a demonstrated goal (metres); prints the verdict.
    Demo {
        #[arg(allow_negative_numbers = true, num_args = 1..=3, required = true)]
        x: Vec<f64>,
    },
    /// Joint solution (rad) for a position (m).
    Ik {
        #[arg(allow_negative_numbers = true, num_args = 1..=3, required = true)]
        x: Vec<f64>,
        /// Previous posture Q1,Q2,… (rad); default: the robot's current one.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        from: Option<Vec<f64>>,
        #[arg(long, value_enum)]
        solver: Option<Solver>,
        /// Solution branch, by name or index (babblectl home list): the
        /// LLM of that home posture, or with the OARBF the solution
        /// starting from that home posture.
        #[arg(long)]
        branch: Option<String>,
        /// OARBF: move the target from the start's position to X in N
        /// straight steps, each query from the previous answer (stays in
        /// the start's branch where a direct query may jump); 0: direct.
        #[arg(long, default_value_t = 0)]
        track: u32,
    },
    /// Predicted end-effector position (m) for a posture (rad).
    Fk {
        #[arg(allow_negative_numbers = true, required = true)]
        q: Vec<f64>,
    },
    /// List, add or remove training goals.
    Goals {
        #[command(subcommand)]
        cmd: GoalsCmd,
    },
    /// Write a checkpoint now.
    Save,
    /// Stop learning (the arm holds); queries are still answered.
    Pause,
    Resume,
    /// Home postures (solution branches).
    Home {
        #[command(subcommand)]
        cmd: HomeCmd,
    },
    /// Draw the learning curve, the interest map or the goal sets as SVG or PNG (by the file extension).
    Plot {
        #[arg(long)]
        out: std::path::PathBuf,
        #[arg(long, value_enum, default_value = "curve")]
        what: PlotWhat,
    },
    /// IK round-trip latency over IPC.
    Bench {
        #[command(subcommand)]
        cmd: BenchCmd,
    },
    /// Shell completions on stdout.
    Completions {
        shell: clap_complete::Shell,
    },
}

#[derive(Subcommand)]
enum GoalsCmd {
    List,
    Add {
        #[arg(allow_negative_numbers = true, num_args = 1..=3, required = true)]
        x: Vec<f64>,
    },
    Remove {
        index: u32,
    },
}

#[derive(Subcommand)]
enum HomeCmd {
    /// Start or switch to the branch of this home posture Q1,Q2,… (rad),
    /// at the end of the current epoch.
    Set {
        #[arg(allow_hyphen_values = true, value_parser = posture)]
        q: Posture,
        /// Name of a new branch, or of the existing branch to switch to.
        #[arg(long)]
        name: Option<String>,
    },
    /// The solution branches: index, name, home posture; * marks the one
    /// exploring.
    List,
}

#[derive(Subcommand)]
enum BenchCmd {
    Ik {
        #[arg(long, default_value_t = 10_000)]
        n: usize,
        /// How long each request polls for its answer before blocking on
        /// the answer event (µs; 0: block at once). Default: what every
        /// babblectl request does.
        #[arg(long, default_value_t = conn::ANSWER_POLL.as_micros() as u64)]
        poll_us: u64,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Solver {
    Oarbf,
    Llm,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum PlotWhat {
    Curve,
    Interest,
    Goals,
}

fn finite(what: &str, v: &[f64]) -> Result<(), Failure> {
    if let Some(b) = v.iter().find(|x| !x.is_finite()) {
        return Err(Failure::Usage(format!(
            "{what}: {b} is not a finite number"
        )));
    }
    Ok(())
}

fn count(what: &str, v: &[f64], expected: u32, unit: &str) -> Result<(), Failure> {
    if v.len() != expected as usize {
        return Err(Failure::Usage(format!(
            "{what}: {} values given, the robot has {expected} {unit}",
            v.len()
        )));
    }
    Ok(())
}

fn kin_json(a: &KinematicsAnswer) -> Value {
    json!({
        "status": match a.status { answer::OK => "ok", answer::REJECTED => "rejected", answer::UNAVAILABLE => "unavailable", answer::BUSY => "busy", _ => "unknown" },
        "q": &a.q[..(a.joints as usize).min(MAX_JOINTS)],
        "x": &a.x[..(a.dim as usize).min(MAX_DIM)],
        "iterations": a.iterations,
        "converged": a.converged != 0,
        "solver": match a.solver { solver::LLM => "llm", solver::OARBF => "oarbf", _ => "default" },
        "branch": a.branch,
        "outside_learned": a.outside_learned != 0,
        "reason": a.reason.as_string(),
    })
}

fn kin_ok(a: &KinematicsAnswer) -> Result<(), Failure> {
    if a.status == answer::OK {
        Ok(())
    } else {
        Err(Failure::Rejected(a.reason.as_string()))
    }
}

/// Writes to stdout; a closed pipe (`babblectl status | head -3`) ends
/// babblectl quietly, like other Unix tools, instead of a panic.
fn out(text: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    if let Err(e) = o.write_all(text.as_bytes()).and_then(|_| o.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("babblectl: writing to stdout: {e}");
        std::process::exit(1);
    }
}

fn print(json_out: bool, v: &Value, text: &str) {
    if json_out {
        out(&format!("{}\n", serde_json::to_string_pretty(v).unwrap()));
    } else {
        out(&format!("{text}\n"));
    }
}

fn status_text(s: &Status) -> String {
    let j = status_json::to_json(s);
    format!(
        "mode {}  epoch {}  samples {}  val RMSE {}  test RMSE {}\nprototypes {}  units {}  branch {}  robot {}\nloop {} Hz: period p50 {} µs, p99 {} µs, lateness p99 {} µs, overruns {}\nlast demo: {}\nstrategy: {}\nreason: {}",
        j["mode"].as_str().unwrap_or("?"),
        s.epoch,
        s.samples,
        mm(s.val_rmse_m),
        mm(s.test_rmse_m),
        s.prototypes,
        s.units,
        s.branch,
        if s.robot_connected != 0 { "connected" } else { "NOT connected" },
        fmt1(s.rate_hz),
        fmt1(s.period_p50_us),
        fmt1(s.period_p99_us),
        fmt1(s.lateness_p99_us),
        s.overruns,
        s.last_demo.as_string(),
        s.strategy_event.as_string(),
        s.reason.as_string(),
    )
}

fn mm(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2} mm", v * 1e3)
    } else {
        "-".into()
    }
}

fn fmt1(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.1}")
    } else {
        "-".into()
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    let j = cli.json;
    if let Cmd::Completions { shell } = cli.cmd {
        clap_complete::generate(
            shell,
            &mut Cli::command(),
            "babblectl",
            &mut std::io::stdout(),
        );
        return Ok(());
    }
    // Usage checks that need no daemon come first.
    match &cli.cmd {
        Cmd::Demo { x }
        | Cmd::Ik { x, .. }
        | Cmd::Goals {
            cmd: GoalsCmd::Add { x },
        } => finite("position", x)?,
        Cmd::Fk { q } => finite("posture", q)?,
        Cmd::Home {
            cmd: HomeCmd::Set { q, name },
        } => {
            finite("posture", &q.0)?;
            if let Some(n) = name {
                branch_name(n)?;
            }
        }
        Cmd::Plot { out, .. } => {
            if plot::Format::of(out).is_none() {
                return Err(Failure::Usage(format!(
                    "--out {}: babblectl writes SVG or PNG; name the file *.svg or *.png",
                    out.display()
                )));
            }
        }
        _ => {}
    }
    if let Cmd::Ik { from: Some(q), .. } = &cli.cmd {
        finite("--from", q)?;
    }
    if let Cmd::Ik {
        track, solver: s, ..
    } = &cli.cmd
    {
        if *track > babble_protocol::validate::MAX_TRACK_STEPS {
            return Err(Failure::Usage(format!(
                "--track {track}: at most {}",
                babble_protocol::validate::MAX_TRACK_STEPS
            )));
        }
        if *track > 0 && matches!(s, Some(Solver::Llm)) {
            return Err(Failure::Usage(
                "--track applies to the OARBF's feedback loop, not to --solver llm".into(),
            ));
        }
    }
    let mut c = Conn::open(&cli.prefix)?;
    let st = c.status(Duration::from_millis(2500))?;
    match cli.cmd {
        Cmd::Status { watch } => {
            if !watch {
                print(j, &status_json::to_json(&st), &status_text(&st));
                return Ok(());
            }
            loop {
                let s = c.next_status(Duration::from_secs(5))?;
                if j {
                    out(&format!("{}\n", status_json::to_json(&s)));
                } else {
                    out(&format!("\x1b[2J\x1b[H{}\n", status_text(&s)));
                }
            }
        }
        Cmd::Demo { x } => {
            count("position", &x, st.dim, "task coordinates")?;
            let v = c.demo(&x)?;
            let kind = match v.verdict {
                verdict::KNOWN => "known",
                verdict::NOVEL => "novel",
                verdict::REJECTED => "rejected",
                verdict::PENDING => "pending",
                _ => "unknown",
            };
            let doc = json!({"verdict": kind, "error_m": if v.error_m.is_finite() { json!(v.error_m) } else { Value::Null }, "nd": v.nd, "nnd": v.nnd, "reason": v.reason.as_string()});
            if v.verdict == verdict::REJECTED {
                if j {
                    print(j, &doc, "");
                }
                return Err(Failure::Rejected(v.reason.as_string()));
            }
            let text = match v.verdict {
                verdict::NOVEL => format!(
                    "novel: error {}, ND {:.2}, NND {:.2} — {}",
                    mm(v.error_m),
                    v.nd,
                    v.nnd,
                    v.reason.as_string()
                ),
                _ => format!("{kind}: error {} — {}", mm(v.error_m), v.reason.as_string()),
            };
            print(j, &doc, &text);
        }
        Cmd::Ik {
            x,
            from,
            solver: s,
            branch,
            track,
        } => {
            count("position", &x, st.dim, "task coordinates")?;
            let branch = match branch {
                None => u32::MAX,
                Some(b) => match b.parse::<u32>() {
                    Ok(i) => i,
                    Err(_) => {
                        let all = c.branches()?;
                        match all.iter().position(|(n, _)| *n == b) {
                            Some(i) => i as u32,
                            None => {
                                return Err(Failure::Rejected(format!(
                                    "no branch named {b:?}; the daemon has {}",
                                    all.iter()
                                        .map(|(n, _)| format!("{n:?}"))
                                        .collect::<Vec<_>>()
                                        .join(", ")
                                )))
                            }
                        }
                    }
                },
            };
            let mut r = IkRequest {
                version: PROTOCOL_VERSION,
                dim: x.len() as u32,
                x: [0.0; MAX_DIM],
                joints_from: 0,
                solver: match s {
                    None => solver::DEFAULT,
                    Some(Solver::Llm) => solver::LLM,
                    Some(Solver::Oarbf) => solver::OARBF,
                },
                q_from: [0.0; MAX_JOINTS],
                branch,
                track_steps: track,
            };
            r.x[..x.len()].copy_from_slice(&x);
            if let Some(q) = &from {
                count("--from", q, st.joints, "joints")?;
                r.joints_from = q.len() as u32;
                r.q_from[..q.len()].copy_from_slice(q);
            }
            let a = c.ik(r)?;
            let doc = kin_json(&a);
            if a.status != answer::OK && j {
                print(j, &doc, "");
            }
            kin_ok(&a)?;
            print(
                j,
                &doc,
                &format!(
                    "q = {:?} rad\npredicted x = {:?} m\niterations {}, converged {}, solver {}, branch {}{}",
                    &a.q[..a.joints as usize],
                    &a.x[..a.dim as usize],
                    a.iterations,
                    a.converged != 0,
                    doc["solver"].as_str().unwrap(),
                    a.branch,
                    if a.outside_learned != 0 {
                        "\nwarning: outside the learned region"
                    } else {
                        ""
                    }
                ),
            );
        }
        Cmd::Fk { q } => {
            count("posture", &q, st.joints, "joints")?;
            let a = c.fk(&q)?;
            let doc = kin_json(&a);
            if a.status != answer::OK && j {
                print(j, &doc, "");
            }
            kin_ok(&a)?;
            print(j, &doc, &format!("x = {:?} m", &a.x[..a.dim as usize]));
        }
        Cmd::Goals { cmd } => match cmd {
            GoalsCmd::List => {
                let goals = c.paged(op::LIST_GOALS, st.dim as usize)?;
                let text = goals
                    .iter()
                    .enumerate()
                    .map(|(i, g)| format!("{i:>4}  {g:?}"))
                    .collect::<Vec<_>>()
                    .join("\n");
                print(j, &json!({"goals": goals}), &text);
            }
            GoalsCmd::Add { x } => {
                count("position", &x, st.dim, "task coordinates")?;
                let a = c.control(op::ADD_GOAL, 0, &x, "")?;
                control_done(j, a)?;
            }
            GoalsCmd::Remove { index } => {
                let a = c.control(op::REMOVE_GOAL, index, &[], "")?;
                control_done(j, a)?;
            }
        },
        Cmd::Save => control_done(j, c.control(op::SAVE, 0, &[], "")?)?,
        Cmd::Pause => control_done(j, c.control(op::PAUSE, 0, &[], "")?)?,
        Cmd::Resume => control_done(j, c.control(op::RESUME, 0, &[], "")?)?,
        Cmd::Home {
            cmd: HomeCmd::Set { q, name },
        } => {
            count("posture", &q.0, st.joints, "joints")?;
            let a = c.control(op::SET_HOME, 0, &q.0, name.as_deref().unwrap_or(""))?;
            control_done(j, a)?;
        }
        Cmd::Home { cmd: HomeCmd::List } => {
            let all = c.branches()?;
            let text = all
                .iter()
                .enumerate()
                .map(|(i, (n, q))| {
                    let mark = if i as u32 == st.branch { "*" } else { " " };
                    format!("{mark}{i:>3}  {n:<20} {q:?}")
                })
                .collect::<Vec<_>>()
                .join("\n");
            let doc = json!({
                "active": st.branch,
                "branches": all.iter().enumerate().map(|(i, (n, q))| json!({"index": i, "name": n, "home": q})).collect::<Vec<_>>(),
            });
            print(j, &doc, &text);
        }
        Cmd::Plot { out, what } => {
            let dim = st.dim as usize;
            let (series, n) = match what {
                PlotWhat::Curve => {
                    let curve = c.paged(op::CURVE, 3)?;
                    let n = curve.len();
                    plot::curve(&out, &curve)
                        .map_err(|e| Failure::Rejected(format!("plot: {e}")))?;
                    ("curve", n)
                }
                PlotWhat::Interest | PlotWhat::Goals => {
                    if dim != 2 {
                        return Err(Failure::Usage(format!("plot --what interest|goals draws 2-D task spaces; this robot has {dim}")));
                    }
                    let info = c.paged(op::GOAL_INFO, dim + 3)?;
                    let n = info.len();
                    plot::goals(&out, &info, what == PlotWhat::Interest)
                        .map_err(|e| Failure::Rejected(format!("plot: {e}")))?;
                    (
                        if what == PlotWhat::Interest {
                            "interest"
                        } else {
                            "goals"
                        },
                        n,
                    )
                }
            };
            print(
                j,
                &json!({"out": out.display().to_string(), "what": series, "points": n}),
                &format!("wrote {} ({series}, {n} points)", out.display()),
            );
        }
        Cmd::Bench {
            cmd: BenchCmd::Ik { n, poll_us },
        } => {
            if n == 0 {
                return Err(Failure::Usage("--n must be >= 1".into()));
            }
            if poll_us > 10_000 {
                return Err(Failure::Usage("--poll-us must be <= 10000".into()));
            }
            c.answer_poll = Duration::from_micros(poll_us);
            let goals = c.paged(op::LIST_GOALS, st.dim as usize)?;
            let mut lat = Vec::with_capacity(n);
            let start = Instant::now();
            for k in 0..n {
                let g = &goals[k % goals.len()];
                let mut r = IkRequest {
                    version: PROTOCOL_VERSION,
                    dim: g.len() as u32,
                    x: [0.0; MAX_DIM],
                    joints_from: 0,
                    solver: solver::DEFAULT,
                    q_from: [0.0; MAX_JOINTS],
                    branch: u32::MAX,
                    track_steps: 0,
                };
                r.x[..g.len()].copy_from_slice(g);
                let t = Instant::now();
                let a = c.ik(r)?;
                lat.push(t.elapsed().as_secs_f64() * 1e6);
                kin_ok(&a)?;
            }
            let wall = start.elapsed().as_secs_f64();
            lat.sort_by(f64::total_cmp);
            let (p50, p99, max) = (
                babble::stats::quantile_sorted(&lat, 0.5),
                babble::stats::quantile_sorted(&lat, 0.99),
                lat[lat.len() - 1],
            );
            print(
                j,
                &json!({"n": n, "poll_us": poll_us, "p50_us": p50, "p99_us": p99, "max_us": max, "queries_per_s": n as f64 / wall, "prototypes": st.prototypes}),
                &format!("{n} IK round trips ({} prototypes, poll {poll_us} µs): p50 {p50:.1} µs, p99 {p99:.1} µs, max {max:.1} µs, {:.0} queries/s", st.prototypes, n as f64 / wall),
            );
        }
        Cmd::Completions { .. } => unreachable!("handled above"),
    }
    Ok(())
}

/// A posture given as one argument Q1,Q2,… (rad).
#[derive(Debug, Clone)]
struct Posture(Vec<f64>);

fn posture(s: &str) -> Result<Posture, String> {
    s.split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<Vec<_>, _>>()
        .map(Posture)
}

/// A branch name the daemon accepts (checked before anything is sent).
fn branch_name(n: &str) -> Result<(), Failure> {
    if n.is_empty()
        || n.len() > babble_protocol::validate::MAX_NAME
        || !n
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b))
    {
        return Err(Failure::Usage(format!(
            "--name {n:?}: 1 to {} ASCII letters, digits, '-', '_' or '.'",
            babble_protocol::validate::MAX_NAME
        )));
    }
    Ok(())
}

fn control_done(j: bool, a: babble_protocol::ControlAnswer) -> Result<(), Failure> {
    let doc = json!({
        "status": match a.status { answer::OK => "ok", answer::REJECTED => "rejected", answer::UNAVAILABLE => "unavailable", _ => "busy" },
        "reason": a.reason.as_string(),
        "values": &a.values[..(a.count as usize).min(MAX_JOINTS)],
    });
    if a.status != answer::OK {
        if j {
            print(j, &doc, "");
        }
        return Err(Failure::Rejected(a.reason.as_string()));
    }
    print(j, &doc, &a.reason.as_string());
    Ok(())
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    if let Err(f) = run(cli) {
        let (Failure::Rejected(m) | Failure::Usage(m) | Failure::NoDaemon(m)) = &f;
        eprintln!("babblectl: {m}");
        std::process::exit(f.code());
    }
}
