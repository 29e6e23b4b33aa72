//! Offline experiment runner (Tables 3.4.1, 3.4.3, .3.1/.3.2): many runs of
//! interest-driven Goal Babbling against the scenario's robot model, one
//! deterministic seed per (signal, run), all cores.

use babble::discovery::branches::{BranchEvent, BranchingGb};
use babble::support::rng::Rng;
use babble::support::stats::distance as dist;
use babble::support::stats::{self, TTest};
use babble::{GoalBabbling, Signal};
use babble_robots::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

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
    pub prototypes: usize,
    /// How often each training goal was selected (trials).
    pub selections: Vec<u64>,
    /// Final true error per training goal (metres).
    pub goal_errors: Vec<f64>,
    /// Branch discovery (`[discovery]`): branches opened in the end (1
    /// without discovery), and what it did.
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

/// What the runner's robot observes at posture `q` (rad): its FK (m), plus
/// the scenario's observation noise when `noise` is given.
fn sense(sc: &Scenario, q: &[f64], x: &mut [f64], noise: Option<&mut Rng>) {
    sc.robot.fk(q, x);
    if let Some(rng) = noise {
        for v in x.iter_mut() {
            *v += sc.noise_m * rng.normal();
        }
    }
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

/// One run: `epochs` epochs of L samples, validation and test after each.
/// `tick` is called once per epoch with the validation RMSE (progress).
pub fn run_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    epochs: usize,
    tick: &(dyn Fn(f64) + Sync),
) -> RunResult {
    if sc.discovery.is_some() {
        learn_branching(sc, signal, run, epochs, tick).0
    } else {
        learn_one(sc, signal, run, epochs, tick).0
    }
}

