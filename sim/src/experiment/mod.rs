//! Offline experiment runner (Tables 3.4.1, 3.4.3, .3.1/.3.2): many runs of
//! interest-driven Goal Babbling against the scenario's robot model, one
//! deterministic seed per (signal, run), all cores.
//!
//! - this module: one run ([`run_one`], [`learn_one`]) and its curves;
//! - `branching`: one run of a scenario with `[discovery]`;
//! - `report`: many runs per signal, their summary and Welch tests.

use crate::arm::{Arm, Budget};
use babble::discovery::branches::{BranchEvent, BranchingGb};
use babble::support::rng::Rng;
use babble::support::stats::distance as dist;
use babble::support::stats::{self, TTest};
use babble::{GoalBabbling, Signal};
use babble_robots::motion::{Ledger, MoveKind, MOVE_KINDS};
use babble_robots::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

mod branching;
mod report;

pub use branching::learn_branching;
pub use report::*;

/// Result of one run.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub val_rmse: f64,
    pub test_rmse: f64,
    /// With `[discovery]`: the final test RMSE of the branches' maps alone,
    /// without the anchors (m); NaN otherwise.
    pub test_rmse_unanchored: f64,
    pub curve_val: Vec<f64>,
    pub curve_test: Vec<f64>,
    /// Movements and robot time (s) at each point of the curves.
    pub curve_movements: Vec<u64>,
    pub curve_robot_time_s: Vec<f64>,
    /// Every movement of the run by kind, and its robot time.
    pub ledger: Ledger,
    /// Training samples, and the epochs begun (the last one cut short
    /// when a budget ran out mid-epoch).
    pub samples: u64,
    pub epochs: usize,
    pub prototypes: usize,
    /// How often each training goal was selected (trials).
    pub selections: Vec<u64>,
    /// Final true error per training goal (metres).
    pub goal_errors: Vec<f64>,
    /// Branch discovery (`[discovery]`): branches opened in the end (1
    /// without discovery), and what it did (without discovery: what the
    /// lost-run guard did, `GoalBabbling::guard`).
    pub branches: usize,
    pub damped: usize,
    pub rollbacks: usize,
    /// Goals whose best error stayed above the reach threshold: (goal
    /// index, best error in metres).
    pub unreached: Vec<(usize, f64)>,
    /// With `[discovery]` and `[oarbf]`: the units of the OARBF every
    /// branch fed; 0 without a net.
    pub net_units: usize,
}

pub(crate) fn errors_on(
    sc: &Scenario,
    gb: &GoalBabbling,
    goals: &[Vec<f64>],
    noise: Option<&mut Rng>,
) -> (Vec<f64>, Vec<f64>) {
    // (true errors for reporting, observed errors for the learner)
    let mut x = vec![0.0; sc.robot.dim()];
    let mut truth = Vec::with_capacity(goals.len());
    let mut observed = Vec::with_capacity(goals.len());
    let mut noise = noise;
    for g in goals {
        let q = gb.estimate(g).expect("goals are validated");
        sc.robot.fk(&q, &mut x);
        truth.push(dist(&x, g));
        if let Some(rng) = noise.as_deref_mut() {
            let obs: Vec<f64> = x.iter().map(|v| v + sc.noise_m * rng.normal()).collect();
            observed.push(dist(&obs, g));
        } else {
            observed.push(dist(&x, g));
        }
    }
    (truth, observed)
}

/// One run until its budget is spent: epochs of L samples, the scenario's
/// validation plan executed after each, the test measured (FK only, not a
/// movement). `tick` is called once per epoch with the validation RMSE
/// (progress).
pub fn run_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    budget: &Budget,
    tick: &(dyn Fn(f64) + Sync),
) -> RunResult {
    if sc.discovery.is_some() {
        learn_branching(sc, signal, run, budget, tick).0
    } else {
        learn_one(sc, signal, run, budget, tick).0
    }
}

/// The curves of a run: one point per epoch end, and one where the budget
/// ran out mid-epoch.
#[derive(Default)]
struct Curves {
    val: Vec<f64>,
    test: Vec<f64>,
    movements: Vec<u64>,
    robot_time_s: Vec<f64>,
}

