//! `babble-sim scenario` (the generator's command line) and `babble-sim
//! fk` (a posture's tip position, for checking a model against a robot).

use anyhow::{bail, Context, Result};
use babble_robots::generate::{self, Request, RobotSpec};
use babble_robots::planar::PlanarArm;
use babble_robots::scenario::Scenario;
use babble_robots::Robot;
use std::path::{Path, PathBuf};

/// Comma-separated numbers (`name` names the flag in errors).
pub fn numbers(name: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|v| {
            let x: f64 = v
                .trim()
                .parse()
                .with_context(|| format!("{name}: {v:?} is not a number"))?;
            if !x.is_finite() {
                bail!("{name}: {v} is not a finite number");
            }
            Ok(x)
        })
        .collect()
}

/// `path` relative to the directory `from` (both made absolute first).
fn relative(path: &Path, from: &Path) -> Result<String> {
    let abs = |p: &Path| -> Result<PathBuf> {
        let p = if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir()?.join(p)
        };
        Ok(p.components().fold(PathBuf::new(), |mut acc, c| {
            match c {
                std::path::Component::ParentDir => {
                    acc.pop();
                }
                std::path::Component::CurDir => {}
                c => acc.push(c),
            }
            acc
        }))
    };
    let (p, f) = (abs(path)?, abs(from)?);
    let pc: Vec<_> = p.components().collect();
    let fc: Vec<_> = f.components().collect();
    let common = pc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..fc.len() {
        out.push("..");
    }
    for c in &pc[common..] {
        out.push(c);
    }
    Ok(out.to_string_lossy().into_owned())
}

/// `babble-sim scenario`'s flags.
#[derive(clap::Args)]
pub struct ScenarioArgs {
    /// The arm's URDF file (with --base and --tip).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// The chain's base link.
    #[arg(long)]
    pub base: Option<String>,
    /// The chain's tip link (its origin is the end effector).
    #[arg(long)]
    pub tip: Option<String>,
    /// Instead of --urdf: a planar arm of these link lengths, L1,L2,… (m).
    #[arg(long)]
    pub planar: Option<String>,
    /// With --planar: LOW,HIGH for every joint, or one pair for all (rad) [default: -pi,pi].
    #[arg(long, allow_hyphen_values = true)]
    pub limits: Option<String>,
    /// Home posture Q1,Q2,… (rad) [default: chosen away from the limits and singularities].
    #[arg(long, allow_hyphen_values = true)]
    pub home: Option<String>,
    /// The region to reach, XMIN,XMAX,YMIN,YMAX[,ZMIN,ZMAX] (m) [default: all the arm reaches].
    #[arg(long = "box", allow_hyphen_values = true)]
    pub region: Option<String>,
    /// Goal grid spacing (m) [default: the smallest of reach/10 · 1.25^k with at most 200 goals inside --box; over the whole region R/10 · 1.25^k, k ≥ −4, with at most 600].
    #[arg(long)]
    pub spacing: Option<f64>,
    /// Number of test goals.
    #[arg(long, default_value_t = 100)]
    pub test: usize,
    /// Seed of the sampling (and the scenario's seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Scenario name [default: the output file's stem].
    #[arg(long)]
    pub name: Option<String>,
    /// Where to write the scenario (TOML).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn scenario(a: ScenarioArgs, command: String) -> Result<()> {
    let out_dir = a.out.parent().map(Path::to_path_buf).unwrap_or_default();
    let (robot, spec) = match (&a.urdf, &a.planar) {
        (Some(u), None) => {
            let (Some(base), Some(tip)) = (&a.base, &a.tip) else {
                bail!("--urdf needs --base LINK and --tip LINK");
            };
            if a.limits.is_some() {
                bail!("--limits is for --planar; narrow a URDF arm's limits with joint_limits in the scenario");
            }
            let chain = babble_robots::urdf::load(u, base, tip)?;
            let spec = RobotSpec::Urdf {
                urdf: relative(u, &out_dir)?,
                base: base.clone(),
                tip: tip.clone(),
            };
            (Robot::Chain(chain), spec)
        }
        (None, Some(p)) => {
            let links = numbers("--planar", p)?;
            if links.is_empty() || links.iter().any(|l| *l <= 0.0) {
                bail!("--planar: link lengths must be > 0 metres");
            }
            let lim = numbers(
                "--limits",
                a.limits
                    .as_deref()
                    .unwrap_or("-3.141592653589793,3.141592653589793"),
            )?;
            let limits: Vec<[f64; 2]> = match lim.len() {
                2 => vec![[lim[0], lim[1]]; links.len()],
                n if n == 2 * links.len() => lim.chunks(2).map(|c| [c[0], c[1]]).collect(),
                n => bail!("--limits: {n} numbers; give LOW,HIGH for every joint, or one pair for all {} joints", links.len()),
            };
            if let Some((i, [lo, hi])) = limits.iter().enumerate().find(|(_, [lo, hi])| lo >= hi) {
                bail!("--limits: joint {i} has low {lo} >= high {hi}");
            }
            (
                Robot::Planar(PlanarArm {
                    links: links.clone(),
                    limits,
                }),
                RobotSpec::Planar { links },
            )
        }
        _ => bail!("give exactly one of --urdf FILE (with --base and --tip) or --planar LINKS"),
    };
    let region = match &a.region {
        None => None,
        Some(b) => {
            let v = numbers("--box", b)?;
            if v.len() != 2 * robot.dim() {
                bail!(
                    "--box: {} numbers; give LOW,HIGH for each of the {} task coordinates (m)",
                    v.len(),
                    robot.dim()
                );
            }
            let pairs: Vec<[f64; 2]> = v.chunks(2).map(|c| [c[0], c[1]]).collect();
            if let Some((i, [lo, hi])) = pairs.iter().enumerate().find(|(_, [lo, hi])| lo >= hi) {
                bail!("--box: coordinate {i} has low {lo} >= high {hi}");
            }
            Some(pairs)
        }
    };
    let home = a
        .home
        .as_deref()
        .map(|h| numbers("--home", h))
        .transpose()?;
    let name = a.name.clone().unwrap_or_else(|| {
        a.out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "generated".into())
    });
    let req = Request {
        name,
        spec,
        home,
        region,
        spacing: a.spacing,
        test: a.test,
        seed: a.seed,
        command,
    };
    let g = generate::generate(&req, &robot)?;
    std::fs::write(&a.out, &g.toml).with_context(|| format!("writing {}", a.out.display()))?;
    // What was written must load as a scenario.
    Scenario::load(&a.out)
        .with_context(|| format!("{} was written but does not load", a.out.display()))?;
    println!(
        "wrote {}: {} training goals on a {:.4} m grid ({} grid points dropped within half a spacing of the region's boundary, {} unreachable), {} test goals, home {:?} at x_home {:?} (reach {:.3} m)",
        a.out.display(),
        g.train.len(),
        g.spacing,
        g.dropped_margin,
        g.dropped_unreachable,
        g.test.len(),
        g.home.iter().map(|v| (v * 1e4).round() / 1e4).collect::<Vec<_>>(),
        g.x_home.iter().map(|v| (v * 1e4).round() / 1e4).collect::<Vec<_>>(),
        g.reach
    );
    Ok(())
}

