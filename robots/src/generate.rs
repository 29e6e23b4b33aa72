//! The scenario generator: a complete scenario for any arm from its model
//! and the region it should reach, so that nobody writes goal grids or
//! tunes parameters by hand.
//!
//! 1. **Reachable region**: `SAMPLES` postures uniform within the joint
//!    limits (seeded); their tip positions mark occupied voxels of edge
//!    `spacing / 2`.
//! 2. **Training goals**: the points of a grid of `spacing` over the
//!    occupied voxels' bounding box (inside `--box` if given) whose voxel is
//!    occupied and whose neighbours half a spacing away along every axis are
//!    too (the margin from the region's boundary); then each is checked
//!    reachable by damped-least-squares IK within the limits, started from
//!    the posture that marked its voxel. Goals that fail are dropped and
//!    counted.
//! 3. **Home posture** (unless given): of `HOME_CANDIDATES` postures with
//!    every joint in the middle half of its range (away from the limits),
//!    the one of largest manipulability √det(J Jᵀ) (position Jacobian: away
//!    from singularities) whose tip lies inside the goal region.
//! 4. **Test goals**: tips of further uniform postures that land inside the
//!    goal region (occupied, inside the margin and the box).
//! 5. **Parameters** from the arm's reach R (the largest sampled tip
//!    distance from the base): radius r = 0.1 R, step length 0.03 R,
//!    w_eff cap R (m/rad); σ = 0.05 rad, η = 0.3, κ = 1, λ = 0.5, n = 4,
//!    L = 100, OEMR on: the planar10 values, whose arm has R = 1 m.

use crate::robot::Robot;
use babble::support::rng::Rng;
use std::collections::HashMap;
use std::fmt::Write;

/// Postures sampled to find the reachable region.
pub const SAMPLES: usize = 200_000;
/// Candidate home postures.
pub const HOME_CANDIDATES: usize = 4_000;
/// Most training goals the default spacing gives inside a `--box`.
pub const DEFAULT_MAX_GOALS: usize = 200;
/// Most training goals the default spacing gives over a whole reachable
/// region (no `--box`), where branch discovery learns.
pub const WHOLE_MAX_GOALS: usize = 600;
/// Steps of 1.25 below R/10 the default spacing may take over a whole
/// region (to R/10 / 1.25^4 = 0.041 R).
const MAX_FINER_STEPS: usize = 4;
use crate::scenario::goals::REACH_TOL;

/// How the scenario names its robot.
#[derive(Debug, Clone)]
pub enum RobotSpec {
    /// `kind = "urdf"`: `urdf` as written in the scenario (relative to it).
    Urdf {
        urdf: String,
        base: String,
        tip: String,
    },
    /// `kind = "planar"`.
    Planar { links: Vec<f64> },
}

/// What to generate.
#[derive(Debug, Clone)]
pub struct Request {
    pub name: String,
    pub spec: RobotSpec,
    /// Home posture (rad); `None`: chosen (module docs).
    pub home: Option<Vec<f64>>,
    /// The region the arm should reach, [low, high] per coordinate (m);
    /// `None`: all it can reach.
    pub region: Option<Vec<[f64; 2]>>,
    /// Goal grid spacing (m); `None`: the smallest of R/10 · 1.25^k that
    /// gives at most [`DEFAULT_MAX_GOALS`] goals inside a box (k ≥ 0), at
    /// most [`WHOLE_MAX_GOALS`] over the whole region (k ≥ −4).
    pub spacing: Option<f64>,
    pub test: usize,
    pub seed: u64,
    /// The command that generated it, for the file's header.
    pub command: String,
}

