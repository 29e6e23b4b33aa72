use super::*;

/// Eight training goals on a line 0.1 m apart, errors 1..8 mm: Q1 2.75,
/// Q3 6.25 (type 7), IQR 3.5, E_thr = 11.5 mm.
fn setup(enabled: bool) -> (Strategy, Vec<Vec<f64>>) {
    let positions: Vec<Vec<f64>> = (0..8).map(|i| vec![i as f64 * 0.1, 0.0]).collect();
    let mut s = Strategy::new(
        8,
        ExtrinsicParams {
            enabled,
            baseline_epochs: 2,
            deterioration_tolerance: 0.0,
            max_epochs: 50,
            ..Default::default()
        },
    );
    let errs: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    s.end_epoch(&positions, &errs, 1);
    s.end_epoch(&positions, &errs, 2);
    (s, positions)
}

fn demo(s: &mut Strategy, pos: &mut Vec<Vec<f64>>, g: &[f64], e: f64, epoch: u64) -> DemoVerdict {
    let (v, a) = s.judge_demo(pos, g, e);
    if a == DemoAction::AddGoal {
        pos.push(g.to_vec());
    }
    if let DemoVerdict::Novel { goal, .. } = v {
        s.after_novel_demo(pos, goal, a == DemoAction::AddGoal, e, epoch);
    }
    v
}

/// A novel goal 8 at epoch 2, then G_train at 20 mm at epoch 3: switched
/// back, recovering. Returns the strategy, G and those errors.
fn recovering() -> (Strategy, Vec<Vec<f64>>, Vec<f64>) {
    let (mut s, mut pos) = setup(true);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    let mut bad: Vec<f64> = vec![0.02; 8];
    bad.push(0.1);
    s.end_epoch(&pos, &bad, 3);
    assert!(matches!(s.mode(), Mode::Recovering(_)));
    s.take_events();
    (s, pos, bad)
}

#[test]
fn threshold_is_the_upper_inner_fence() {
    let (s, _) = setup(true);
    assert!((s.e_thr().unwrap() - 11.5e-3).abs() < 1e-15);
}

#[test]
fn no_statistics_before_the_first_epoch() {
    let mut s = Strategy::new(2, ExtrinsicParams::default());
    let (v, a) = s.judge_demo(&[vec![0.0, 0.0], vec![0.1, 0.0]], &[0.5, 0.5], 0.1);
    assert_eq!((v, a), (DemoVerdict::NoStatistics, DemoAction::Nothing));
    assert!(matches!(
        s.take_events()[..],
        [StrategyEvent::DemoNoStatistics { .. }]
    ));
}

#[test]
fn known_demo_exploits_and_stays_intrinsic() {
    let (mut s, mut pos) = setup(true);
    let v = demo(&mut s, &mut pos, &[0.35, 0.0], 5e-3, 2);
    assert!(matches!(
        v,
        DemoVerdict::Known {
            merged_into: None,
            ..
        }
    ));
    assert_eq!(pos.len(), 8, "nothing is learned for a known goal");
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(matches!(
        s.take_events()[..],
        [StrategyEvent::DemoKnown { .. }]
    ));
}

#[test]
fn novel_demo_enters_extrinsic_with_frozen_threshold_and_auxiliary_goals() {
    let (mut s, mut pos) = setup(true);
    // 0.96 m: d_min 0.26, r 0.1 → k = 2·round(2.6) = 6 auxiliary goals.
    let v = demo(&mut s, &mut pos, &[0.96, 0.0], 0.2, 2);
    let DemoVerdict::Novel {
        goal, nnd, merged, ..
    } = v
    else {
        panic!("{v:?}")
    };
    assert_eq!((goal, nnd, merged), (8, 1.0, false));
    let Mode::Extrinsic(ep) = s.mode().clone() else {
        panic!()
    };
    assert!((ep.e_thr_m - 11.5e-3).abs() < 1e-15);
    assert_eq!(
        ep.baseline_rmse_m,
        rmse(&(1..=8).map(|k| k as f64 * 1e-3).collect::<Vec<_>>())
    );
    let pmf = s.pmf().unwrap();
    assert_eq!(pmf.novel, vec![8]);
    assert_eq!(pmf.auxiliary, vec![2, 3, 4, 5, 6, 7]);
    assert_eq!(pmf.trained, (0..8).collect::<Vec<_>>());
    assert!(!s.is_train(8) && s.is_demo(8));
    let ev = s.take_events();
    assert!(matches!(
        ev[0],
        StrategyEvent::DemoNovel { joined: false, .. }
    ));
    assert!(matches!(
        ev[1],
        StrategyEvent::ExtrinsicEntered { epoch: 2, .. }
    ));
    // Better errors on G_train do not move the frozen E_thr.
    let mut errs = vec![1e-4; 8];
    errs.push(0.05);
    s.end_epoch(&pos, &errs, 3);
    assert_eq!(s.e_thr(), Some(ep.e_thr_m));
    assert!(matches!(s.mode(), Mode::Extrinsic(_)));
}

