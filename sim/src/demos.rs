//! Learning from observed demonstrations (Table 4.4.1): an intrinsic phase
//! until the scenario's `[[demos]]` epoch, a noise-free try of every demo
//! goal, then the extrinsic phase for as long as the strategy stays in it.
//! The ablation forks the same run (same state, same seeds) at the demo
//! epoch with the extrinsic scheme off: novel demo goals join G_train and
//! intrinsic learning continues.

use crate::experiment::errors_on;
use babble::rng::Rng;
use babble::stats::{self, distance as dist};
use babble::strategy::{check_demo, DemoVerdict, ExtrinsicParams, Mode, StrategyEvent};
use babble::{GoalBabbling, Signal};
use babble_robots::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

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
    let seed = babble::seeds::run(sc.seed, signal, run);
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
    let mut obs_rng = babble::seeds::observation(seed);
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

#[derive(Debug, Clone, Serialize)]
pub struct PhaseSummary {
    /// Over all goals of G at the phase's end (G_train before the demos).
    pub val_rmse_mean_m: f64,
    pub val_rmse_std_m: f64,
    /// Over the scenario's G_train only.
    pub val_train_rmse_mean_m: f64,
    pub test_rmse_mean_m: f64,
    pub goals_mean: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Phases {
    pub intrinsic: PhaseSummary,
    pub extrinsic: PhaseSummary,
}

#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    pub goal: Vec<f64>,
    pub epoch: u64,
    /// Runs in which the goal was rejected (outside the workspace).
    pub rejected_runs: usize,
    pub novel_runs: usize,
    /// Runs in which the goal was novel and its final error is at most that
    /// run's E_thr (the threshold frozen at the demo epoch).
    pub novel_learned_runs: usize,
    /// Mean over all runs (ND < 0 and NND = 0 for a known goal).
    pub nd_mean: f64,
    pub nnd_mean: f64,
    pub first_error_mean_m: f64,
    pub final_error_mean_m: f64,
    pub ablation_final_error_mean_m: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct BranchSummary {
    pub val_rmse_mean_m: f64,
    pub val_rmse_std_m: f64,
    pub test_rmse_mean_m: f64,
    pub epochs_mean: f64,
    /// Over the runs that reached it; `reached_runs` says how many did.
    pub samples_to_threshold_mean: Option<f64>,
    pub samples_to_threshold_median: Option<f64>,
    pub reached_runs: usize,
    pub samples_to_threshold_runs: Vec<Option<u64>>,
}

#[derive(Debug, Clone, Serialize)]
pub struct DemoReport {
    pub scenario: String,
    pub signal: String,
    pub runs: usize,
    pub samples_per_epoch: usize,
    pub demo_epoch: u64,
    pub e_thr_mean_m: f64,
    pub phases: Phases,
    /// Runs that entered the extrinsic phase.
    pub extrinsic_runs: usize,
    /// Mean over the runs that entered it (0 when none did).
    pub extrinsic_epochs_mean: f64,
    pub extrinsic_epochs_runs: Vec<u64>,
    /// Of those epochs (means over the same runs): in the extrinsic mode
    /// proper, and recovering after a switch-back (intrinsic on all of G).
    pub extrinsic_mode_epochs_mean: f64,
    pub recovering_epochs_mean: f64,
    /// Switch-backs to intrinsic, summed over runs; and runs with any.
    pub switch_backs: u32,
    pub switch_back_runs: usize,
    pub abandoned_runs: usize,
    pub demos: Vec<DemoSummary>,
    /// The extrinsic branch next to the ablation (same seeds, same fork).
    pub extrinsic: BranchSummary,
    pub ablation: BranchSummary,
    pub wall_s: f64,
    /// Strategy events of run 0.
    pub events_run0: Vec<String>,
    pub per_run: Vec<RunSummary>,
}

/// One run, for looking into the means.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    pub e_thr_m: f64,
    pub entered_extrinsic: bool,
    pub extrinsic_epochs: u64,
    pub extrinsic_mode_epochs: u64,
    pub recovering_epochs: u64,
    pub switch_backs: u32,
    pub abandoned: bool,
    pub demo_novel: Vec<bool>,
    pub demo_first_error_m: Vec<f64>,
    pub demo_final_error_m: Vec<f64>,
    pub samples_to_threshold: Option<u64>,
    pub ablation_samples_to_threshold: Option<u64>,
}

fn phase(ms: &[&Metrics]) -> PhaseSummary {
    let v: Vec<f64> = ms.iter().map(|m| m.val_rmse).collect();
    PhaseSummary {
        val_rmse_mean_m: stats::mean(&v),
        val_rmse_std_m: stats::std(&v),
        val_train_rmse_mean_m: stats::mean(
            &ms.iter().map(|m| m.val_train_rmse).collect::<Vec<_>>(),
        ),
        test_rmse_mean_m: stats::mean(&ms.iter().map(|m| m.test_rmse).collect::<Vec<_>>()),
        goals_mean: stats::mean(&ms.iter().map(|m| m.goals as f64).collect::<Vec<_>>()),
    }
}

