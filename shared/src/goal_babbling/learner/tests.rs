use super::*;
use crate::goal_babbling::selection::Signal;

/// A 2-link planar arm, enough to check the loop end to end.
pub(super) fn fk(q: &[f64]) -> Vec<f64> {
    let (a, b) = (q[0], q[0] + q[1]);
    vec![0.5 * a.cos() + 0.5 * b.cos(), 0.5 * a.sin() + 0.5 * b.sin()]
}

pub(super) fn setup(signal: Signal, replay: bool) -> GoalBabbling {
    let params = LearningParams {
        signal,
        replay,
        eta: 0.2,
        sigma: 0.05,
        radius: 0.1,
        samples_per_epoch: 50,
        ..Default::default()
    };
    let q_home = [0.3, 1.2];
    let goals = vec![
        vec![0.6, 0.4],
        vec![0.3, 0.7],
        vec![0.7, 0.1],
        vec![0.5, 0.6],
    ];
    let (gb, added) = GoalBabbling::new(
        params,
        vec![[-3.0, 3.0], [0.0, 3.0]],
        &q_home,
        &fk(&q_home),
        goals,
        1,
    )
    .unwrap();
    assert!(added);
    gb
}

use crate::params::TrialError;

fn run(gb: &mut GoalBabbling, epochs: usize) -> f64 {
    let mut last = 0.0;
    for _ in 0..epochs {
        loop {
            let q = gb.next_command().to_vec();
            assert!(q
                .iter()
                .zip(gb.limits())
                .all(|(v, [l, h])| v >= l && v <= h));
            if gb.observe(&fk(&q)).unwrap().epoch_done {
                break;
            }
        }
        let errs: Vec<f64> = gb
            .goals()
            .iter()
            .map(|g| dist(&fk(&gb.estimate(g).unwrap()), g))
            .collect();
        last = crate::support::stats::rmse(&errs);
        gb.end_epoch(&errs).unwrap();
    }
    last
}

#[test]
fn learns_a_two_link_arm() {
    for (signal, te) in [
        (Signal::Interest, TrialError::Performance),
        (Signal::Interest, TrialError::Exploratory),
        (Signal::Random, TrialError::Performance),
    ] {
        let mut gb = setup(signal, true);
        gb.params.trial_error = te;
        let before: Vec<f64> = gb
            .goals()
            .iter()
            .map(|g| dist(&fk(&gb.estimate(g).unwrap()), g))
            .collect();
        let after = run(&mut gb, 100);
        assert!(
            after < 0.2 * crate::support::stats::rmse(&before),
            "{signal}: {after} vs {before:?}"
        );
        assert!(after < 0.01, "{signal} {te:?}: RMSE {after} m");
    }
}

#[test]
fn deterministic_and_observe_needs_a_command() {
    let mut a = setup(Signal::Interest, true);
    let mut b = setup(Signal::Interest, true);
    assert_eq!(a.observe(&[0.0, 0.0]), Err(BabbleError::NoPendingCommand));
    assert_eq!(run(&mut a, 5), run(&mut b, 5));
    assert!(a == b);
    a.next_command();
    assert!(a.observe(&[f64::NAN, 0.0]).is_err());
    assert!(a.end_epoch(&[0.0]).is_err());
}

#[test]
fn evaluations_follow_paths_and_are_not_samples() {
    let mut gb = setup(Signal::Interest, false);
    let steps = gb.params.steps_per_goal;
    for trial in 0..6 {
        for k in 0..steps {
            let q = gb.next_command().to_vec();
            assert!(!gb.pending_is_evaluation());
            let out = gb.observe(&fk(&q)).unwrap();
            assert!(
                out.sample && out.goal_error.is_none(),
                "trial {trial} step {k}"
            );
        }
        let q = gb.next_command().to_vec();
        assert!(gb.pending_is_evaluation());
        let goal = gb.path_goal;
        // The evaluation command is the noise-free, clamped estimate.
        assert_eq!(q, gb.estimate(&gb.goals()[goal].clone()).unwrap());
        let before = gb.llm().clone();
        let out = gb.observe(&fk(&q)).unwrap();
        assert!(!out.sample);
        assert_eq!(out.goal_error.unwrap().0, goal);
        assert_eq!(gb.errors().latest(goal), Some(out.goal_error.unwrap().1));
        assert!(*gb.llm() == before, "evaluations must not train");
    }
    assert_eq!(gb.samples(), 6 * steps as u64);
}

