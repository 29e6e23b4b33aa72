//! The demonstration experiment over many runs: per-phase and per-branch
//! summaries, the report as text.

use super::{run_demo_one, Branch, DemoRun, Metrics};
use babble::support::stats::{self};
use babble::Signal;
use babble_robots::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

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