#[test]
fn extrinsic_ends_when_nothing_is_novel_and_new_goals_join() {
    let (mut s, mut pos) = setup(true);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    s.take_events();
    let mut errs: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    errs.push(0.011);
    s.end_epoch(&pos, &errs, 7);
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(s.pmf().is_none() && s.is_train(8));
    assert_eq!(
        s.take_events(),
        vec![StrategyEvent::ExtrinsicCompleted {
            epoch: 7,
            epochs: 5,
            joined: vec![8]
        }]
    );
}

#[test]
fn deterioration_switches_back_and_recovery_resumes_or_ends() {
    let (mut s, mut pos) = setup(true);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    s.take_events();
    let mut bad: Vec<f64> = vec![0.02; 8];
    bad.push(0.1);
    s.end_epoch(&pos, &bad, 3);
    assert!(matches!(
        s.mode(),
        Mode::Recovering(Episode {
            switch_backs: 1,
            ..
        })
    ));
    assert!(s.is_train(8), "new goals join G_train on the switch back");
    assert!(s.pmf().is_none(), "intrinsic selection while recovering");
    assert!(matches!(
        s.take_events()[..],
        [StrategyEvent::SwitchedBack { epoch: 3, .. }]
    ));
    // Still bad: stay.
    s.end_epoch(&pos, &bad, 4);
    assert!(matches!(s.mode(), Mode::Recovering(_)));
    // Recovered on G_train, goal 8 still novel: resume.
    let mut ok: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    ok.push(0.05);
    s.end_epoch(&pos, &ok, 5);
    assert!(matches!(s.mode(), Mode::Extrinsic(_)));
    assert_eq!(s.pmf().unwrap().novel, vec![8]);
    assert!(matches!(
        s.take_events()[..],
        [StrategyEvent::ExtrinsicResumed { epoch: 5, .. }]
    ));
    // Deteriorate again, then recover with nothing novel: episode over.
    s.end_epoch(&pos, &bad, 6);
    *ok.last_mut().unwrap() = 0.001;
    s.end_epoch(&pos, &ok, 7);
    assert_eq!(s.mode(), &Mode::Intrinsic);
    let ev = s.take_events();
    assert!(
        matches!(
            ev[..],
            [
                StrategyEvent::SwitchedBack { .. },
                StrategyEvent::RecoveryCompleted {
                    epoch: 7,
                    epochs: 5
                }
            ]
        ),
        "{ev:?}"
    );
}

#[test]
fn recovery_ends_the_episode_once_nothing_is_novel_even_before_g_train_recovers() {
    let (mut s, pos, _) = recovering();
    // G_train (8 mm) is still above its level (5 mm) but below E_thr
    // (11.5 mm), and goal 8 is no longer novel.
    let mut still: Vec<f64> = vec![0.008; 8];
    still.push(0.001);
    s.end_epoch(&pos, &still, 4);
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(matches!(
        s.take_events()[..],
        [StrategyEvent::RecoveryCompleted {
            epoch: 4,
            epochs: 2
        }]
    ));
}

