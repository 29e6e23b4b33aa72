//! A fresh learner from the scenario, and what a saved one differs in.

use crate::learner::Learner;
use crate::session::{Pace, ScheduledBranch};
use anyhow::Result;
use babble::discovery::branches::BranchingGb;
use babble::oarbf::associative::AssociativeGb;
use babble::GoalBabbling;
use babble_robots::motion::MoveClock;
use babble_robots::scenario::Scenario;

/// The posture a fresh learner starts from (rad): the first scheduled
/// branch's home with an associative learner, else the scenario's home.
pub fn start_home(sc: &Scenario) -> Vec<f64> {
    match (&sc.oarbf, sc.branches.first()) {
        (Some(_), Some(b)) => b.home.clone(),
        _ => sc.home.clone(),
    }
}

/// The arm's timing (the velocity limits and shortest motion the
/// real-time loop plans with, `dwell_s` settle time) and the scenario's
/// test schedule.
pub fn pace(sc: &Scenario, dwell_s: f64) -> Pace {
    Pace {
        clock: MoveClock::new(&sc.max_velocity, sc.motion_time_s, dwell_s, &start_home(sc)),
        test_every: sc.test_every_epochs,
    }
}

/// The scenario's branch schedule.
pub fn schedule(sc: &Scenario) -> Vec<ScheduledBranch> {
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
pub fn query_params(sc: &Scenario) -> babble::oarbf::QueryParams {
    sc.oarbf.as_ref().map(|o| o.query).unwrap_or_default()
}

/// A fresh learner (x_home: observed at the start posture, m): Goal
/// Babbling that opens its own branches when the scenario has
/// `[discovery]` (all of them feeding an OARBF if it also has `[oarbf]`),
/// associative Goal Babbling when it has `[oarbf]` alone (its first
/// branch, or one named "home" at the scenario's home posture), else plain
/// Goal Babbling.
pub fn new_learner(sc: &Scenario, x_home: &[f64]) -> Result<Learner> {
    let seed = babble::support::seeds::run(sc.seed, sc.learning.signal, 0);
    if let Some(d) = &sc.discovery {
        let mut b = BranchingGb::new(
            sc.learning.clone(),
            d.clone(),
            sc.robot.limits().to_vec(),
            &sc.home,
            x_home,
            sc.train.clone(),
            seed,
        )?;
        if let Some(o) = &sc.oarbf {
            b.attach_net(&sc.workspace, o.beta_x, o.beta_q)?;
        }
        tracing::info!(
            "branch discovery: up to {} branches, opened by the learner itself ([discovery]){}",
            d.max_branches,
            b.net().map_or(String::new(), |n| format!(
                "; every branch feeds the OARBF (beta_x {}, beta_q {})",
                n.beta_x(),
                n.beta_q()
            ))
        );
        return Ok(Learner::Branching(b));
    }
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
    let (mut gb, added) = GoalBabbling::new(
        sc.learning.clone(),
        sc.robot.limits().to_vec(),
        &sc.home,
        x_home,
        sc.train.clone(),
        seed,
    )?;
    // A lost-run guard on the lean protocol (babble::goal_babbling::learner::guard).
    gb.guard_if_lean();
    if added {
        tracing::info!("x_home {x_home:?} added as a training goal");
    }
    Ok(Learner::Single(gb))
}

/// The scenario's learning (and OARBF spread) parameters that differ from
/// those a saved learner was built with, as `key saved -> scenario`.
pub fn changed_parameters(learner: &Learner, sc: &Scenario) -> Vec<String> {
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
    if let (Some(net), Some(o)) = (learner.net(), &sc.oarbf) {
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
