//! Scenario files (TOML): the robot, the goal sets and the learning
//! parameters of one experiment. Every key is documented in README.md.
//! Validation names the offending key and value.

use crate::baxter::BaxterArm;
use crate::planar::PlanarArm;
use crate::robot::Robot;
use babble::{LearningParams, Signal};
use serde::Deserialize;
use std::path::Path;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ScenarioError {
    /// (The I/O error is part of the message, not a separate `source`, so
    /// an error chain does not print it twice.)
    #[error("cannot read scenario {path}: {err}")]
    Read { path: String, err: std::io::Error },
    #[error("scenario {path} is not valid TOML for a babble scenario: {message}")]
    Parse { path: String, message: String },
    #[error("scenario {path} has invalid values:\n  - {}", .problems.join("\n  - "))]
    Invalid { path: String, problems: Vec<String> },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default = "default_seed")]
    seed: u64,
    robot: RobotSection,
    goals: GoalsSection,
    #[serde(default)]
    learning: LearningSection,
    /// Goals a human demonstrates, as the robot's perception observes them.
    #[serde(default)]
    demos: Vec<DemoSection>,
    /// Learning from demonstrated goals (§4.2–4.3).
    #[serde(default)]
    extrinsic: ExtrinsicSection,
    /// The Online Associative RBF network (§5.1–5.2).
    oarbf: Option<OarbfSection>,
    /// Solution branches: home postures explored one after the other.
    #[serde(default)]
    branches: Vec<BranchSection>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct OarbfSection {
    beta_x: f64,
    beta_q: Option<f64>,
    e_th: Option<f64>,
    fixed_point_tol: Option<f64>,
    seed_window: Option<f64>,
    retarget_rounds: Option<usize>,
    retarget_above: Option<f64>,
    max_iterations: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BranchSection {
    name: String,
    /// Home posture (rad).
    home: Vec<f64>,
    /// Epochs explored from this home before the next branch takes over.
    epochs: u64,
}

/// The OARBF settings of a scenario.
#[derive(Debug, Clone)]
pub struct OarbfConfig {
    pub beta_x: f64,
    /// Explicit joint-space spread; None: βq = n/m·βx (Eq. 5.2).
    pub beta_q: Option<f64>,
    pub query: babble::oarbf::QueryParams,
}

/// One solution branch of a scenario.
#[derive(Debug, Clone)]
pub struct BranchConfig {
    pub name: String,
    pub home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub epochs: u64,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct ExtrinsicSection {
    enabled: Option<bool>,
    w0: Option<f64>,
    wa: Option<f64>,
    baseline_epochs: Option<usize>,
    deterioration_tolerance: Option<f64>,
    max_epochs: Option<u64>,
    merge_distance_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DemoSection {
    /// Position (m).
    goal: Vec<f64>,
    /// Observed once the daemon has finished this many epochs.
    epoch: u64,
}

fn default_seed() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSection {
    kind: String,
    links: Option<Vec<f64>>,
    /// Baxter: the end-effector link ("left_gripper", default, or "left_hand").
    tip: Option<String>,
    joint_limits: Option<Vec<Vec<f64>>>,
    home: Vec<f64>,
    /// Std of Gaussian observation noise per coordinate (metres).
    #[serde(default)]
    noise_m: f64,
    /// Joint velocity limits (rad/s), one per joint; default 1.0 each.
    max_velocity: Option<Vec<f64>>,
    /// Real time: every motion to a new target takes at least this long
    /// (s); the thesis's Baxter took ~3 s per sample through MoveIt.
    #[serde(default)]
    motion_time_s: f64,
    /// Axis-aligned workspace bounds (m), one [low, high] per coordinate;
    /// default ± the arm's reach.
    workspace: Option<Vec<Vec<f64>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GoalsSection {
    train: Vec<Vec<f64>>,
    #[serde(default)]
    test: Vec<Vec<f64>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct LearningSection {
    eta: Option<f64>,
    sigma: Option<f64>,
    sigma_by_range: Option<bool>,
    kappa: Option<f64>,
    radius: Option<f64>,
    lambda: Option<f64>,
    alpha: Option<f64>,
    window: Option<usize>,
    steps_per_goal: Option<usize>,
    step_length: Option<f64>,
    samples_per_epoch: Option<usize>,
    replay: Option<bool>,
    replay_passes: Option<usize>,
    signal: Option<String>,
    trial_error: Option<String>,
    w_eff_max: Option<f64>,
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub seed: u64,
    pub robot: Robot,
    pub home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub noise_m: f64,
    /// Joint velocity limits (rad/s).
    pub max_velocity: Vec<f64>,
    /// Shortest motion to a new target in real time (s); 0: as fast as
    /// the velocity limits allow. Lockstep ignores it.
    pub motion_time_s: f64,
    /// Workspace bounds (m): goals and queries outside are refused.
    pub workspace: Vec<[f64; 2]>,
    pub train: Vec<Vec<f64>>,
    pub test: Vec<Vec<f64>>,
    /// Demonstrated goals (position in m, epoch when observed). They are not
    /// checked against the workspace: the daemon judges them.
    pub demos: Vec<(Vec<f64>, u64)>,
    /// x_home was not among the training goals and was appended.
    pub home_added: bool,
    pub oarbf: Option<OarbfConfig>,
    /// Empty unless `[[branches]]` are given.
    pub branches: Vec<BranchConfig>,
    pub learning: LearningParams,
}

/// Distance below which a goal counts as reachable (metres).
const REACH_TOL: f64 = 1e-4;

impl Scenario {
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|err| ScenarioError::Read {
            path: p.clone(),
            err,
        })?;
        Scenario::parse(&text, &p)
    }

    pub fn parse(text: &str, path: &str) -> Result<Scenario, ScenarioError> {
        let f: File = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        let mut problems = Vec::new();
        let finite = |key: &str, v: &[f64], problems: &mut Vec<String>| {
            if v.iter().any(|x| !x.is_finite()) {
                problems.push(format!("{key} = {v:?}: non-finite number"));
                false
            } else {
                true
            }
        };
        let robot = match f.robot.kind.as_str() {
            "planar" => {
                let links = f.robot.links.clone().unwrap_or_else(|| vec![0.1; 10]);
                let m = links.len();
                if m == 0 {
                    problems.push("robot.links = []: at least one link is needed".into());
                }
                if finite("robot.links", &links, &mut problems) {
                    for (i, l) in links.iter().enumerate() {
                        if *l <= 0.0 {
                            problems.push(format!(
                                "robot.links[{i}] = {l}: link lengths must be > 0 metres"
                            ));
                        }
                    }
                }
                let raw =
                    f.robot.joint_limits.clone().unwrap_or_else(|| {
                        vec![vec![-std::f64::consts::PI, std::f64::consts::PI]; m]
                    });
                if raw.len() != m {
                    problems.push(format!(
                        "robot.joint_limits has {} pairs but robot.links has {m} links",
                        raw.len()
                    ));
                }
                let mut limits = Vec::new();
                for (i, pair) in raw.iter().enumerate() {
                    let key = format!("robot.joint_limits[{i}]");
                    if pair.len() != 2 {
                        problems.push(format!("{key} = {pair:?}: expected [low, high] in radians"));
                    } else if finite(&key, pair, &mut problems) {
                        if pair[0] >= pair[1] {
                            problems.push(format!("{key} = {pair:?}: low must be below high"));
                        }
                        limits.push([pair[0], pair[1]]);
                    }
                }
                Robot::Planar(PlanarArm { links, limits })
            }
            "baxter" => {
                if f.robot.links.is_some() || f.robot.joint_limits.is_some() {
                    problems.push("robot.links / robot.joint_limits: not for kind = \"baxter\" (its chain and limits come from sim/robots/baxter_left_arm.json)".into());
                }
                let tip = f.robot.tip.as_deref().unwrap_or("left_gripper");
                match BaxterArm::left_arm(tip) {
                    Ok(a) => Robot::Baxter(a),
                    Err(e) => {
                        problems.push(format!("robot.tip = {tip:?}: {e}"));
                        return Err(ScenarioError::Invalid {
                            path: path.into(),
                            problems,
                        });
                    }
                }
            }
            other => {
                problems.push(format!(
                    "robot.kind = \"{other}\": unknown robot kind (known: \"planar\", \"baxter\")"
                ));
                return Err(ScenarioError::Invalid {
                    path: path.into(),
                    problems,
                });
            }
        };
        let (n, m) = (robot.dim(), robot.dof());
        if f.robot.home.len() != m {
            problems.push(format!(
                "robot.home = {:?}: has {} joints, the robot has {m}",
                f.robot.home,
                f.robot.home.len()
            ));
        } else if finite("robot.home", &f.robot.home, &mut problems) && robot.limits().len() == m {
            for (i, (q, [lo, hi])) in f.robot.home.iter().zip(robot.limits()).enumerate() {
                if q < lo || q > hi {
                    problems.push(format!(
                        "robot.home[{i}] = {q}: outside its joint limits [{lo}, {hi}]"
                    ));
                }
            }
        }
        if !(f.robot.noise_m >= 0.0 && f.robot.noise_m.is_finite()) {
            problems.push(format!(
                "robot.noise_m = {}: must be a finite number >= 0 metres",
                f.robot.noise_m
            ));
        }
        let max_velocity = f.robot.max_velocity.clone().unwrap_or_else(|| {
            robot
                .velocity_limits()
                .map_or_else(|| vec![1.0; m], |v| v.to_vec())
        });
        if max_velocity.len() != m {
            problems.push(format!(
                "robot.max_velocity has {} values, the robot has {m} joints",
                max_velocity.len()
            ));
        } else if let Some((i, v)) = max_velocity
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            problems.push(format!(
                "robot.max_velocity[{i}] = {v}: must be a finite number > 0 rad/s"
            ));
        }
        if !(f.robot.motion_time_s >= 0.0 && f.robot.motion_time_s <= 600.0) {
            problems.push(format!(
                "robot.motion_time_s = {}: must lie in [0, 600] seconds",
                f.robot.motion_time_s
            ));
        }
        let reach = robot.max_reach();
        let mut workspace = vec![[-reach, reach]; n];
        if let Some(ws) = &f.robot.workspace {
            if ws.len() != n {
                problems.push(format!(
                    "robot.workspace has {} pairs, the task space has {n} coordinates",
                    ws.len()
                ));
            } else {
                for (i, pair) in ws.iter().enumerate() {
                    if pair.len() != 2 || !pair.iter().all(|v| v.is_finite()) || pair[0] >= pair[1]
                    {
                        problems.push(format!("robot.workspace[{i}] = {pair:?}: expected finite [low, high] in metres"));
                    } else {
                        workspace[i] = [pair[0], pair[1]];
                    }
                }
            }
        }
        if f.goals.train.is_empty() {
            problems.push("goals.train = []: at least one training goal is needed".into());
        }
        if f.goals.train.len() >= babble::babbling::MAX_GOALS {
            problems.push(format!(
                "goals.train has {} goals: at most {} (x_home included)",
                f.goals.train.len(),
                babble::babbling::MAX_GOALS - 1
            ));
        }
        if !problems.is_empty() {
            return Err(ScenarioError::Invalid {
                path: path.into(),
                problems,
            });
        }
        let x_home = robot.fk_vec(&f.robot.home);
        let starts = reach_starts(&robot, &f.robot.home);
        for (set, goals) in [
            ("goals.train", &f.goals.train),
            ("goals.test", &f.goals.test),
        ] {
            for (i, g) in goals.iter().enumerate() {
                let key = format!("{set}[{i}]");
                if g.len() != n {
                    problems.push(format!(
                        "{key} = {g:?}: has {} coordinates, the task space has {n}",
                        g.len()
                    ));
                } else if finite(&key, g, &mut problems) {
                    let res = robot.reach_residual(g, &starts);
                    if res > REACH_TOL {
                        problems.push(format!(
                            "{key} = {g:?}: outside the reachable workspace (closest reachable point is {:.1} mm away)",
                            res * 1e3
                        ));
                    }
                }
            }
        }
        for (i, d) in f.demos.iter().enumerate() {
            if d.goal.len() != n {
                problems.push(format!(
                    "demos[{i}].goal = {:?}: has {} coordinates, the task space has {n}",
                    d.goal,
                    d.goal.len()
                ));
            } else {
                finite(&format!("demos[{i}].goal"), &d.goal, &mut problems);
            }
        }
        let mut oarbf = None;
        if let Some(o) = &f.oarbf {
            let mut query = babble::oarbf::QueryParams::default();
            if let Some(e) = o.e_th {
                query.e_th = e;
            }
            if let Some(t) = o.fixed_point_tol {
                query.fixed_point_tol = t;
            }
            if let Some(w) = o.seed_window {
                query.seed_window = w;
            }
            if let Some(r) = o.retarget_rounds {
                query.retarget_rounds = r;
            }
            if let Some(a) = o.retarget_above {
                query.retarget_above = a;
            }
            if let Some(i) = o.max_iterations {
                query.max_iterations = i;
            }
            if !(o.beta_x > 0.0 && o.beta_x.is_finite()) {
                problems.push(format!(
                    "oarbf.beta_x = {}: must be a finite number > 0",
                    o.beta_x
                ));
            }
            if let Some(b) = o.beta_q {
                if !(b > 0.0 && b.is_finite()) {
                    problems.push(format!(
                        "oarbf.beta_q = {b}: must be a finite number > 0 (or left out: n/m * beta_x)"
                    ));
                }
            }
            if !(query.e_th > 0.0 && query.e_th.is_finite()) {
                problems.push(format!(
                    "oarbf.e_th = {}: must be a finite number > 0 metres",
                    query.e_th
                ));
            }
            if !(query.fixed_point_tol > 0.0 && query.fixed_point_tol.is_finite()) {
                problems.push(format!(
                    "oarbf.fixed_point_tol = {}: must be a finite number > 0 (normalised units)",
                    query.fixed_point_tol
                ));
            }
            if !(query.seed_window >= 0.0 && query.seed_window.is_finite()) {
                problems.push(format!(
                    "oarbf.seed_window = {}: must be a finite number >= 0 (0: IK starts from the previous posture itself)",
                    query.seed_window
                ));
            }
            if query.max_iterations == 0 {
                problems.push("oarbf.max_iterations = 0: must be >= 1".into());
            }
            if !(query.retarget_above >= 0.0 && query.retarget_above.is_finite()) {
                problems.push(format!(
                    "oarbf.retarget_above = {}: must be a finite number >= 0 metres",
                    query.retarget_above
                ));
            }
            oarbf = Some(OarbfConfig {
                beta_x: o.beta_x,
                beta_q: o.beta_q,
                query,
            });
        }
        let mut branches = Vec::new();
        for (i, b) in f.branches.iter().enumerate() {
            let key = format!("branches[{i}].home");
            if b.home.len() != m {
                problems.push(format!(
                    "{key} = {:?}: has {} joints, the robot has {m}",
                    b.home,
                    b.home.len()
                ));
            } else if finite(&key, &b.home, &mut problems) {
                if let Some((j, q)) = b
                    .home
                    .iter()
                    .zip(robot.limits())
                    .enumerate()
                    .find(|(_, (q, [lo, hi]))| *q < lo || *q > hi)
                    .map(|(j, (q, _))| (j, q))
                {
                    problems.push(format!("{key}[{j}] = {q}: outside its joint limits"));
                } else {
                    branches.push(BranchConfig {
                        name: b.name.clone(),
                        home: b.home.clone(),
                        x_home: robot.fk_vec(&b.home),
                        epochs: b.epochs,
                    });
                }
            }
        }
        if !f.branches.is_empty() && f.oarbf.is_none() {
            problems.push("[[branches]] need an [oarbf] section (beta_x): the branches are consolidated in the OARBF".into());
        }
        let mut learning = LearningParams::default();
        let l = &f.learning;
        macro_rules! take {
            ($($k:ident),*) => { $( if let Some(v) = l.$k { learning.$k = v; } )* };
        }
        take!(
            eta,
            sigma,
            sigma_by_range,
            kappa,
            radius,
            lambda,
            alpha,
            window,
            steps_per_goal,
            samples_per_epoch,
            replay,
            replay_passes
        );
        let x = &f.extrinsic;
        macro_rules! take_x {
            ($($k:ident),*) => { $( if let Some(v) = x.$k { learning.extrinsic.$k = v; } )* };
        }
        take_x!(
            enabled,
            w0,
            wa,
            baseline_epochs,
            deterioration_tolerance,
            max_epochs,
            merge_distance_m
        );
        learning.step_length = l.step_length;
        learning.w_eff_max = l.w_eff_max;
        if let Some(t) = &l.trial_error {
            match babble::params::TrialError::parse(t) {
                Some(te) => learning.trial_error = te,
                None => problems.push(format!(
                    "learning.trial_error = \"{t}\": expected \"performance\" or \"exploratory\""
                )),
            }
        }
        if let Some(s) = &l.signal {
            match s.parse::<Signal>() {
                Ok(sig) => learning.signal = sig,
                Err(e) => problems.push(format!("learning.signal = \"{s}\": {e}")),
            }
        }
        problems.extend(learning.problems().into_iter().map(|p| {
            if p.starts_with("extrinsic.") {
                p
            } else {
                format!("learning.{p}")
            }
        }));
        if !problems.is_empty() {
            return Err(ScenarioError::Invalid {
                path: path.into(),
                problems,
            });
        }
        let mut train = f.goals.train;
        let home_added = !train
            .iter()
            .any(|g| g.iter().zip(&x_home).all(|(a, b)| (a - b).abs() < 1e-9));
        if home_added {
            train.push(x_home.clone());
        }
        Ok(Scenario {
            name: f.name,
            seed: f.seed,
            robot,
            home: f.robot.home,
            x_home,
            noise_m: f.robot.noise_m,
            max_velocity,
            motion_time_s: f.robot.motion_time_s,
            workspace,
            train,
            test: f.goals.test,
            demos: f.demos.iter().map(|d| (d.goal.clone(), d.epoch)).collect(),
            home_added,
            learning,
            oarbf,
            branches,
        })
    }
}

/// Deterministic IK start postures for the reachability check: home, zero,
/// and a few spread postures inside the limits.
fn reach_starts(robot: &Robot, home: &[f64]) -> Vec<Vec<f64>> {
    let lim = robot.limits();
    let mut starts = vec![home.to_vec()];
    for f in [0.5, 0.25, 0.75, 0.1, 0.9] {
        starts.push(lim.iter().map(|[lo, hi]| lo + f * (hi - lo)).collect());
    }
    for k in 0..4 {
        starts.push(
            lim.iter()
                .enumerate()
                .map(|(i, [lo, hi])| lo + (((i * 7 + k * 3) % 10) as f64 + 0.5) / 10.0 * (hi - lo))
                .collect(),
        );
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[robot]
kind = "planar"
links = [0.5, 0.5]
joint_limits = [[-3.0, 3.0], [0.0, 3.0]]
home = [0.3, 1.2]
[goals]
train = [[0.6, 0.4], [0.3, 0.7]]
test = [[0.5, 0.5]]
[learning]
eta = 0.2
"#;

    #[test]
    fn parses_and_adds_home() {
        let s = Scenario::parse(GOOD, "t.toml").unwrap();
        assert!(s.home_added);
        assert_eq!(s.train.len(), 3);
        assert_eq!(s.learning.eta, 0.2);
        assert_eq!(s.learning.radius, LearningParams::default().radius);
    }

    fn problems(text: &str) -> String {
        match Scenario::parse(text, "t.toml") {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted:\n{text}"),
        }
    }

    #[test]
    fn rejections_name_key_and_value() {
        let e = problems(&GOOD.replace("[0.5, 0.5]]", "[1.5, 0.2]]"));
        assert!(
            e.contains("goals.test[0] = [1.5, 0.2]: outside the reachable workspace"),
            "{e}"
        );
        let e = problems(&GOOD.replace("[0.3, 0.7]]", "[0.3, 0.7, 0.1]]"));
        assert!(
            e.contains("goals.train[1] = [0.3, 0.7, 0.1]: has 3 coordinates"),
            "{e}"
        );
        let e = problems(&GOOD.replace("home = [0.3, 1.2]", "home = [0.3, 1.2, 0.0]"));
        assert!(
            e.contains("robot.home") && e.contains("has 3 joints, the robot has 2"),
            "{e}"
        );
        let e = problems(&GOOD.replace("[[-3.0, 3.0], [0.0, 3.0]]", "[[-3.0, 3.0]]"));
        assert!(
            e.contains("robot.joint_limits has 1 pairs but robot.links has 2 links"),
            "{e}"
        );
        let e = problems(&GOOD.replace("eta = 0.2", "eta = nan"));
        assert!(e.contains("learning.eta = NaN"), "{e}");
        let e = problems(&GOOD.replace("[0.6, 0.4]", "[inf, 0.4]"));
        assert!(e.contains("goals.train[0] = [inf, 0.4]: non-finite"), "{e}");
        let e = problems(&GOOD.replace("eta = 0.2", "etta = 0.2"));
        assert!(e.contains("unknown field `etta`"), "{e}");
        let e = problems(&GOOD.replace("kind = \"planar\"", "kind = \"delta\""));
        assert!(e.contains("robot.kind = \"delta\""), "{e}");
        let e = problems(&format!("{GOOD}\n[extrinsic]\nwa = 0.5\n"));
        assert!(
            e.contains("extrinsic.wa = 0.5: must be finite and > w0 = 1"),
            "{e}"
        );
        let e = problems(&format!("{GOOD}\n[extrinsic]\nw_a = 5.0\n"));
        assert!(e.contains("unknown field `w_a`"), "{e}");
        let ok = Scenario::parse(
            &format!("{GOOD}\n[extrinsic]\nenabled = false\nmax_epochs = 7\n"),
            "t",
        )
        .unwrap();
        assert!(!ok.learning.extrinsic.enabled && ok.learning.extrinsic.max_epochs == 7);
        let e = problems(&format!("{GOOD}\n[oarbf]\nbeta_x = 5.0\nbeta_q = -1.0\n"));
        assert!(
            e.contains("oarbf.beta_q = -1: must be a finite number > 0"),
            "{e}"
        );
        let ok = Scenario::parse(
            &format!("{GOOD}\n[oarbf]\nbeta_x = 5.0\nbeta_q = 2.5\n"),
            "t",
        )
        .unwrap();
        assert_eq!(ok.oarbf.unwrap().beta_q, Some(2.5));
        let e = problems(&format!(
            "{GOOD}\n[oarbf]\nbeta_x = 5.0\nfixed_point_tol = 0.0\n"
        ));
        assert!(
            e.contains("oarbf.fixed_point_tol = 0: must be a finite number > 0"),
            "{e}"
        );
        let ok = Scenario::parse(
            &format!("{GOOD}\n[oarbf]\nbeta_x = 5.0\nfixed_point_tol = 1e-6\n"),
            "t",
        )
        .unwrap();
        assert_eq!(ok.oarbf.unwrap().query.fixed_point_tol, 1e-6);
        let e = problems(&format!(
            "{GOOD}\n[oarbf]\nbeta_x = 5.0\nseed_window = -1.0\n"
        ));
        assert!(e.contains("oarbf.seed_window = -1: must be"), "{e}");
        let e = problems(&format!(
            "{GOOD}\n[oarbf]\nbeta_x = 5.0\nretarget_above = -0.001\n"
        ));
        assert!(e.contains("oarbf.retarget_above = -0.001: must be"), "{e}");
        let q = Scenario::parse(
            &format!(
                "{GOOD}\n[oarbf]\nbeta_x = 5.0\nretarget_rounds = 0\nretarget_above = 0.002\n"
            ),
            "t",
        )
        .unwrap()
        .oarbf
        .unwrap()
        .query;
        assert_eq!((q.retarget_rounds, q.retarget_above), (0, 0.002));
        let e = problems(&GOOD.replace("eta = 0.2", "window = 3\nsignal = \"best\""));
        assert!(
            e.contains("learning.window = 3") && e.contains("learning.signal = \"best\""),
            "{e}"
        );
    }
}