#[test]
fn the_goal_set_is_capped() {
    let mut gb = setup(Signal::Interest, false);
    let mut k = 0;
    while gb.goals().len() < MAX_GOALS {
        gb.add_goal(&[0.3 + 1e-4 * k as f64, 0.3]).unwrap();
        k += 1;
    }
    let e = gb.add_goal(&[0.9, 0.9]).unwrap_err().to_string();
    assert!(e.contains("full") && e.contains("remove goals"), "{e}");
    assert!(gb.judge_demo(&[0.9, 0.9], 0.5).is_err());
    assert_eq!(gb.goals().len(), MAX_GOALS);
    // Room again after a removal.
    gb.remove_goal(0).unwrap();
    gb.add_goal(&[0.9, 0.9]).unwrap();
}

#[test]
fn goals_can_be_added_and_removed() {
    let mut gb = setup(Signal::Interest, false);
    let n = gb.goals().len();
    assert_eq!(gb.add_goal(&[0.4, 0.4]).unwrap(), n);
    assert_eq!(gb.add_goal(&[0.4, 0.4]).unwrap(), n, "duplicates merge");
    assert!(gb.add_goal(&[f64::NAN, 0.0]).is_err());
    assert!(gb.remove_goal(gb.home_goal()).is_err());
    assert!(gb.remove_goal(99).is_err());
    gb.remove_goal(0).unwrap();
    assert_eq!(gb.goals().len(), n);
    assert_eq!(gb.errors().len(), n);
    run(&mut gb, 3);
}

/// The goal of the path under way, and the goal it ends at until the next
/// path leaves it, are refused with "try again"; once practice has moved
/// on, the same goal is removed.
#[test]
fn the_goal_under_practice_is_removed_only_after_practice_moves_on() {
    let mut gb = setup(Signal::Interest, false);
    // Step until a path toward a goal other than x_home is under way.
    let g = loop {
        let q = gb.next_command().to_vec();
        if gb.path_goal != gb.home_goal() && gb.path_step < gb.path_len {
            gb.observe(&fk(&q)).unwrap();
            break gb.path_goal;
        }
        gb.observe(&fk(&q)).unwrap();
    };
    let n = gb.goals().len();
    let mut refused = 0;
    let mut steps = 0;
    loop {
        match gb.remove_goal(g) {
            Ok(()) => break,
            Err(e) => {
                assert!(e.to_string().contains("try again in a moment"), "{e}");
                assert!(
                    gb.path_goal == g || gb.current_goal == Some(g) || gb.evaluate_goal == Some(g),
                    "refused while goal {g} is not in use"
                );
                refused += 1;
            }
        }
        let q = gb.next_command().to_vec();
        gb.observe(&fk(&q)).unwrap();
        steps += 1;
        assert!(steps < 10_000, "goal {g} stayed in use");
    }
    assert!(refused > 0, "the path toward goal {g} was under way");
    assert_eq!(gb.goals().len(), n - 1);
    assert_eq!(gb.errors().len(), n - 1);
    assert!(gb.path_goal < n - 1 && gb.home_goal() < n - 1);
    run(&mut gb, 2);
}