/// The generated scenario and what it contains.
#[derive(Debug, Clone)]
pub struct Generated {
    pub toml: String,
    pub home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub train: Vec<Vec<f64>>,
    pub test: Vec<Vec<f64>>,
    pub spacing: f64,
    pub reach: f64,
    /// Grid points in occupied voxels dropped for the margin.
    pub dropped_margin: usize,
    /// Grid points dropped because IK could not reach them.
    pub dropped_unreachable: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GenerateError {
    #[error("--home has {got} joints, the robot has {expected}")]
    HomeJoints { got: usize, expected: usize },
    #[error("--home joint {index} = {value} is outside its limits [{lo}, {hi}]")]
    HomeLimits {
        index: usize,
        value: f64,
        lo: f64,
        hi: f64,
    },
    #[error("--box has {got} pairs, the task space has {expected} coordinates")]
    BoxDim { got: usize, expected: usize },
    #[error("--spacing {0}: must be a finite number > 0 metres")]
    Spacing(f64),
    #[error("no training goal is left: {reason}; widen --box or lower --spacing")]
    NoGoals { reason: String },
    #[error("no home posture among {0} candidates (every joint in the middle half of its range) reaches inside the goal region; give one with --home")]
    NoHome(usize),
    #[error("--test {0}: at most 10000")]
    TooManyTests(usize),
}

type Key = [i64; 3];

struct Region {
    voxel: f64,
    /// Occupied voxel → a posture whose tip lies in it.
    occupied: HashMap<Key, Vec<f64>>,
    n: usize,
}

impl Region {
    fn key(&self, x: &[f64]) -> Key {
        let mut k = [0i64; 3];
        for (i, v) in x.iter().enumerate().take(self.n) {
            k[i] = (v / self.voxel).floor() as i64;
        }
        k
    }

