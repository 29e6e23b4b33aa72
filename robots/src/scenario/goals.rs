//! `[goals]` and `[[demos]]`: goal sets and demonstrated goals, with the
//! check that every goal is reachable.

use super::file::{DemoSection, GoalsSection};
use super::problems::Problems;
use crate::robot::Robot;

/// Distance below which a goal counts as reachable (metres).
pub const REACH_TOL: f64 = 1e-4;

/// The residual (m) of the reachability check every scenario goal passes:
/// damped-least-squares IK within the joint limits from `home` and a
/// fixed set of spread postures; a goal is reachable when it is at most
/// [`REACH_TOL`].
pub fn reach_residual(robot: &Robot, home: &[f64], goal: &[f64]) -> f64 {
    robot.reach_residual(goal, &reach_starts(robot, home))
}

/// Checks the number of training goals.
pub(super) fn check_counts(g: &GoalsSection, p: &mut Problems) {
    if g.train.is_empty() {
        p.push("goals.train = []: at least one training goal is needed");
    }
    if g.train.len() >= babble::goal_babbling::learner::MAX_GOALS {
        p.push(format!(
            "goals.train has {} goals: at most {} (x_home included)",
            g.train.len(),
            babble::goal_babbling::learner::MAX_GOALS - 1
        ));
    }
}

/// Checks every training and test goal (dimension, finite, reachable from
/// the robot's limits) and every demonstrated goal (dimension, finite;
/// demonstrations are judged by the learner, not here).
pub(super) fn check(
    g: &GoalsSection,
    demos: &[DemoSection],
    robot: &Robot,
    home: &[f64],
    p: &mut Problems,
) {
    let n = robot.dim();
    let starts = reach_starts(robot, home);
    for (set, goals) in [("goals.train", &g.train), ("goals.test", &g.test)] {
        for (i, goal) in goals.iter().enumerate() {
            let key = format!("{set}[{i}]");
            if goal.len() != n {
                p.push(format!(
                    "{key} = {goal:?}: has {} coordinates, the task space has {n}",
                    goal.len()
                ));
            } else if p.finite(&key, goal) {
                let res = robot.reach_residual(goal, &starts);
                if res > REACH_TOL {
                    p.push(format!(
                        "{key} = {goal:?}: outside the reachable workspace (closest reachable point is {:.1} mm away)",
                        res * 1e3
                    ));
                }
            }
        }
    }
    for (i, d) in demos.iter().enumerate() {
        if d.goal.len() != n {
            p.push(format!(
                "demos[{i}].goal = {:?}: has {} coordinates, the task space has {n}",
                d.goal,
                d.goal.len()
            ));
        } else {
            p.finite(&format!("demos[{i}].goal"), &d.goal);
        }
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
    for k in 0..12 {
        starts.push(
            lim.iter()
                .enumerate()
                .map(|(i, [lo, hi])| lo + (((i * 7 + k * 3) % 10) as f64 + 0.5) / 10.0 * (hi - lo))
                .collect(),
        );
    }
    starts
}
