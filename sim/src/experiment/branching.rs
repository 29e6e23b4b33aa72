//! One run of a scenario with `[discovery]`: the learner opens its own
//! solution branches.

use super::*;

/// [`run_one`] for a scenario with `[discovery]`: the learner opens its own
/// branches; validation and test use the branch that IK answers from.
pub fn learn_branching(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    budget: &Budget,
    tick: &(dyn Fn(f64) + Sync),
) -> (RunResult, BranchingGb) {
    let seed = babble::support::seeds::run(sc.seed, signal, run);
    let mut params = sc.learning.clone();
    params.signal = signal;
    let mut bg = BranchingGb::new(
        params,
        sc.discovery.clone().expect("a [discovery] scenario"),
        sc.robot.limits().to_vec(),
        &sc.home,
        &sc.x_home,
        sc.train.clone(),
        seed,
    )
    .expect("scenario was validated");
    if let Some(o) = &sc.oarbf {
        bg.attach_net(&sc.workspace, o.beta_x, o.beta_q)
            .expect("scenario was validated");
    }
    let mut arm = Arm::new(sc, seed);
    let n = sc.robot.dim();
    let mut x = vec![0.0; n];
    let mut q = vec![0.0; sc.home.len()];
    let mut scratch = babble::goal_babbling::llm::Scratch::default();
    let mut curves = Curves::default();
    let mut selections = vec![0u64; bg.goals().len()];
    let (mut damped, mut rollbacks) = (0, 0);
    let mut plan = Vec::new();
    let mut val_obs = Vec::new();
    let err_of = |bg: &BranchingGb, g: &[f64], x: &mut [f64], q: &mut [f64], s: &mut _| {
        bg.estimate_into(g, q, s).expect("goals are validated");
        sc.robot.fk(q, x);
        dist(x, g)
    };
    let test_of = |bg: &BranchingGb, x: &mut [f64], q: &mut [f64], s: &mut _| {
        let fc = bg.forward_check();
        let test: Vec<f64> = sc
            .test
            .iter()
            .map(|g| {
                bg.answer_into(&fc, g, q, s).expect("goals are validated");
                sc.robot.fk(q, x);
                dist(x, g)
            })
            .collect();
        stats::rmse(&test)
    };
    let mut spent = false;
    let mut epochs = 0;
    'epochs: for e in 0..budget.epochs {
        epochs = e + 1;
        loop {
            let c = bg.next_command().to_vec();
            let kind = if bg.branch(bg.active()).pending_is_evaluation() {
                MoveKind::Check
            } else {
                MoveKind::Training
            };
            let obs = arm.execute(&c, kind);
            let out = bg.observe(obs).expect("observations are finite");
            if let Some((g, _)) = out.goal_error {
                if g < selections.len() {
                    selections[g] += 1;
                }
            }
            if budget.spent(&arm.ledger) {
                spent = true;
                break 'epochs;
            }
            if out.epoch_done {
                break;
            }
        }
        // The active branch is validated on the goals of its plan
        // (observed errors; NaN: not validated at this end).
        bg.validation_plan(&mut plan);
        val_obs.clear();
        val_obs.resize(bg.validation_goals().len(), f64::NAN);
        for &i in &plan {
            let g = &bg.validation_goals()[i];
            bg.branch(bg.active())
                .estimate_into(g, &mut q, &mut scratch)
                .expect("goals are validated");
            let obs = arm.execute(&q, MoveKind::Validation);
            val_obs[i] = dist(obs, g);
            bg.observed(&q, obs);
            if budget.spent(&arm.ledger) {
                spent = true;
                break 'epochs;
            }
        }
        bg.end_epoch(&val_obs).expect("one error per goal");
        for e in bg.take_events() {
            match e {
                BranchEvent::Damped { .. } => damped += 1,
                BranchEvent::RolledBack { .. } => rollbacks += 1,
                BranchEvent::Opened { .. } => {}
            }
        }
        if budget.measures(e) {
            let val: Vec<f64> = sc
                .train
                .iter()
                .map(|g| err_of(&bg, g, &mut x, &mut q, &mut scratch))
                .collect();
            // Test: the default answer (checked against the observed samples).
            let test = test_of(&bg, &mut x, &mut q, &mut scratch);
            curves.push(stats::rmse(&val), test, &arm.ledger);
        }
        tick(curves.val.last().copied().unwrap_or(f64::NAN));
    }
    if spent {
        let val: Vec<f64> = sc
            .train
            .iter()
            .map(|g| err_of(&bg, g, &mut x, &mut q, &mut scratch))
            .collect();
        let test = test_of(&bg, &mut x, &mut q, &mut scratch);
        curves.push(stats::rmse(&val), test, &arm.ledger);
    }
    // The same answers without the anchors: what the maps alone reach.
    let chooser = bg.chooser();
    let test_plain: Vec<f64> = sc
        .test
        .iter()
        .map(|g| {
            bg.branch(chooser.branch_for(g, None))
                .estimate_into(g, &mut q, &mut scratch)
                .expect("goals are validated");
            sc.robot.fk(&q, &mut x);
            dist(&x, g)
        })
        .collect();
    let goal_errors: Vec<f64> = sc
        .train
        .iter()
        .map(|g| err_of(&bg, g, &mut x, &mut q, &mut scratch))
        .collect();
    let unreached = bg
        .reach_report()
        .into_iter()
        .filter(|r| !r.reached)
        .map(|r| (r.goal, r.best_error_m))
        .collect();
    let r = RunResult {
        val_rmse: curves.val.last().copied().unwrap_or(f64::NAN),
        test_rmse: curves.test.last().copied().unwrap_or(f64::NAN),
        test_rmse_unanchored: stats::rmse(&test_plain),
        curve_val: curves.val,
        curve_test: curves.test,
        curve_movements: curves.movements,
        curve_robot_time_s: curves.robot_time_s,
        ledger: arm.ledger,
        samples: bg.samples(),
        epochs,
        prototypes: (0..bg.branch_count())
            .map(|b| bg.branch(b).llm().len())
            .sum(),
        selections,
        goal_errors,
        branches: bg.branch_count(),
        damped,
        rollbacks,
        unreached,
        net_units: bg.net().map_or(0, |n| n.units()),
    };
    (r, bg)
}
