//! Learning from observed demonstrations (Table 4.4.1): an intrinsic phase
//! until the scenario's `[[demos]]` epoch, a noise-free try of every demo
//! goal, then the extrinsic phase for as long as the strategy stays in it.
//! The ablation forks the same run (same state, same seeds) at the demo
//! epoch with the extrinsic scheme off: novel demo goals join G_train and
//! intrinsic learning continues.

use crate::experiment::errors_on;
use babble::demos::strategy::{check_demo, DemoVerdict, ExtrinsicParams, Mode, StrategyEvent};
use babble::support::rng::Rng;
use babble::support::stats::{self, distance as dist};
use babble::{GoalBabbling, Signal};
use babble_robots::scenario::Scenario;

/// Per demo goal, one run.
#[derive(Debug, Clone, Default)]
pub struct DemoOutcome {
    pub rejected: Option<String>,
    pub first_error_m: f64,
    pub novel: bool,
    pub nd: f64,
    pub nnd: f64,
    pub final_error_m: f64,
}

#[derive(Debug, Clone, Default)]
pub struct Metrics {
    /// Validation RMSE over all goals of G (metres, true errors).
    pub val_rmse: f64,
    /// Validation RMSE over the scenario's G_train only.
    pub val_train_rmse: f64,
    pub test_rmse: f64,
    pub goals: usize,
}

