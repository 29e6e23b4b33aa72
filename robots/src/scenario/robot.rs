//! `[robot]`: which robot, its joint and velocity limits, its home posture
//! and the workspace goals and queries must lie in.

use super::file::RobotSection;
use super::problems::Problems;
use crate::planar::PlanarArm;
use crate::robot::Robot;
use std::path::Path;

/// The robot model `[robot]` describes; `None` when it cannot be built at
/// all (unknown kind, unreadable URDF, unknown tip), with the reason in
/// `p`. `dir` is the scenario file's directory.
pub(super) fn build(r: &RobotSection, dir: &Path, p: &mut Problems) -> Option<Robot> {
    match r.kind.as_str() {
        "planar" => {
            if r.urdf.is_some() || r.base.is_some() || r.tip.is_some() {
                p.push("robot.urdf / robot.base / robot.tip: not for kind = \"planar\"");
            }
            Some(Robot::Planar(planar(r, p)))
        }
        "baxter" => {
            if r.links.is_some() || r.joint_limits.is_some() || r.urdf.is_some() || r.base.is_some()
            {
                p.push("robot.links / robot.joint_limits / robot.urdf / robot.base: not for kind = \"baxter\" (its chain and limits come from robots/data/baxter/baxter_left_arm.urdf)");
            }
            let tip = r.tip.as_deref().unwrap_or("left_gripper");
            match crate::baxter::left_arm(tip) {
                Ok(a) => Some(Robot::Chain(a)),
                Err(e) => {
                    p.push(format!("robot.tip = {tip:?}: {e}"));
                    None
                }
            }
        }
        "urdf" => urdf(r, dir, p),
        other => {
            p.push(format!(
                "robot.kind = \"{other}\": unknown robot kind (known: \"planar\", \"urdf\", \"baxter\")"
            ));
            None
        }
    }
}

/// A serial chain from a URDF file: `urdf` (relative to the scenario),
/// `base` and `tip` links; `joint_limits` may narrow the file's limits.
fn urdf(r: &RobotSection, dir: &Path, p: &mut Problems) -> Option<Robot> {
    if r.links.is_some() {
        p.push("robot.links: not for kind = \"urdf\" (the chain comes from the URDF)");
    }
    let (Some(file), Some(base), Some(tip)) = (&r.urdf, &r.base, &r.tip) else {
        p.push("kind = \"urdf\" needs robot.urdf (the file, relative to the scenario), robot.base and robot.tip (link names)");
        return None;
    };
    let mut chain = match crate::urdf::load(&dir.join(file), base, tip) {
        Ok(c) => c,
        Err(e) => {
            p.push(format!("robot.urdf = {file:?}: {e}"));
            return None;
        }
    };
    if let Some(raw) = &r.joint_limits {
        let m = chain.dof();
        if raw.len() != m {
            p.push(format!(
                "robot.joint_limits has {} pairs, the chain from {base:?} to {tip:?} has {m} joints",
                raw.len()
            ));
            return None;
        }
        for (i, pair) in raw.iter().enumerate() {
            let key = format!("robot.joint_limits[{i}]");
            let [lo, hi] = chain.limits[i];
            if pair.len() != 2 || !p.finite(&key, pair) || pair[0] >= pair[1] {
                p.push(format!(
                    "{key} = {pair:?}: expected finite [low, high], low below high"
                ));
            } else if pair[0] < lo || pair[1] > hi {
                p.push(format!(
                    "{key} = {pair:?}: outside the URDF's limits [{lo}, {hi}] of joint '{}' (joint_limits can only narrow them)",
                    chain.joints[i].name
                ));
            } else {
                chain.limits[i] = [pair[0], pair[1]];
            }
        }
    }
    Some(Robot::Chain(chain))
}