/// `fk`: the tip position (m) of posture `q` (rad) of the scenario's robot.
pub fn fk(scenario: &Path, q: &[f64], json: bool) -> Result<()> {
    let sc = Scenario::load(scenario)?;
    let m = sc.robot.dof();
    if q.len() != m {
        bail!(
            "{} joint values given, the robot of {} has {m}",
            q.len(),
            scenario.display()
        );
    }
    if let Some(v) = q.iter().find(|v| !v.is_finite()) {
        bail!("joint value {v} is not a finite number");
    }
    let x = sc.robot.fk_vec(q);
    let inside = q
        .iter()
        .zip(sc.robot.limits())
        .all(|(v, [lo, hi])| v >= lo && v <= hi);
    if json {
        println!(
            "{}",
            serde_json::json!({"q": q, "x": x, "in_limits": inside})
        );
    } else {
        println!(
            "x = [{}] m{}",
            x.iter()
                .map(|v| format!("{v:.9}"))
                .collect::<Vec<_>>()
                .join(", "),
            if inside {
                ""
            } else {
                " (the posture is outside the joint limits)"
            }
        );
    }
    Ok(())
}

/// `fk --stdin`: one posture per input line (rad), one position per output
/// line (m). A line with the wrong count or a non-finite value is an error
/// that names the line.
pub fn fk_stream(scenario: &Path) -> Result<()> {
    use std::io::{BufRead, Write};
    let sc = Scenario::load(scenario)?;
    let m = sc.robot.dof();
    let mut x = vec![0.0; sc.robot.dim()];
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut q = Vec::with_capacity(m);
    for (i, line) in stdin.lock().lines().enumerate() {
        let line = line.context("reading standard input")?;
        if line.trim().is_empty() {
            continue;
        }
        q.clear();
        for t in line.split_whitespace() {
            let v: f64 = t
                .parse()
                .with_context(|| format!("line {}: {t:?} is not a number", i + 1))?;
            if !v.is_finite() {
                bail!("line {}: joint value {v} is not a finite number", i + 1);
            }
            q.push(v);
        }
        if q.len() != m {
            bail!(
                "line {}: {} joint values, the robot has {m}",
                i + 1,
                q.len()
            );
        }
        sc.robot.fk(&q, &mut x);
        let text: Vec<String> = x.iter().map(|v| format!("{v:.12}")).collect();
        writeln!(out, "{}", text.join(" "))?;
        out.flush()?;
    }
    Ok(())
}