fn branch(bs: &[&Branch]) -> BranchSummary {
    let v: Vec<f64> = bs.iter().map(|b| b.end.val_rmse).collect();
    let reached: Vec<f64> = bs
        .iter()
        .filter_map(|b| b.samples_to_threshold.map(|s| s as f64))
        .collect();
    BranchSummary {
        val_rmse_mean_m: stats::mean(&v),
        val_rmse_std_m: stats::std(&v),
        test_rmse_mean_m: stats::mean(&bs.iter().map(|b| b.end.test_rmse).collect::<Vec<_>>()),
        epochs_mean: stats::mean(&bs.iter().map(|b| b.epochs as f64).collect::<Vec<_>>()),
        samples_to_threshold_mean: (!reached.is_empty()).then(|| stats::mean(&reached)),
        reached_runs: reached.len(),
        samples_to_threshold_median: stats::median(&reached),
        samples_to_threshold_runs: bs.iter().map(|b| b.samples_to_threshold).collect(),
    }
}

pub fn run_demo_experiment(
    sc: &Scenario,
    signal: Signal,
    runs: usize,
    progress: bool,
) -> DemoReport {
    let start = Instant::now();
    let first = sc.demos.iter().map(|d| d.1).min().unwrap_or(0);
    let bar = if progress {
        ProgressBar::new(runs as u64 * first)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos} run-epochs (length: the intrinsic phases; extrinsic epochs extend it)  {msg}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<DemoRun> = (0..runs)
        .into_par_iter()
        .map(|run| {
            let tick = || bar.inc(1);
            let r = run_demo_one(sc, signal, run, &tick);
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            bar.set_message(format!("{d}/{runs} runs done"));
            r
        })
        .collect();
    bar.finish_and_clear();
    let intrinsic: Vec<&Metrics> = results.iter().map(|r| &r.intrinsic).collect();
    let ext_end: Vec<&Metrics> = results.iter().map(|r| &r.extrinsic.end).collect();
    let entered: Vec<&DemoRun> = results.iter().filter(|r| r.entered_extrinsic).collect();
    let entered_mean = |f: &dyn Fn(&DemoRun) -> u64| {
        if entered.is_empty() {
            0.0
        } else {
            stats::mean(&entered.iter().map(|r| f(r) as f64).collect::<Vec<_>>())
        }
    };
    let demos = sc
        .demos
        .iter()
        .enumerate()
        .map(|(d, (goal, epoch))| {
            let col = |f: &dyn Fn(&DemoRun) -> f64| {
                stats::mean(&results.iter().map(f).collect::<Vec<_>>())
            };
            DemoSummary {
                goal: goal.clone(),
                epoch: *epoch,
                rejected_runs: results
                    .iter()
                    .filter(|r| r.demos[d].rejected.is_some())
                    .count(),
                novel_runs: results.iter().filter(|r| r.demos[d].novel).count(),
                novel_learned_runs: results
                    .iter()
                    .filter(|r| r.demos[d].novel && r.demos[d].final_error_m <= r.e_thr_m)
                    .count(),
                nd_mean: col(&|r| r.demos[d].nd),
                nnd_mean: col(&|r| r.demos[d].nnd),
                first_error_mean_m: col(&|r| r.demos[d].first_error_m),
                final_error_mean_m: col(&|r| r.demos[d].final_error_m),
                ablation_final_error_mean_m: col(&|r| r.ablation.demo_final_errors[d]),
            }
        })
        .collect();
    DemoReport {
        scenario: sc.name.clone(),
        signal: signal.name().into(),
        runs,
        samples_per_epoch: sc.learning.samples_per_epoch,
        demo_epoch: first,
        e_thr_mean_m: stats::mean(&results.iter().map(|r| r.e_thr_m).collect::<Vec<_>>()),
        phases: Phases {
            intrinsic: phase(&intrinsic),
            extrinsic: phase(&ext_end),
        },
        extrinsic_runs: entered.len(),
        extrinsic_epochs_mean: entered_mean(&|r| r.extrinsic.epochs),
        extrinsic_epochs_runs: results.iter().map(|r| r.extrinsic.epochs).collect(),
        extrinsic_mode_epochs_mean: entered_mean(&|r| r.extrinsic_mode_epochs),
        recovering_epochs_mean: entered_mean(&|r| r.recovering_epochs),
        switch_backs: results.iter().map(|r| r.switch_backs).sum(),
        switch_back_runs: results.iter().filter(|r| r.switch_backs > 0).count(),
        abandoned_runs: results.iter().filter(|r| r.abandoned).count(),
        demos,
        extrinsic: branch(&results.iter().map(|r| &r.extrinsic).collect::<Vec<_>>()),
        ablation: branch(&results.iter().map(|r| &r.ablation).collect::<Vec<_>>()),
        wall_s: start.elapsed().as_secs_f64(),
        events_run0: results
            .first()
            .map(|r| r.events.clone())
            .unwrap_or_default(),
        per_run: results
            .iter()
            .map(|r| RunSummary {
                e_thr_m: r.e_thr_m,
                entered_extrinsic: r.entered_extrinsic,
                extrinsic_epochs: r.extrinsic.epochs,
                extrinsic_mode_epochs: r.extrinsic_mode_epochs,
                recovering_epochs: r.recovering_epochs,
                switch_backs: r.switch_backs,
                abandoned: r.abandoned,
                demo_novel: r.demos.iter().map(|d| d.novel).collect(),
                demo_first_error_m: r.demos.iter().map(|d| d.first_error_m).collect(),
                demo_final_error_m: r.demos.iter().map(|d| d.final_error_m).collect(),
                samples_to_threshold: r.extrinsic.samples_to_threshold,
                ablation_samples_to_threshold: r.ablation.samples_to_threshold,
            })
            .collect(),
    }
}