/// [`run_one`] for a scenario with `[discovery]`: the learner opens its own
/// branches; validation and test use the branch that IK answers from.
pub fn learn_branching(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    epochs: usize,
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
    let mut obs_rng = babble::support::seeds::observation(seed);
    let noisy = sc.noise_m > 0.0;
    let n = sc.robot.dim();
    let mut x = vec![0.0; n];
    let mut q = vec![0.0; sc.home.len()];
    let mut scratch = babble::goal_babbling::llm::Scratch::default();
    let mut curve_val = Vec::with_capacity(epochs);
    let mut curve_test = Vec::with_capacity(epochs);
    let mut selections = vec![0u64; bg.goals().len()];
    let (mut damped, mut rollbacks) = (0, 0);
    let err_of = |bg: &BranchingGb, g: &[f64], x: &mut [f64], q: &mut [f64], s: &mut _| {
        bg.estimate_into(g, q, s).expect("goals are validated");
        sc.robot.fk(q, x);
        dist(x, g)
    };
    for _ in 0..epochs {
        loop {
            let c = bg.next_command();
            sense(sc, c, &mut x, noisy.then_some(&mut obs_rng));
            let out = bg.observe(&x).expect("observations are finite");
            if let Some((g, _)) = out.goal_error {
                if g < selections.len() {
                    selections[g] += 1;
                }
            }
            if out.epoch_done {
                break;
            }
        }
        // The active branch is validated on its goals (observed errors).
        let val_obs: Vec<f64> = bg
            .validation_goals()
            .iter()
            .map(|g| {
                bg.branch(bg.active())
                    .estimate_into(g, &mut q, &mut scratch)
                    .expect("goals are validated");
                sense(sc, &q, &mut x, noisy.then_some(&mut obs_rng));
                dist(&x, g)
            })
            .collect();
        bg.end_epoch(&val_obs).expect("one error per goal");
        for e in bg.take_events() {
            match e {
                BranchEvent::Damped { .. } => damped += 1,
                BranchEvent::RolledBack { .. } => rollbacks += 1,
                BranchEvent::Opened { .. } => {}
            }
        }
        let val: Vec<f64> = sc
            .train
            .iter()
            .map(|g| err_of(&bg, g, &mut x, &mut q, &mut scratch))
            .collect();
        // Test: the default answer (checked against the observed samples).
        let fc = bg.forward_check();
        let test: Vec<f64> = sc
            .test
            .iter()
            .map(|g| {
                bg.answer_into(&fc, g, &mut q, &mut scratch)
                    .expect("goals are validated");
                sc.robot.fk(&q, &mut x);
                dist(&x, g)
            })
            .collect();
        curve_val.push(stats::rmse(&val));
        curve_test.push(stats::rmse(&test));
        tick(*curve_val.last().unwrap());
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
        val_rmse: curve_val.last().copied().unwrap_or(f64::NAN),
        test_rmse: curve_test.last().copied().unwrap_or(f64::NAN),
        test_rmse_unanchored: stats::rmse(&test_plain),
        curve_val,
        curve_test,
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

/// [`run_one`], also returning the learner (for benchmarks of the learned map).
pub fn learn_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    epochs: usize,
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
    let mut obs_rng = babble::support::seeds::observation(seed);
    let noisy = sc.noise_m > 0.0;
    let mut x = vec![0.0; sc.robot.dim()];
    let mut curve_val = Vec::with_capacity(epochs);
    let mut curve_test = Vec::with_capacity(epochs);
    let mut selections = vec![0u64; gb.goals().len()];
    let mut goal_errors = Vec::new();
    for _ in 0..epochs {
        loop {
            let q = gb.next_command();
            sense(sc, q, &mut x, noisy.then_some(&mut obs_rng));
            let out = gb.observe(&x).expect("observations are finite");
            if let Some((g, _)) = out.goal_error {
                selections[g] += 1;
            }
            if out.epoch_done {
                break;
            }
        }
        let (val_true, val_obs) = errors_on(sc, &gb, gb.goals(), noisy.then_some(&mut obs_rng));
        let (test_true, _) = errors_on(sc, &gb, &sc.test, None);
        curve_val.push(stats::rmse(&val_true));
        curve_test.push(stats::rmse(&test_true));
        gb.end_epoch(&val_obs).expect("one error per goal");
        goal_errors = val_true;
        tick(*curve_val.last().unwrap());
    }
    let r = RunResult {
        val_rmse: curve_val.last().copied().unwrap_or(f64::NAN),
        test_rmse: curve_test.last().copied().unwrap_or(f64::NAN),
        test_rmse_unanchored: f64::NAN,
        curve_val,
        curve_test,
        prototypes: gb.llm().len(),
        selections,
        goal_errors,
        branches: 1,
        damped: 0,
        rollbacks: 0,
        unreached: Vec::new(),
        net_units: 0,
    };
    (r, gb)
}

#[derive(Debug, Clone, Serialize)]
pub struct SignalSummary {
    pub val_rmse_mean_m: f64,
    pub val_rmse_std_m: f64,
    pub test_rmse_mean_m: f64,
    pub test_rmse_std_m: f64,
    pub prototypes_mean: f64,
    /// Final validation RMSE of every run, in run order.
    pub runs_val_rmse_m: Vec<f64>,
    /// Final test RMSE of every run, in run order.
    pub runs_test_rmse_m: Vec<f64>,
    /// With `[discovery]`: the same without the anchors (the maps alone).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub runs_test_rmse_unanchored_m: Vec<f64>,
    /// Test RMSE after every epoch of every run (m), in run order.
    pub runs_curve_test_rmse_m: Vec<Vec<f64>>,
    /// Branches of every run (1 without `[discovery]`), damped goals and
    /// returns to a snapshot.
    pub runs_branches: Vec<usize>,
    pub runs_damped: Vec<usize>,
    pub runs_rollbacks: Vec<usize>,
    /// Per run: the goals never reached below the reach threshold, as
    /// (goal index, best error in metres).
    pub runs_unreached: Vec<Vec<(usize, f64)>>,
    /// With `[discovery]` and `[oarbf]`: the units of the net the branches
    /// fed, per run.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub runs_net_units: Vec<usize>,
    /// Per-epoch mean over runs.
    pub curve_val_rmse_m: Vec<f64>,
    pub curve_test_rmse_m: Vec<f64>,
    /// Mean number of trials per training goal over runs (goal order).
    pub selections_mean: Vec<f64>,
    /// Mean final error per training goal over runs (metres, goal order).
    pub goal_errors_mean_m: Vec<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TTestRow {
    pub a: String,
    pub b: String,
    pub t: f64,
    pub df: f64,
    pub p: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub scenario: String,
    pub runs: usize,
    pub epochs: usize,
    pub samples_per_epoch: usize,
    pub train_goals: usize,
    pub test_goals: usize,
    pub signals: BTreeMap<String, SignalSummary>,
    /// Signal order as requested (the JSON map is sorted by name).
    pub signal_order: Vec<String>,
    pub ttests: Vec<TTestRow>,
    pub samples: u64,
    pub wall_s: f64,
    pub samples_per_second: f64,
    pub threads: usize,
    /// The scenario has `[discovery]`.
    pub discovery: bool,
}

fn mean_curve(runs: &[RunResult], f: impl Fn(&RunResult) -> &Vec<f64>) -> Vec<f64> {
    let len = runs.first().map_or(0, |r| f(r).len());
    (0..len)
        .map(|e| stats::mean(&runs.iter().map(|r| f(r)[e]).collect::<Vec<_>>()))
        .collect()
}

pub fn run_experiment(
    sc: &Scenario,
    signals: &[Signal],
    runs: usize,
    epochs: usize,
    progress: bool,
) -> Report {
    let start = Instant::now();
    let jobs: Vec<(Signal, usize)> = signals
        .iter()
        .flat_map(|&s| (0..runs).map(move |r| (s, r)))
        .collect();
    let bar = if progress {
        ProgressBar::new((jobs.len() * epochs) as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} run-epochs, eta {eta}  {msg}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    // Latest validation RMSE of every job, for the progress line.
    let latest = std::sync::Mutex::new(vec![f64::NAN; jobs.len()]);
    let results: Vec<RunResult> = jobs
        .par_iter()
        .enumerate()
        .map(|(j, &(s, r))| {
            let tick = |rmse: f64| {
                bar.inc(1);
                let mut l = latest.lock().unwrap();
                l[j] = rmse;
                let live: Vec<f64> = l.iter().copied().filter(|v| !v.is_nan()).collect();
                bar.set_message(format!(
                    "val RMSE, mean of the latest epochs: {:.2} mm",
                    stats::mean(&live) * 1e3
                ));
            };
            run_one(sc, s, r, epochs, &tick)
        })
        .collect();
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let mut summaries = BTreeMap::new();
    let mut per_signal: Vec<(Signal, Vec<f64>)> = Vec::new();
    for (k, &s) in signals.iter().enumerate() {
        let rs = &results[k * runs..(k + 1) * runs];
        let val: Vec<f64> = rs.iter().map(|r| r.val_rmse).collect();
        let test: Vec<f64> = rs.iter().map(|r| r.test_rmse).collect();
        let goals = rs.first().map_or(0, |r| r.selections.len());
        summaries.insert(
            s.name().to_string(),
            SignalSummary {
                val_rmse_mean_m: stats::mean(&val),
                val_rmse_std_m: stats::std(&val),
                test_rmse_mean_m: stats::mean(&test),
                test_rmse_std_m: stats::std(&test),
                prototypes_mean: stats::mean(
                    &rs.iter().map(|r| r.prototypes as f64).collect::<Vec<_>>(),
                ),
                runs_val_rmse_m: val.clone(),
                runs_test_rmse_m: test.clone(),
                runs_test_rmse_unanchored_m: rs
                    .iter()
                    .map(|r| r.test_rmse_unanchored)
                    .filter(|v| !v.is_nan())
                    .collect(),
                runs_curve_test_rmse_m: rs.iter().map(|r| r.curve_test.clone()).collect(),
                runs_branches: rs.iter().map(|r| r.branches).collect(),
                runs_damped: rs.iter().map(|r| r.damped).collect(),
                runs_rollbacks: rs.iter().map(|r| r.rollbacks).collect(),
                runs_unreached: rs.iter().map(|r| r.unreached.clone()).collect(),
                runs_net_units: rs.iter().map(|r| r.net_units).filter(|&u| u > 0).collect(),
                curve_val_rmse_m: mean_curve(rs, |r| &r.curve_val),
                curve_test_rmse_m: mean_curve(rs, |r| &r.curve_test),
                goal_errors_mean_m: (0..goals)
                    .map(|g| stats::mean(&rs.iter().map(|r| r.goal_errors[g]).collect::<Vec<_>>()))
                    .collect(),
                selections_mean: (0..goals)
                    .map(|g| {
                        stats::mean(
                            &rs.iter()
                                .map(|r| r.selections[g] as f64)
                                .collect::<Vec<_>>(),
                        )
                    })
                    .collect(),
            },
        );
        per_signal.push((s, val));
    }
    let mut ttests = Vec::new();
    if let Some((first, a)) = per_signal.first() {
        for (s, b) in per_signal.iter().skip(1) {
            if let Some(TTest { t, df, p }) = stats::welch(a, b) {
                ttests.push(TTestRow {
                    a: first.name().into(),
                    b: s.name().into(),
                    t,
                    df,
                    p,
                });
            }
        }
    }
    let samples = (jobs.len() * epochs * sc.learning.samples_per_epoch) as u64;
    Report {
        scenario: sc.name.clone(),
        runs,
        epochs,
        samples_per_epoch: sc.learning.samples_per_epoch,
        train_goals: sc.train.len(),
        test_goals: sc.test.len(),
        signals: summaries,
        signal_order: signals.iter().map(|s| s.name().to_string()).collect(),
        ttests,
        samples,
        wall_s: wall,
        samples_per_second: samples as f64 / wall,
        threads: rayon::current_num_threads(),
        discovery: sc.discovery.is_some(),
    }
}

/// The human-readable table (like Table 3.4.1) and the t-tests.
pub fn format_report(r: &Report) -> String {
    let mut s = format!(
        "scenario {}: {} runs x {} epochs x {} samples, {} training / {} test goals\n\n",
        r.scenario, r.runs, r.epochs, r.samples_per_epoch, r.train_goals, r.test_goals
    );
    s += &format!(
        "{:<22} {:>14} {:>14} {:>14} {:>11}\n",
        "goal selection", "val RMSE [mm]", "test RMSE [mm]", "val std [mm]", "prototypes"
    );
    for name in &r.signal_order {
        let x = &r.signals[name];
        s += &format!(
            "{:<22} {:>14.2} {:>14.2} {:>14.2} {:>11.1}\n",
            name,
            x.val_rmse_mean_m * 1e3,
            x.test_rmse_mean_m * 1e3,
            x.val_rmse_std_m * 1e3,
            x.prototypes_mean
        );
    }
    if r.discovery {
        s += &format!(
            "\n{:<22} {:>14} {:>14} {:>15} {:>9} {:>7} {:>9} {:>10}\n",
            "branch discovery",
            "worst val [mm]",
            "worst test [mm]",
            "test, no anchor",
            "branches",
            "damped",
            "rollbacks",
            "unreached"
        );
        for name in &r.signal_order {
            let x = &r.signals[name];
            let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
            let mean = |v: &[usize]| stats::mean(&v.iter().map(|&u| u as f64).collect::<Vec<_>>());
            let unreached: Vec<usize> = x.runs_unreached.iter().map(|u| u.len()).collect();
            s += &format!(
                "{:<22} {:>14.2} {:>14.2} {:>15.2} {:>9.1} {:>7.1} {:>9.1} {:>10.1}\n",
                name,
                max(&x.runs_val_rmse_m) * 1e3,
                max(&x.runs_test_rmse_m) * 1e3,
                stats::mean(&x.runs_test_rmse_unanchored_m) * 1e3,
                mean(&x.runs_branches),
                mean(&x.runs_damped),
                mean(&x.runs_rollbacks),
                mean(&unreached)
            );
        }
        s += "(means over runs, but the worst; test, no anchor: the branches' maps alone, without the\n observed samples the IK answers are anchored on; unreached: goals whose best error\n stayed above branches.reach_m)\n";
    }
    if !r.ttests.is_empty() {
        s += "\nWelch t-tests on the final validation RMSE:\n";
        s += &format!("{:<32} {:>9} {:>8} {:>11}\n", "pair", "t", "d.f.", "p");
        for t in &r.ttests {
            s += &format!(
                "{:<32} {:>9.3} {:>8.1} {:>11.3e}\n",
                format!("{} vs {}", t.a, t.b),
                t.t,
                t.df,
                t.p
            );
        }
    }
    s += &format!(
        "\n{} samples in {:.1} s on {} threads: {:.0} samples/s\n",
        r.samples, r.wall_s, r.threads, r.samples_per_second
    );
    s
}