#[test]
fn episode_cap_gives_up_on_unreachable_goals() {
    let (mut s, mut pos) = setup(true);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    let mut errs: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    errs.push(0.2);
    for e in 3..52 {
        s.end_epoch(&pos, &errs, e);
        assert!(matches!(s.mode(), Mode::Extrinsic(_)), "epoch {e}");
    }
    s.end_epoch(&pos, &errs, 52);
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(s
        .take_events()
        .iter()
        .any(|e| matches!(e, StrategyEvent::ExtrinsicAbandoned { epochs: 50, .. })));
}

#[test]
fn duplicates_merge_and_a_novel_training_goal_has_no_auxiliaries() {
    let (mut s, mut pos) = setup(true);
    let v = demo(&mut s, &mut pos, &[0.3004, 0.0], 0.05, 2);
    assert!(
        matches!(
            v,
            DemoVerdict::Novel {
                goal: 3,
                merged: true,
                ..
            }
        ),
        "{v:?}"
    );
    assert_eq!(pos.len(), 8, "not added twice");
    let pmf = s.pmf().unwrap();
    assert_eq!(pmf.novel, vec![3]);
    assert!(pmf.auxiliary.is_empty());
    let ev = s.take_events();
    assert!(matches!(ev[0], StrategyEvent::DemoMerged { into: 3, .. }));
    // A second novel demo during the phase joins the novel set.
    demo(&mut s, &mut pos, &[-0.2, 0.0], 0.1, 2);
    assert_eq!(s.pmf().unwrap().novel, vec![3, 8]);
    assert_eq!(s.pmf().unwrap().auxiliary, vec![0, 1, 2, 4]);
}

#[test]
fn disabled_scheme_joins_novel_goals_at_once() {
    let (mut s, mut pos) = setup(false);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(s.is_train(8) && s.pmf().is_none());
}

#[test]
fn demo_checks() {
    let ws = [[-1.0, 1.0], [0.0, 1.0]];
    assert!(check_demo(&[0.5, 0.5], 2, Some(&ws)).is_ok());
    assert!(check_demo(&[0.5], 2, None)
        .unwrap_err()
        .contains("1 coordinates"));
    assert!(check_demo(&[f64::NAN, 0.5], 2, None)
        .unwrap_err()
        .contains("non-finite"));
    assert!(check_demo(&[0.5, -0.5], 2, Some(&ws))
        .unwrap_err()
        .contains("outside the workspace"));
}

#[test]
fn a_recovery_that_stops_improving_resumes_the_extrinsic_phase() {
    let (mut s, pos, mut bad) = recovering();
    // baseline_epochs = 2: a plateau needs 4 recovery epochs, the last two
    // no better on average than the two before.
    for (e, v) in [(4, 0.030), (5, 0.025), (6, 0.020), (7, 0.020), (8, 0.020)] {
        bad[..8].fill(v);
        s.end_epoch(&pos, &bad, e);
        assert!(
            matches!(s.mode(), Mode::Recovering(_)),
            "still falling at epoch {e}"
        );
    }
    s.end_epoch(&pos, &bad, 9);
    assert!(
        matches!(s.mode(), Mode::Extrinsic(_)),
        "20, 20 after 20, 20"
    );
    let ev = s.take_events();
    assert!(
        matches!(
            ev[..],
            [StrategyEvent::ExtrinsicResumed {
                epoch: 9,
                plateau: true,
                ..
            }]
        ),
        "{ev:?}"
    );
    assert!(ev[0].to_string().contains("stopped improving"));
    // The level did not move: the next extrinsic epoch at 20 mm switches
    // back again.
    s.end_epoch(&pos, &bad, 10);
    assert!(matches!(
        s.mode(),
        Mode::Recovering(Episode {
            switch_backs: 2,
            ..
        })
    ));
}

#[test]
fn the_episode_best_is_fewest_novel_then_lowest_rmse() {
    let (mut s, mut pos) = setup(true);
    let ok: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    assert!(!s.is_best_of_episode(&ok, 2), "no episode, no best");
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    let with = |last: f64, scale: f64| -> Vec<f64> {
        let mut e: Vec<f64> = ok.iter().map(|v| v * scale).collect();
        e.push(last);
        e
    };
    // E_thr is 11.5 mm: the new goal at 100 mm is novel.
    assert!(
        s.is_best_of_episode(&with(0.1, 1.0), 3),
        "the first is the best"
    );
    assert!(
        !s.is_best_of_episode(&with(0.1, 1.1), 4),
        "as many novel, higher RMSE"
    );
    assert!(
        s.is_best_of_episode(&with(0.1, 0.9), 5),
        "as many novel, lower RMSE"
    );
    // Nothing novel beats any RMSE with a goal novel.
    assert!(s.is_best_of_episode(&with(0.011, 1.4), 6));
    assert!(!s.is_best_of_episode(&with(0.1, 0.1), 7));
}