    /// Occupied, and so are the points `margin` away along every axis.
    fn inside(&self, x: &[f64], margin: f64) -> bool {
        if !self.occupied.contains_key(&self.key(x)) {
            return false;
        }
        let mut p = x.to_vec();
        for i in 0..self.n {
            for s in [-1.0, 1.0] {
                p[i] = x[i] + s * margin;
                if !self.occupied.contains_key(&self.key(&p)) {
                    return false;
                }
            }
            p[i] = x[i];
        }
        true
    }
}

fn uniform_posture(limits: &[[f64; 2]], rng: &mut Rng, shrink: f64) -> Vec<f64> {
    limits
        .iter()
        .map(|[lo, hi]| {
            let mid = 0.5 * (lo + hi);
            let half = 0.5 * (hi - lo) * shrink;
            mid - half + 2.0 * half * rng.uniform()
        })
        .collect()
}

fn in_box(x: &[f64], region: &Option<Vec<[f64; 2]>>) -> bool {
    region
        .as_ref()
        .is_none_or(|b| x.iter().zip(b).all(|(v, [lo, hi])| v >= lo && v <= hi))
}

/// √det(J Jᵀ) of the position Jacobian (forward differences).
fn manipulability(robot: &Robot, q: &[f64]) -> f64 {
    let j = robot.jacobian(q);
    (&j * j.transpose()).determinant().max(0.0).sqrt()
}

/// Grid points (m), each with the posture (rad) that marked its voxel.
type Cells = Vec<(Vec<f64>, Vec<f64>)>;

/// The grid points of `spacing` inside the region (occupied, with margin,
/// in the box), and how many occupied ones the margin dropped.
fn grid(
    region: &Region,
    spacing: f64,
    bbox: &[[f64; 2]],
    boxed: &Option<Vec<[f64; 2]>>,
) -> (Cells, usize) {
    let n = region.n;
    let counts: Vec<i64> = bbox
        .iter()
        .map(|[lo, hi]| ((hi - lo) / spacing).floor() as i64 + 1)
        .collect();
    let mut out = Vec::new();
    let mut dropped = 0;
    let mut idx = vec![0i64; n];
    loop {
        let x: Vec<f64> = (0..n)
            .map(|i| bbox[i][0] + idx[i] as f64 * spacing)
            .collect();
        if in_box(&x, boxed) {
            if let Some(q) = region.occupied.get(&region.key(&x)) {
                if region.inside(&x, 0.5 * spacing) {
                    out.push((x, q.clone()));
                } else {
                    dropped += 1;
                }
            }
        }
        let mut i = 0;
        loop {
            if i == n {
                return (out, dropped);
            }
            idx[i] += 1;
            if idx[i] < counts[i] {
                break;
            }
            idx[i] = 0;
            i += 1;
        }
    }
}

/// Generates the scenario (see the module docs for every rule).
pub fn generate(req: &Request, robot: &Robot) -> Result<Generated, GenerateError> {
    let (n, m) = (robot.dim(), robot.dof());
    let limits = robot.limits().to_vec();
    if let Some(b) = &req.region {
        if b.len() != n {
            return Err(GenerateError::BoxDim {
                got: b.len(),
                expected: n,
            });
        }
    }
    if let Some(s) = req.spacing {
        if !(s > 0.0 && s.is_finite()) {
            return Err(GenerateError::Spacing(s));
        }
    }
    if req.test > 10_000 {
        return Err(GenerateError::TooManyTests(req.test));
    }
    if let Some(h) = &req.home {
        if h.len() != m {
            return Err(GenerateError::HomeJoints {
                got: h.len(),
                expected: m,
            });
        }
        for (i, (v, [lo, hi])) in h.iter().zip(&limits).enumerate() {
            if !(v >= lo && v <= hi) {
                return Err(GenerateError::HomeLimits {
                    index: i,
                    value: *v,
                    lo: *lo,
                    hi: *hi,
                });
            }
        }
    }
    let mut rng = Rng::derive(req.seed, &[0x5CE7]);
    let samples: Vec<(Vec<f64>, Vec<f64>)> = (0..SAMPLES)
        .map(|_| {
            let q = uniform_posture(&limits, &mut rng, 1.0);
            let x = robot.fk_vec(&q);
            (q, x)
        })
        .collect();
    let reach = samples
        .iter()
        .map(|(_, x)| x.iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let mut bbox = vec![[f64::INFINITY, f64::NEG_INFINITY]; n];
    for (_, x) in &samples {
        if in_box(x, &req.region) {
            for i in 0..n {
                bbox[i][0] = bbox[i][0].min(x[i]);
                bbox[i][1] = bbox[i][1].max(x[i]);
            }
        }
    }
    if !bbox[0][0].is_finite() {
        return Err(GenerateError::NoGoals {
            reason: format!("none of {SAMPLES} sampled postures reaches inside --box"),
        });
    }
    let at = |spacing: f64| {
        let mut region = Region {
            voxel: 0.5 * spacing,
            occupied: HashMap::new(),
            n,
        };
        for (q, x) in &samples {
            let k = region.key(x);
            region.occupied.entry(k).or_insert_with(|| q.clone());
        }
        let cells = grid(&region, spacing, &bbox, &req.region);
        (region, cells)
    };
    let most = if req.region.is_some() {
        DEFAULT_MAX_GOALS
    } else {
        WHOLE_MAX_GOALS
    };
    // The default: the smallest R/10 · 1.25^k with at most `most` goals;
    // k < 0 (finer than R/10) only over a whole region.
    let (spacing, region, cells) = match req.spacing {
        Some(s) => {
            let (region, cells) = at(s);
            (s, region, cells)
        }
        None => {
            let mut spacing = reach / 10.0;
            let mut best = at(spacing);
            while best.1 .0.len() > most {
                spacing *= 1.25;
                best = at(spacing);
            }
            if req.region.is_none() {
                for _ in 0..MAX_FINER_STEPS {
                    let finer = at(spacing / 1.25);
                    if finer.1 .0.len() > most {
                        break;
                    }
                    spacing /= 1.25;
                    best = finer;
                }
            }
            (spacing, best.0, best.1)
        }
    };
    let (cells, dropped_margin) = cells;
    let mut train = Vec::new();
    let mut dropped_unreachable = 0;
    for (x, q) in cells {
        let x = rounded(&x);
        if robot.reach_residual(&x, &[q]) <= REACH_TOL {
            train.push(x);
        } else {
            dropped_unreachable += 1;
        }
    }
    if train.is_empty() {
        return Err(GenerateError::NoGoals {
            reason: format!(
                "{dropped_margin} grid points were within half a spacing of the region's boundary, {dropped_unreachable} unreachable"
            ),
        });
    }
    let margin = 0.5 * spacing;
    let inside = |x: &[f64]| in_box(x, &req.region) && region.inside(x, margin);
    let home = match &req.home {
        Some(h) => h.clone(),
        None => {
            let mut best: Option<(f64, Vec<f64>)> = None;
            for _ in 0..HOME_CANDIDATES {
                let q = uniform_posture(&limits, &mut rng, 0.5);
                if !inside(&robot.fk_vec(&q)) {
                    continue;
                }
                let w = manipulability(robot, &q);
                if best.as_ref().is_none_or(|(b, _)| w > *b) {
                    best = Some((w, q));
                }
            }
            best.ok_or(GenerateError::NoHome(HOME_CANDIDATES))?.1
        }
    };
    let x_home = robot.fk_vec(&home);
    // Every goal written must pass the loader's own reachability check
    // (from the home posture and fixed spread postures), as written.
    let loads = |x: &[f64]| crate::scenario::goals::reach_residual(robot, &home, x) <= REACH_TOL;
    let before = train.len();
    train.retain(|x| loads(x));
    dropped_unreachable += before - train.len();
    let mut test = Vec::new();
    let mut tries = 0;
    while test.len() < req.test && tries < 1_000_000 {
        tries += 1;
        let q = uniform_posture(&limits, &mut rng, 1.0);
        let x = rounded(&robot.fk_vec(&q));
        if inside(&x) && loads(&x) {
            test.push(x);
        }
    }
    let ws: Vec<[f64; 2]> = bbox
        .iter()
        .map(|[lo, hi]| [lo - spacing, hi + spacing])
        .collect();
    let toml = write_toml(
        req,
        robot,
        &home,
        &x_home,
        &train,
        &test,
        &ws,
        spacing,
        reach,
        dropped_margin,
        dropped_unreachable,
    );
    Ok(Generated {
        toml,
        home,
        x_home,
        train,
        test,
        spacing,
        reach,
        dropped_margin,
        dropped_unreachable,
    })
}

/// Goals are written to the micrometre.
fn rounded(x: &[f64]) -> Vec<f64> {
    x.iter().map(|v| (v * 1e6).round() / 1e6).collect()
}

fn list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{:.6}", x)).collect();
    format!("[{}]", parts.join(", "))
}

/// `key = [ … ]`, one goal a line, after a comment counting them.
fn goal_list(s: &mut String, key: &str, goals: &[Vec<f64>], what: &str) {
    let _ = writeln!(s, "# {} {what}", goals.len());
    let _ = writeln!(s, "{key} = [");
    for g in goals {
        let _ = writeln!(s, "  {},", list(g));
    }
    s.push_str("]\n");
}

#[allow(clippy::too_many_arguments)]
fn write_toml(
    req: &Request,
    robot: &Robot,
    home: &[f64],
    x_home: &[f64],
    train: &[Vec<f64>],
    test: &[Vec<f64>],
    ws: &[[f64; 2]],
    spacing: f64,
    reach: f64,
    dropped_margin: usize,
    dropped_unreachable: usize,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Generated by: {}", req.command);
    let _ = writeln!(
        s,
        "# babble-sim scenario: goals on a {spacing:.4} m grid over the reachable region"
    );
    let _ = writeln!(
        s,
        "# (sampled from {SAMPLES} postures within the joint limits), half a spacing"
    );
    let _ = writeln!(
        s,
        "# inside its boundary; {} training goals written, {dropped_margin} grid points",
        train.len()
    );
    let _ = writeln!(
        s,
        "# dropped for the margin and {dropped_unreachable} as unreachable. Parameters from the"
    );
    let _ = writeln!(
        s,
        "# arm's reach R = {reach:.4} m (docs/scenarios.md, \"Generated scenarios\")."
    );
    let _ = writeln!(s, "name = {:?}", req.name);
    let _ = writeln!(s, "seed = {}", req.seed);
    s.push_str("\n[robot]\n");
    match &req.spec {
        RobotSpec::Urdf { urdf, base, tip } => {
            let _ = writeln!(s, "kind = \"urdf\"\nurdf = {urdf:?}                 # relative to this file\nbase = {base:?}\ntip = {tip:?}");
            let _ = writeln!(
                s,
                "# joint limits from the URDF: {}",
                robot
                    .limits()
                    .iter()
                    .map(|[a, b]| format!("[{a:.4}, {b:.4}]"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        RobotSpec::Planar { links } => {
            let _ = writeln!(
                s,
                "kind = \"planar\"\nlinks = {}                  # m",
                list(links)
            );
            // Limits at full precision: the goals were checked against them.
            let lim: Vec<String> = robot
                .limits()
                .iter()
                .map(|[a, b]| format!("[{a:?}, {b:?}]"))
                .collect();
            let _ = writeln!(s, "joint_limits = [{}]   # rad", lim.join(", "));
        }
    }
    let _ = writeln!(
        s,
        "home = {}       # rad{}",
        list(home),
        if req.home.is_some() {
            " (given)"
        } else {
            ": the most manipulable of the candidates with every joint in the middle half of its range"
        }
    );
    let _ = writeln!(s, "# x_home = {} m", list(x_home));
    if let Some(v) = robot.velocity_limits() {
        let _ = writeln!(
            s,
            "max_velocity = {}   # rad/s (m/s for prismatic joints), from the URDF",
            list(v)
        );
    }
    let w: Vec<String> = ws.iter().map(|p| list(p)).collect();
    let _ = writeln!(
        s,
        "workspace = [{}]   # m: the region's bounding box plus one spacing",
        w.join(", ")
    );
    s.push_str("\n[goals]\n");
    goal_list(
        &mut s,
        "train",
        train,
        "training goals (x_home is added by the loader)",
    );
    goal_list(
        &mut s,
        "test",
        test,
        "test goals: tips of uniform random postures inside the region",
    );
    s.push_str("\n[learning]\n");
    let _ = writeln!(s, "radius = {:.6}          # r = 0.1 R (m)", 0.1 * reach);
    let _ = writeln!(
        s,
        "step_length = {:.6}     # 0.03 R (m): N = ceil(distance / step_length)",
        0.03 * reach
    );
    let _ = writeln!(s, "w_eff_max = {:.6}       # R (m/rad)", reach);
    s.push_str("sigma = 0.05                 # rad\neta = 0.3\nkappa = 1.0\nlambda = 0.5\nwindow = 4\nsamples_per_epoch = 100\nreplay = true\n");
    // Goal selection by the kind of region. In a box, at random: on arms
    // nobody tuned, interest lost runs there (the worst of 20 runs 9.1× and
    // 6.8× the median on the UR5e and Panda boxes). Over the whole region,
    // where each branch practises only the goals of its frontier and damps
    // those it keeps failing, interest: the worst of 20 runs 1.3–2.0× the
    // median on every generated whole region, random goals 18× on
    // planar7-60deg-whole (docs/results/whole-workspace.md).
    if req.region.is_some() {
        s.push_str("signal = \"random\"            # interest loses runs in an untuned box (docs/scenarios.md)\n");
    } else {
        s.push_str(
            "signal = \"interest\"          # whole region, branch discovery (docs/scenarios.md)\n",
        );
        // The whole reachable region: one home posture's branch does not
        // cover it; the learner opens its own (babble::discovery::branches). Its
        // samples are shared by up to max_branches learners, so each
        // epoch's samples are replayed 5 times (OEMR, §3.5).
        s.push_str(
            "replay_passes = 5            # whole region: the samples are shared by the branches\n",
        );
        // Exploration that shrinks as the branches reach the goal set:
        // up to 10 σ while the RMS error is large, σ below r / 2
        // (docs/results/whole-workspace.md: learning early).
        s.push_str(
            "sigma_max = 0.5              # rad, 10 sigma: noise x 2 RMS / r within [1, 10] (docs/scenarios.md)\n",
        );
        let b = babble::discovery::branches::BranchParams::for_radius(0.1 * reach);
        s.push_str("\n[discovery]                  # branches the learner opens itself; the rule of BranchParams::for_radius(r)\n");
        let _ = writeln!(
            s,
            "reach_m = {:.6}           # 0.1 r (m): a goal counts as reached below this",
            b.reach_m
        );
        let _ = writeln!(s, "max_branches = {}", b.max_branches);
        let _ = writeln!(s, "patience_epochs = {}", b.patience_epochs);
        let _ = writeln!(s, "blowup_factor = {}", b.blowup_factor);
        let _ = writeln!(s, "memory_cell_m = {:.6}     # r / 2 (m)", b.memory_cell_m);
        let _ = writeln!(s, "memory_cells = {}", b.memory_cells);
    }
    s
}