/// §4.1 end to end on the 2-link arm: a far demo goal is novel, the
/// extrinsic PMF drives practice toward it until nothing is novel, and
/// then it belongs to G_train; a near one is known and changes nothing.
#[test]
fn novel_demo_runs_an_extrinsic_phase_to_completion() {
    use crate::demos::strategy::{DemoVerdict, Mode};
    let mut gb = setup(Signal::Probabilistic, true);
    assert_eq!(
        gb.judge_demo(&[0.1, 0.8], 0.3).unwrap(),
        DemoVerdict::NoStatistics
    );
    run(&mut gb, 60);
    let near = gb.goals()[1].iter().map(|v| v + 0.01).collect::<Vec<_>>();
    let e = dist(&fk(&gb.estimate(&near).unwrap()), &near);
    assert!(matches!(
        gb.judge_demo(&near, e).unwrap(),
        DemoVerdict::Known { .. }
    ));
    assert_eq!(gb.goals().len(), 5);
    let far = [-0.2, 0.85];
    let e = dist(&fk(&gb.estimate(&far).unwrap()), &far);
    let v = gb.judge_demo(&far, e).unwrap();
    assert!(
        matches!(v, DemoVerdict::Novel { goal: 5, .. }),
        "{v:?} (error {e})"
    );
    assert!(matches!(gb.strategy().mode(), Mode::Extrinsic(_)));
    assert!(!gb.strategy().is_train(5));
    let mut epochs = 0;
    while *gb.strategy().mode() != Mode::Intrinsic {
        run(&mut gb, 1);
        epochs += 1;
        assert!(epochs < 300, "extrinsic phase did not end");
    }
    assert!(gb.strategy().is_train(5));
    let e = dist(&fk(&gb.estimate(&far).unwrap()), &far);
    assert!(e < 0.01, "far goal error after the phase: {e} m");
    assert!(gb
        .take_events()
        .iter()
        .any(|e| e.to_string().contains("extrinsic phase done")
            || e.to_string().contains("recovered")));
}

#[test]
fn rejects_bad_setup() {
    let p = LearningParams {
        window: 3,
        eta: -1.0,
        ..Default::default()
    };
    match GoalBabbling::new(p, vec![[-1.0, 1.0]], &[0.0], &[0.0, 0.0], vec![], 1) {
        Err(BabbleError::Params(v)) => assert_eq!(v.len(), 2, "{v:?}"),
        other => panic!("{other:?}"),
    }
    let p = LearningParams::default();
    assert!(GoalBabbling::new(p.clone(), vec![], &[0.0], &[0.0, 0.0], vec![], 1).is_err());
    assert!(GoalBabbling::new(
        p,
        vec![[-1.0, 1.0]],
        &[0.0],
        &[0.0, 0.0],
        vec![vec![1.0]],
        1
    )
    .is_err());
}

#[test]
fn clamp_handles_nan() {
    let mut q = [5.0, f64::NAN, -9.0];
    clamp_to_limits(&mut q, &[[-1.0, 1.0], [0.0, 2.0], [-3.0, 3.0]]);
    assert_eq!(q, [1.0, 1.0, -3.0]);
}

/// An episode stopped at `max_epochs` leaves the learner with the map of
/// its best validated epoch, not the last one.
#[test]
fn an_abandoned_episode_returns_to_its_best_map() {
    use crate::demos::strategy::{DemoVerdict, ExtrinsicParams, Mode};
    let mut gb = setup(Signal::Probabilistic, true);
    run(&mut gb, 60);
    gb.set_extrinsic(ExtrinsicParams {
        max_epochs: 6,
        ..Default::default()
    })
    .unwrap();
    // 1.2 m from the base: beyond the arm's 1 m reach, novel for good.
    let far = [0.0, 1.2];
    let e = dist(&fk(&gb.estimate(&far).unwrap()), &far);
    assert!(matches!(
        gb.judge_demo(&far, e).unwrap(),
        DemoVerdict::Novel { .. }
    ));
    let mut best = None;
    for k in 0..6 {
        loop {
            let q = gb.next_command().to_vec();
            if gb.observe(&fk(&q)).unwrap().epoch_done {
                break;
            }
        }
        let mut errs: Vec<f64> = gb
            .goals()
            .iter()
            .map(|g| dist(&fk(&gb.estimate(g).unwrap()), g))
            .collect();
        // The third epoch's validation is reported as the best one.
        let scale = if k == 2 { 0.5 } else { 2.0 };
        errs.iter_mut().for_each(|v| *v *= scale);
        if k == 2 {
            best = Some(gb.llm.clone());
        }
        let before = gb.llm.clone();
        gb.end_epoch(&errs).unwrap();
        if k < 5 {
            assert!(
                !matches!(gb.strategy().mode(), Mode::Intrinsic),
                "epoch {k}"
            );
        } else {
            assert_ne!(before, gb.llm, "the last epoch's map is dropped");
        }
    }
    assert_eq!(*gb.strategy().mode(), Mode::Intrinsic);
    assert_eq!(Some(&gb.llm), best.as_ref(), "back to the best epoch's map");
    assert!(gb.take_events().iter().any(|e| e
        .to_string()
        .contains("returning to the episode's best map")));
}