/// The human-readable table (like Table 4.4.1).
pub fn format_demo_report(r: &DemoReport) -> String {
    let mm = |v: f64| v * 1e3;
    let p = &r.phases;
    let mut s = format!(
        "scenario {}: {} runs, intrinsic signal {}, demos at epoch {} ({} samples/epoch); E_thr mean {:.2} mm\n\n",
        r.scenario, r.runs, r.signal, r.demo_epoch, r.samples_per_epoch, mm(r.e_thr_mean_m)
    );
    s += &format!("{:<34} {:>12} {:>12}\n", "", "intrinsic", "extrinsic");
    s += &format!(
        "{:<34} {:>12.2} {:>12.2}\n",
        "val RMSE, all goals of G [mm]",
        mm(p.intrinsic.val_rmse_mean_m),
        mm(p.extrinsic.val_rmse_mean_m)
    );
    s += &format!(
        "{:<34} {:>12.2} {:>12.2}\n",
        "val RMSE std [mm]",
        mm(p.intrinsic.val_rmse_std_m),
        mm(p.extrinsic.val_rmse_std_m)
    );
    s += &format!(
        "{:<34} {:>12.2} {:>12.2}\n",
        "val RMSE, G_train only [mm]",
        mm(p.intrinsic.val_train_rmse_mean_m),
        mm(p.extrinsic.val_train_rmse_mean_m)
    );
    s += &format!(
        "{:<34} {:>12.2} {:>12.2}\n",
        "test RMSE [mm]",
        mm(p.intrinsic.test_rmse_mean_m),
        mm(p.extrinsic.test_rmse_mean_m)
    );
    s += &format!(
        "{:<34} {:>12.1} {:>12.1}\n",
        "goals in G", p.intrinsic.goals_mean, p.extrinsic.goals_mean
    );
    s += &format!(
        "\nextrinsic phase entered in {}/{} runs, {:.1} epochs on average (runs that entered): {:.1} in the extrinsic mode, {:.1} recovering after a switch-back; switch-backs to intrinsic: {} in {} runs; episodes stopped at max_epochs: {}\n",
        r.extrinsic_runs, r.runs, r.extrinsic_epochs_mean, r.extrinsic_mode_epochs_mean, r.recovering_epochs_mean, r.switch_backs, r.switch_back_runs, r.abandoned_runs
    );
    s += &format!(
        "\n{:<18} {:>6} {:>8} {:>9} {:>7} {:>11} {:>11} {:>11}\n",
        "demo goal [m]",
        "novel",
        "learned",
        "ND [IQR]",
        "NND",
        "first [mm]",
        "final [mm]",
        "ablat. [mm]"
    );
    for d in &r.demos {
        s += &format!(
            "{:<18} {:>6} {:>8} {:>9.1} {:>7.2} {:>11.2} {:>11.2} {:>11.2}{}\n",
            format!("{:?}", d.goal),
            format!("{}/{}", d.novel_runs, r.runs),
            format!("{}/{}", d.novel_learned_runs, d.novel_runs),
            d.nd_mean,
            d.nnd_mean,
            mm(d.first_error_mean_m),
            mm(d.final_error_mean_m),
            mm(d.ablation_final_error_mean_m),
            if d.rejected_runs > 0 {
                "  (rejected: outside the workspace)"
            } else {
                ""
            }
        );
    }
    let fmt_b = |name: &str, b: &BranchSummary| {
        format!(
            "{:<36} {:>10} {:>10}/{:<3} {:>12.2} {:>10.1}\n",
            name,
            b.samples_to_threshold_median
                .map_or("-".into(), |v| format!("{v:.0}")),
            b.reached_runs,
            r.runs,
            mm(b.val_rmse_mean_m),
            b.epochs_mean
        )
    };
    s += &format!(
        "\nsamples until every demo goal is below E_thr (median over the runs that got there):\n{:<36} {:>10} {:>14} {:>12} {:>10}\n",
        "", "samples", "runs", "val [mm]", "epochs"
    );
    s += &fmt_b("extrinsic phase", &r.extrinsic);
    s += &fmt_b(
        &format!("ablation: {} on G_train + demos", r.signal),
        &r.ablation,
    );
    s += &format!("\n{:.1} s wall\n", r.wall_s);
    s
}
