//! Scenario files (TOML): the robot, the goal sets and the learning
//! parameters of one experiment. docs/scenarios.md documents every key.
//! Validation collects every problem and names the offending key and value.
//!
//! - `file`: the TOML sections as written;
//! - `robot`: the robot model and its limits, home and workspace;
//! - [`goals`]: goal sets, demonstrations and the reachability check;
//! - `oarbf`: the OARBF settings and solution branches;
//! - `learning`: the learning parameters.

mod file;
pub mod goals;
mod learning;
mod oarbf;
mod problems;
mod robot;

use crate::robot::Robot;
use babble::LearningParams;
use problems::Problems;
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
    /// Branch discovery over a whole reachable region (`[discovery]`).
    pub discovery: Option<babble::discovery::branches::BranchParams>,
    pub learning: LearningParams,
    /// babbled executes the test goals every this many epochs (`None`:
    /// only when asked); `learning.protocol` sets it.
    pub test_every_epochs: Option<u64>,
}

impl Scenario {
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|err| ScenarioError::Read {
            path: p.clone(),
            err,
        })?;
        Scenario::parse(&text, &p)
    }

    /// Parses and validates a scenario; `path` names it in errors.
    pub fn parse(text: &str, path: &str) -> Result<Scenario, ScenarioError> {
        let f: file::File = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: path.into(),
            message: e.to_string(),
        })?;
        let mut p = Problems::default();
        let dir = Path::new(path).parent().unwrap_or(Path::new("."));
        let Some(robot) = robot::build(&f.robot, dir, &mut p) else {
            return Err(p.into_error(path));
        };
        let limits = robot::check(&f.robot, &robot, &mut p);
        goals::check_counts(&f.goals, &mut p);
        p.bail(path)?;
        let x_home = robot.fk_vec(&f.robot.home);
        goals::check(&f.goals, &f.demos, &robot, &f.robot.home, &mut p);
        let oarbf = f.oarbf.as_ref().map(|o| oarbf::config(o, &mut p));
        let branches = oarbf::branches(&f.branches, &robot, &mut p);
        if !f.branches.is_empty() && f.oarbf.is_none() {
            p.push("[[branches]] need an [oarbf] section (beta_x): the branches are consolidated in the OARBF");
        }
        let mut learning = learning::params(&f.learning, &f.extrinsic, &mut p);
        let test_every_epochs = learning::protocol(&f.learning, &mut learning, &mut p);
        p.extend(
            learning
                .validation
                .problems()
                .into_iter()
                .map(|e| format!("learning.{e}")),
        );
        let discovery = f
            .discovery
            .as_ref()
            .map(|d| learning::discovery(d, learning.radius, &mut p));
        if discovery.is_none() && learning.sigma_max.is_some() {
            p.push("learning.sigma_max: only with [discovery] (the exploration scale follows the error over the branches the learner opens)");
        }
        if discovery.is_some() && !f.branches.is_empty() {
            p.push("[discovery] cannot be combined with [[branches]]: discovery opens its branches itself (an [oarbf] section is allowed: every branch found feeds it)");
        }
        p.bail(path)?;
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
            max_velocity: limits.max_velocity,
            motion_time_s: f.robot.motion_time_s,
            workspace: limits.workspace,
            train,
            test: f.goals.test,
            demos: f.demos.iter().map(|d| (d.goal.clone(), d.epoch)).collect(),
            home_added,
            learning,
            test_every_epochs,
            oarbf,
            branches,
            discovery,
        })
    }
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

    /// `[discovery]`: keys left out follow the rule for the learning
    /// radius; bad values and combinations are named.
    #[test]
    fn discovery_section() {
        let s = Scenario::parse(
            &format!("{GOOD}radius = 0.2\n[discovery]\nmax_branches = 4\n"),
            "t.toml",
        )
        .unwrap();
        let d = s.discovery.unwrap();
        let rule = babble::discovery::branches::BranchParams::for_radius(0.2);
        assert_eq!(d.max_branches, 4);
        assert_eq!(
            (d.reach_m, d.patience_epochs),
            (rule.reach_m, rule.patience_epochs)
        );
        assert!(Scenario::parse(GOOD, "t.toml").unwrap().discovery.is_none());
        let e = problems(&format!("{GOOD}[discovery]\nreach_m = -1.0\n"));
        assert!(e.contains("branches.reach_m = -1"), "{e}");
        let e = problems(&format!("{GOOD}sigma_max = 0.5\n"));
        assert!(
            e.contains("learning.sigma_max: only with [discovery]"),
            "{e}"
        );
        let e = problems(&format!("{GOOD}sigma_max = 0.01\n[discovery]\n"));
        assert!(
            e.contains("learning.sigma_max = 0.01: must be a finite number >= sigma"),
            "{e}"
        );
        let sc =
            Scenario::parse(&format!("{GOOD}sigma_max = 0.5\n[discovery]\n"), "t.toml").unwrap();
        assert_eq!(sc.learning.sigma_max, Some(0.5));
        let e = problems(&format!("{GOOD}[discovery]\nbogus = 1\n"));
        assert!(e.contains("bogus"), "{e}");
        // Discovered branches may feed an OARBF; given ones are refused.
        let both = Scenario::parse(
            &format!("{GOOD}[discovery]\n[oarbf]\nbeta_x = 5.0\n"),
            "t.toml",
        )
        .unwrap();
        assert!(both.discovery.is_some() && both.oarbf.is_some());
        let e = problems(&format!(
            "{GOOD}[discovery]\n[oarbf]\nbeta_x = 5.0\n[[branches]]\nname = \"b\"\nhome = [0.1, 0.2]\nepochs = 3\n"
        ));
        assert!(
            e.contains("[discovery] cannot be combined with [[branches]]"),
            "{e}"
        );
    }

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