impl Curves {
    fn push(&mut self, val: f64, test: f64, ledger: &Ledger) {
        self.val.push(val);
        self.test.push(test);
        self.movements.push(ledger.total());
        self.robot_time_s.push(ledger.robot_time_s);
    }
}

/// [`run_one`], also returning the learner (for benchmarks of the learned map).
pub fn learn_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    budget: &Budget,
    tick: &(dyn Fn(f64) + Sync),
) -> (RunResult, GoalBabbling) {
    let seed = babble::support::seeds::run(sc.seed, signal, run);
    let mut params = sc.learning.clone();
    params.signal = signal;
    let (mut gb, _) = GoalBabbling::new(
        params,
        sc.robot.limits().to_vec(),
        &sc.home,
        &sc.x_home,
        sc.train.clone(),
        seed,
    )
    .expect("scenario was validated");
    gb.guard_if_lean();
    let mut arm = Arm::new(sc, seed);
    let mut curves = Curves::default();
    let mut selections = vec![0u64; gb.goals().len()];
    let mut goal_errors = Vec::new();
    let mut plan = Vec::new();
    let mut spent = false;
    let mut epochs = 0;
    'epochs: for e in 0..budget.epochs {
        epochs = e + 1;
        loop {
            let q = gb.next_command().to_vec();
            let kind = if gb.pending_is_evaluation() {
                MoveKind::Check
            } else {
                MoveKind::Training
            };
            let obs = arm.execute(&q, kind);
            let out = gb.observe(obs).expect("observations are finite");
            if let Some((g, _)) = out.goal_error {
                selections[g] += 1;
            }
            if budget.spent(&arm.ledger) {
                spent = true;
                break 'epochs;
            }
            if out.epoch_done {
                break;
            }
        }
        // Validation: the plan's goals executed (observed errors for the
        // learner); every goal measured by FK for the curve.
        gb.validation_plan(&mut plan);
        let measured = budget.measures(e);
        let val_true = if measured {
            errors_on(sc, &gb, gb.goals(), None).0
        } else {
            Vec::new()
        };
        let mut val_obs = vec![f64::NAN; gb.goals().len()];
        let mut q = vec![0.0; sc.home.len()];
        for &i in &plan {
            let g = &gb.goals()[i];
            gb.estimate_into(g, &mut q, &mut Default::default())
                .expect("goals are validated");
            val_obs[i] = dist(arm.execute(&q, MoveKind::Validation), g);
            if budget.spent(&arm.ledger) {
                spent = true;
                break 'epochs;
            }
        }
        if measured {
            let (test_true, _) = errors_on(sc, &gb, &sc.test, None);
            curves.push(stats::rmse(&val_true), stats::rmse(&test_true), &arm.ledger);
            goal_errors = val_true;
        }
        gb.end_epoch(&val_obs).expect("one error per goal");
        tick(curves.val.last().copied().unwrap_or(f64::NAN));
    }
    if spent {
        let (val_true, _) = errors_on(sc, &gb, gb.goals(), None);
        let (test_true, _) = errors_on(sc, &gb, &sc.test, None);
        curves.push(stats::rmse(&val_true), stats::rmse(&test_true), &arm.ledger);
        goal_errors = val_true;
    }
    let r = RunResult {
        val_rmse: curves.val.last().copied().unwrap_or(f64::NAN),
        test_rmse: curves.test.last().copied().unwrap_or(f64::NAN),
        test_rmse_unanchored: f64::NAN,
        curve_val: curves.val,
        curve_test: curves.test,
        curve_movements: curves.movements,
        curve_robot_time_s: curves.robot_time_s,
        ledger: arm.ledger,
        samples: gb.samples(),
        epochs,
        prototypes: gb.llm().len(),
        selections,
        goal_errors,
        branches: 1,
        damped: gb.guard_counts().1 as usize,
        rollbacks: gb.guard_counts().0 as usize,
        unreached: Vec::new(),
        net_units: 0,
    };
    (r, gb)
}