#[derive(Debug, Clone, Default)]
pub struct Branch {
    pub end: Metrics,
    /// Epochs after the demo epoch until the branch ended.
    pub epochs: u64,
    /// Samples after the demo epoch until every demo goal's error was at
    /// most E_thr (`None`: not reached).
    pub samples_to_threshold: Option<u64>,
    pub demo_final_errors: Vec<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct DemoRun {
    pub intrinsic: Metrics,
    pub e_thr_m: f64,
    pub demos: Vec<DemoOutcome>,
    pub entered_extrinsic: bool,
    pub switch_backs: u32,
    pub abandoned: bool,
    /// Epochs of the episode spent in the extrinsic mode proper, and in
    /// recovery (intrinsic on all of G after a switch-back).
    pub extrinsic_mode_epochs: u64,
    pub recovering_epochs: u64,
    pub extrinsic: Branch,
    pub ablation: Branch,
    /// Every strategy event of the extrinsic branch, as text.
    pub events: Vec<String>,
}

fn metrics(sc: &Scenario, gb: &GoalBabbling) -> Metrics {
    let (val, _) = errors_on(sc, gb, gb.goals(), None);
    let n_train = sc.train.len();
    let (test, _) = errors_on(sc, gb, &sc.test, None);
    Metrics {
        val_rmse: stats::rmse(&val),
        val_train_rmse: stats::rmse(&val[..n_train.min(val.len())]),
        test_rmse: if test.is_empty() {
            f64::NAN
        } else {
            stats::rmse(&test)
        },
        goals: gb.goals().len(),
    }
}

fn true_error(sc: &Scenario, gb: &GoalBabbling, goal: &[f64]) -> f64 {
    let q = gb.estimate(goal).expect("demo goals are checked");
    let mut x = vec![0.0; sc.robot.dim()];
    sc.robot.fk(&q, &mut x);
    dist(&x, goal)
}

/// One epoch of L samples, then validation (observed errors to the learner).
fn epoch(sc: &Scenario, gb: &mut GoalBabbling, obs_rng: &mut Rng) {
    let noisy = sc.noise_m > 0.0;
    let mut x = vec![0.0; sc.robot.dim()];
    loop {
        let q = gb.next_command();
        sc.robot.fk(q, &mut x);
        if noisy {
            for v in x.iter_mut() {
                *v += sc.noise_m * obs_rng.normal();
            }
        }
        if gb.observe(&x).expect("observations are finite").epoch_done {
            break;
        }
    }
    let (_, val_obs) = errors_on(sc, gb, gb.goals(), noisy.then_some(&mut *obs_rng));
    gb.end_epoch(&val_obs).expect("one error per goal");
}

/// The noise-free try of every demo due at this epoch (§4.2).
fn try_demos(
    sc: &Scenario,
    gb: &mut GoalBabbling,
    obs_rng: &mut Rng,
    due: &[usize],
    out: Option<&mut Vec<DemoOutcome>>,
) {
    let mut out = out;
    // (demo, observed error, E_thr) of the novel ones, for NND over the batch.
    let mut novel = Vec::new();
    for &d in due {
        let goal = &sc.demos[d].0;
        if let Err(reason) = check_demo(goal, sc.robot.dim(), Some(&sc.workspace)) {
            if let Some(o) = out.as_deref_mut() {
                o[d].rejected = Some(reason);
            }
            continue;
        }
        let q = gb.estimate(goal).expect("checked");
        let mut x = vec![0.0; sc.robot.dim()];
        sc.robot.fk(&q, &mut x);
        let truth = dist(&x, goal);
        if sc.noise_m > 0.0 {
            for v in x.iter_mut() {
                *v += sc.noise_m * obs_rng.normal();
            }
        }
        let verdict = gb
            .judge_demo(goal, dist(&x, goal))
            .expect("checked demo goal");
        if let Some(o) = out.as_deref_mut() {
            o[d].first_error_m = truth;
            match verdict {
                DemoVerdict::Novel {
                    nd, nnd, e_thr_m, ..
                } => {
                    o[d].novel = true;
                    o[d].nd = nd;
                    o[d].nnd = nnd;
                    novel.push((d, dist(&x, goal), e_thr_m));
                }
                DemoVerdict::Known { nd, .. } => o[d].nd = nd,
                DemoVerdict::NoStatistics => {}
            }
        }
    }
    // A demo's verdict carries NND against E_max at its own try; the report
    // takes E_max over all of G after the batch (Eq. 4.8), as the PMF does.
    if let Some(o) = out {
        let e_max = (0..gb.goals().len())
            .filter_map(|g| gb.errors().latest(g))
            .fold(f64::NEG_INFINITY, f64::max);
        for (d, e, thr) in novel {
            o[d].nnd = if e_max > thr {
                ((e - thr) / (e_max - thr)).max(0.0)
            } else {
                0.0
            };
        }
    }
}

fn all_below(sc: &Scenario, gb: &GoalBabbling, e_thr: f64) -> bool {
    sc.demos
        .iter()
        .filter(|(g, _)| check_demo(g, sc.robot.dim(), Some(&sc.workspace)).is_ok())
        .all(|(g, _)| true_error(sc, gb, g) <= e_thr)
}

/// One run of the demo experiment. `tick` is called once per epoch.
pub fn run_demo_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    tick: &(dyn Fn() + Sync),
) -> DemoRun {
    let seed = babble::support::seeds::run(sc.seed, signal, run);
    let mut params = sc.learning.clone();
    params.signal = signal;
    let max_epochs = params.extrinsic.max_epochs;
    let (mut gb, _) = GoalBabbling::new(
        params,
        sc.robot.limits().to_vec(),
        &sc.home,
        &sc.x_home,
        sc.train.clone(),
        seed,
    )
    .expect("scenario was validated");
    let mut obs_rng = babble::support::seeds::observation(seed);
    let first = sc.demos.iter().map(|d| d.1).min().unwrap_or(0);
    let last = sc.demos.iter().map(|d| d.1).max().unwrap_or(0);
    let mut r = DemoRun {
        demos: vec![DemoOutcome::default(); sc.demos.len()],
        ..Default::default()
    };
    let due = |e: u64| -> Vec<usize> {
        (0..sc.demos.len())
            .filter(|&d| sc.demos[d].1 == e)
            .collect()
    };
    // Intrinsic phase.
    while gb.epoch() < first {
        epoch(sc, &mut gb, &mut obs_rng);
        tick();
    }
    r.intrinsic = metrics(sc, &gb);
    r.e_thr_m = gb.strategy().e_thr().unwrap_or(f64::NAN);
    // The ablation forks here: same state, same random streams.
    let mut ab = gb.clone();
    let mut ab_rng = obs_rng.clone();
    ab.set_extrinsic(ExtrinsicParams {
        enabled: false,
        ..gb.params().extrinsic.clone()
    })
    .expect("intrinsic at the fork");
    // Extrinsic branch.
    let start_samples = gb.samples();
    try_demos(sc, &mut gb, &mut obs_rng, &due(first), Some(&mut r.demos));
    let cap = last + max_epochs + 1;
    loop {
        for ev in gb.take_events() {
            match &ev {
                StrategyEvent::ExtrinsicEntered { .. } => r.entered_extrinsic = true,
                StrategyEvent::SwitchedBack { .. } => r.switch_backs += 1,
                StrategyEvent::ExtrinsicAbandoned { .. } => r.abandoned = true,
                _ => {}
            }
            r.events.push(ev.to_string());
        }
        if r.extrinsic.samples_to_threshold.is_none() && all_below(sc, &gb, r.e_thr_m) {
            r.extrinsic.samples_to_threshold = Some(gb.samples() - start_samples);
        }
        let done = gb.epoch() >= last && *gb.strategy().mode() == Mode::Intrinsic;
        if done || gb.epoch() >= cap {
            break;
        }
        match gb.strategy().mode() {
            Mode::Extrinsic(_) => r.extrinsic_mode_epochs += 1,
            Mode::Recovering(_) => r.recovering_epochs += 1,
            Mode::Intrinsic => {}
        }
        epoch(sc, &mut gb, &mut obs_rng);
        tick();
        let due_now = due(gb.epoch());
        if gb.epoch() > first {
            try_demos(sc, &mut gb, &mut obs_rng, &due_now, Some(&mut r.demos));
        }
    }
    r.extrinsic.epochs = gb.epoch() - first;
    r.extrinsic.end = metrics(sc, &gb);
    r.extrinsic.demo_final_errors = sc
        .demos
        .iter()
        .map(|(g, _)| true_error(sc, &gb, g))
        .collect();
    for (o, e) in r.demos.iter_mut().zip(&r.extrinsic.demo_final_errors) {
        o.final_error_m = *e;
    }
    // Ablation branch: until every demo goal is below E_thr, or max_epochs.
    let start_samples = ab.samples();
    try_demos(sc, &mut ab, &mut ab_rng, &due(first), None);
    loop {
        if all_below(sc, &ab, r.e_thr_m) {
            r.ablation.samples_to_threshold = Some(ab.samples() - start_samples);
            break;
        }
        if ab.epoch() >= cap {
            break;
        }
        epoch(sc, &mut ab, &mut ab_rng);
        let due_ab = due(ab.epoch());
        if ab.epoch() > first {
            try_demos(sc, &mut ab, &mut ab_rng, &due_ab, None);
        }
    }
    r.ablation.epochs = ab.epoch() - first;
    r.ablation.end = metrics(sc, &ab);
    r.ablation.demo_final_errors = sc
        .demos
        .iter()
        .map(|(g, _)| true_error(sc, &ab, g))
        .collect();
    r
}

mod report;
pub use report::*;