/// A planar chain: `links` (m, default ten of 0.1 m) and `joint_limits`
/// (rad, default ±π each).
fn planar(r: &RobotSection, p: &mut Problems) -> PlanarArm {
    let links = r.links.clone().unwrap_or_else(|| vec![0.1; 10]);
    let m = links.len();
    if m == 0 {
        p.push("robot.links = []: at least one link is needed");
    }
    if p.finite("robot.links", &links) {
        for (i, l) in links.iter().enumerate() {
            if *l <= 0.0 {
                p.push(format!(
                    "robot.links[{i}] = {l}: link lengths must be > 0 metres"
                ));
            }
        }
    }
    let raw = r
        .joint_limits
        .clone()
        .unwrap_or_else(|| vec![vec![-std::f64::consts::PI, std::f64::consts::PI]; m]);
    if raw.len() != m {
        p.push(format!(
            "robot.joint_limits has {} pairs but robot.links has {m} links",
            raw.len()
        ));
    }
    let mut limits = Vec::new();
    for (i, pair) in raw.iter().enumerate() {
        let key = format!("robot.joint_limits[{i}]");
        if pair.len() != 2 {
            p.push(format!("{key} = {pair:?}: expected [low, high] in radians"));
        } else if p.finite(&key, pair) {
            if pair[0] >= pair[1] {
                p.push(format!("{key} = {pair:?}: low must be below high"));
            }
            limits.push([pair[0], pair[1]]);
        }
    }
    PlanarArm { links, limits }
}

/// What `[robot]` gives beyond the model itself.
pub(super) struct RobotLimits {
    /// Joint velocity limits (rad/s).
    pub(super) max_velocity: Vec<f64>,
    /// Workspace bounds (m), one [low, high] per task-space coordinate.
    pub(super) workspace: Vec<[f64; 2]>,
}

/// Checks the home posture, the noise, the velocity limits, the motion
/// time and the workspace of `[robot]` against the model.
pub(super) fn check(r: &RobotSection, robot: &Robot, p: &mut Problems) -> RobotLimits {
    let (n, m) = (robot.dim(), robot.dof());
    if r.home.len() != m {
        p.push(format!(
            "robot.home = {:?}: has {} joints, the robot has {m}",
            r.home,
            r.home.len()
        ));
    } else if p.finite("robot.home", &r.home) && robot.limits().len() == m {
        for (i, (q, [lo, hi])) in r.home.iter().zip(robot.limits()).enumerate() {
            if q < lo || q > hi {
                p.push(format!(
                    "robot.home[{i}] = {q}: outside its joint limits [{lo}, {hi}]"
                ));
            }
        }
    }
    if !(r.noise_m >= 0.0 && r.noise_m.is_finite()) {
        p.push(format!(
            "robot.noise_m = {}: must be a finite number >= 0 metres",
            r.noise_m
        ));
    }
    let max_velocity = match (&r.max_velocity, robot) {
        (Some(v), _) => v.clone(),
        (None, Robot::Chain(c)) => {
            if let Some(i) = c.velocity.iter().position(|v| *v <= 0.0) {
                p.push(format!(
                    "robot.max_velocity: joint '{}' has no velocity limit in the URDF; give robot.max_velocity (one per joint, rad/s)",
                    c.joints[i].name
                ));
            }
            c.velocity.clone()
        }
        (None, Robot::Planar(_)) => vec![1.0; m],
    };
    if max_velocity.len() != m {
        p.push(format!(
            "robot.max_velocity has {} values, the robot has {m} joints",
            max_velocity.len()
        ));
    } else if let Some((i, v)) = max_velocity
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        p.push(format!(
            "robot.max_velocity[{i}] = {v}: must be a finite number > 0 rad/s"
        ));
    }
    if !(r.motion_time_s >= 0.0 && r.motion_time_s <= 600.0) {
        p.push(format!(
            "robot.motion_time_s = {}: must lie in [0, 600] seconds",
            r.motion_time_s
        ));
    }
    let reach = robot.max_reach();
    let mut workspace = vec![[-reach, reach]; n];
    if let Some(ws) = &r.workspace {
        if ws.len() != n {
            p.push(format!(
                "robot.workspace has {} pairs, the task space has {n} coordinates",
                ws.len()
            ));
        } else {
            for (i, pair) in ws.iter().enumerate() {
                if pair.len() != 2 || !pair.iter().all(|v| v.is_finite()) || pair[0] >= pair[1] {
                    p.push(format!(
                        "robot.workspace[{i}] = {pair:?}: expected finite [low, high] in metres"
                    ));
                } else {
                    workspace[i] = [pair[0], pair[1]];
                }
            }
        }
    }
    RobotLimits {
        max_velocity,
        workspace,
    }
}