#[test]
fn an_abandoned_episode_names_its_best_map() {
    let (mut s, mut pos) = setup(true);
    demo(&mut s, &mut pos, &[0.95, 0.0], 0.2, 2);
    let mut errs: Vec<f64> = (1..=8).map(|k| k as f64 * 1e-3).collect();
    errs.push(0.2);
    for e in 3..=52 {
        errs[8] = if e == 10 { 0.05 } else { 0.2 };
        s.is_best_of_episode(&errs, e - 1);
        s.end_epoch(&pos, &errs, e);
    }
    assert_eq!(s.mode(), &Mode::Intrinsic);
    assert!(s.take_abandoned());
    assert!(!s.take_abandoned(), "taken once");
    let ev = s.take_events();
    let abandoned = ev
        .iter()
        .find(|e| matches!(e, StrategyEvent::ExtrinsicAbandoned { .. }))
        .expect("abandoned");
    assert!(
        matches!(
            abandoned,
            StrategyEvent::ExtrinsicAbandoned {
                best: Some((9, 1, _)),
                ..
            }
        ),
        "{abandoned:?}"
    );
    assert!(abandoned.to_string().contains("best map (epoch 9"));
}

/// Every event's brief line fits the status field at its worst: epochs at
/// u64::MAX, the last goal index, positions and errors of any size, lists
/// of every goal.
#[test]
fn every_brief_event_fits_its_status_field() {
    use crate::goal_babbling::learner::MAX_GOALS;
    use crate::support::brief::BRIEF_LEN;
    let g = MAX_GOALS - 1;
    let e = u64::MAX;
    let all: Vec<usize> = (0..MAX_GOALS).rev().collect();
    let mut events = Vec::new();
    for goal in [vec![-1e300; 3], vec![f64::NAN; 3], vec![-999.9999; 3]] {
        for m in [f64::MAX, f64::NAN, -999.0, 1e-300] {
            events.extend([
                StrategyEvent::DemoKnown {
                    goal: goal.clone(),
                    error_m: m,
                    e_thr_m: m,
                },
                StrategyEvent::DemoNovel {
                    goal: goal.clone(),
                    index: g,
                    error_m: m,
                    e_thr_m: m,
                    nd: m,
                    nnd: m,
                    joined: true,
                },
                StrategyEvent::DemoMerged {
                    goal: goal.clone(),
                    into: g,
                },
                StrategyEvent::DemoNoStatistics { goal: goal.clone() },
            ]);
        }
    }
    for m in [f64::MAX, -999.0] {
        events.extend([
            StrategyEvent::ExtrinsicEntered {
                epoch: e,
                e_thr_m: m,
                novel: all.clone(),
                auxiliary: all.clone(),
            },
            StrategyEvent::ExtrinsicCompleted {
                epoch: e,
                epochs: e,
                joined: all.clone(),
            },
            StrategyEvent::ExtrinsicAbandoned {
                epoch: e,
                epochs: e,
                still_novel: all.clone(),
                best: Some((e, g, m)),
            },
            StrategyEvent::SwitchedBack {
                epoch: e,
                train_rmse_m: m,
                baseline_rmse_m: m,
                joined: all.clone(),
            },
            StrategyEvent::ExtrinsicResumed {
                epoch: e,
                novel: all.clone(),
                auxiliary: all.clone(),
                train_rmse_m: m,
                plateau: true,
            },
            StrategyEvent::RecoveryCompleted {
                epoch: e,
                epochs: e,
            },
        ]);
    }
    for ev in events {
        let b = ev.brief();
        assert!(b.len() <= BRIEF_LEN, "{} bytes > {BRIEF_LEN}: {b}", b.len());
    }
}
