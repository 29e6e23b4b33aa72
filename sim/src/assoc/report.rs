//! The associative experiment over many runs: every run of every signal,
//! their results summarised per branch, and the report as text.

use super::{
    run_assoc_one, schedule, ArbfResult, AssocRun, BranchResult, ARBF_KEEP_EVERY, CURVE_EVERY,
    TRACK_STEPS,
};
use babble::support::stats::{self};
use babble::Signal;
use babble_robots::scenario::Scenario;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct AssocReport {
    pub scenario: String,
    pub signal: String,
    pub runs: usize,
    pub epochs_per_branch: Vec<u64>,
    /// The net's spreads (normalised units): βx, and βq as used (the
    /// scenario's `beta_q`, else n/m·βx by Eq. 5.2).
    pub beta_x: f64,
    pub beta_q: f64,
    pub units_mean: f64,
    pub prototypes_mean: Vec<f64>,
    /// Means over runs; `consistency` is the smallest over runs.
    pub branches: Vec<BranchResult>,
    pub curve_every_epochs: u64,
    /// The offline ARBF baseline (§5.4), means over runs.
    pub arbf: ArbfResult,
    pub wall_s: f64,
}

pub fn run_assoc_experiment(
    sc: &Scenario,
    signal: Signal,
    runs: usize,
    progress: bool,
) -> AssocReport {
    let start = Instant::now();
    let epochs = schedule(sc).1;
    let bar = if progress {
        ProgressBar::new(runs as u64 * epochs.iter().sum::<u64>())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} run-epochs, eta {eta}",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    let results: Vec<AssocRun> = (0..runs)
        .into_par_iter()
        .map(|r| run_assoc_one(sc, signal, r, &|| bar.inc(1)))
        .collect();
    bar.finish_and_clear();
    let nb = results[0].branches.len();
    let mean =
        |f: &dyn Fn(&AssocRun) -> f64| stats::mean(&results.iter().map(f).collect::<Vec<_>>());
    let branches = (0..nb)
        .map(|b| {
            let col = |f: &dyn Fn(&BranchResult) -> f64| mean(&|r: &AssocRun| f(&r.branches[b]));
            let len = results[0].branches[b].curve_oarbf_ik_m.len();
            BranchResult {
                name: results[0].branches[b].name.clone(),
                llm_ik_rmse_m: col(&|x| x.llm_ik_rmse_m),
                llm_ik_rmse_test_m: col(&|x| x.llm_ik_rmse_test_m),
                oarbf_ik_rmse_train_m: col(&|x| x.oarbf_ik_rmse_train_m),
                oarbf_ik_rmse_test_m: col(&|x| x.oarbf_ik_rmse_test_m),
                oarbf_fk_rmse_train_m: col(&|x| x.oarbf_fk_rmse_train_m),
                oarbf_fk_rmse_test_m: col(&|x| x.oarbf_fk_rmse_test_m),
                consistency: results
                    .iter()
                    .map(|r| r.branches[b].consistency)
                    .fold(1.0, f64::min),
                max_joint_jump_rad: results
                    .iter()
                    .map(|r| r.branches[b].max_joint_jump_rad)
                    .fold(0.0, f64::max),
                ik_iterations_mean: col(&|x| x.ik_iterations_mean),
                ik_converged_share: col(&|x| x.ik_converged_share),
                oarbf_ik_tracked_rmse_train_m: col(&|x| x.oarbf_ik_tracked_rmse_train_m),
                oarbf_ik_tracked_rmse_test_m: col(&|x| x.oarbf_ik_tracked_rmse_test_m),
                oarbf_fk_tracked_rmse_train_m: col(&|x| x.oarbf_fk_tracked_rmse_train_m),
                oarbf_fk_tracked_rmse_test_m: col(&|x| x.oarbf_fk_tracked_rmse_test_m),
                oarbf_fk_loop_rmse_train_m: col(&|x| x.oarbf_fk_loop_rmse_train_m),
                oarbf_fk_loop_rmse_test_m: col(&|x| x.oarbf_fk_loop_rmse_test_m),
                consistency_tracked: results
                    .iter()
                    .map(|r| r.branches[b].consistency_tracked)
                    .fold(1.0, f64::min),
                curve_oarbf_ik_m: (0..len)
                    .map(|k| {
                        stats::mean(
                            &results
                                .iter()
                                .map(|r| r.branches[b].curve_oarbf_ik_m[k])
                                .collect::<Vec<_>>(),
                        )
                    })
                    .collect(),
            }
        })
        .collect();
    AssocReport {
        scenario: sc.name.clone(),
        signal: signal.name().into(),
        runs,
        epochs_per_branch: epochs,
        beta_x: sc.oarbf.as_ref().expect("an [oarbf] section").beta_x,
        beta_q: results[0].beta_q,
        units_mean: mean(&|r| r.units as f64),
        prototypes_mean: (0..nb)
            .map(|b| mean(&|r: &AssocRun| r.prototypes[b] as f64))
            .collect(),
        branches,
        curve_every_epochs: CURVE_EVERY,
        arbf: ArbfResult {
            units: results[0].arbf.units,
            samples: results[0].arbf.samples,
            ik_rmse_m: mean(&|r| r.arbf.ik_rmse_m),
            consistency: results
                .iter()
                .map(|r| r.arbf.consistency)
                .fold(1.0, f64::min),
            train_s: mean(&|r| r.arbf.train_s),
        },
        wall_s: start.elapsed().as_secs_f64(),
    }
}

pub fn format_assoc_report(r: &AssocReport) -> String {
    let mm = |v: f64| v * 1e3;
    let mut s = format!(
        "scenario {}: {} runs, signal {}, epochs per branch {:?}; OARBF beta_x {}, beta_q {}, units {:.1} (LLM prototypes per branch {:?})\n\n",
        r.scenario, r.runs, r.signal, r.epochs_per_branch, r.beta_x, r.beta_q, r.units_mean,
        r.prototypes_mean.iter().map(|p| format!("{p:.1}")).collect::<Vec<_>>()
    );
    s += &format!(
        "{:<16} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10} {:>8} {:>9} {:>7}\n",
        "branch",
        "LLM IK",
        "LLM test",
        "OARBF IK",
        "IK test",
        "OARBF FK",
        "FK test",
        "consist.",
        "jump rad",
        "iters"
    );
    for b in &r.branches {
        s += &format!(
            "{:<16} {:>9.2} {:>9.2} {:>10.2} {:>10.2} {:>10.2} {:>10.2} {:>8.3} {:>9.3} {:>7.1}\n",
            b.name,
            mm(b.llm_ik_rmse_m),
            mm(b.llm_ik_rmse_test_m),
            mm(b.oarbf_ik_rmse_train_m),
            mm(b.oarbf_ik_rmse_test_m),
            mm(b.oarbf_fk_rmse_train_m),
            mm(b.oarbf_fk_rmse_test_m),
            b.consistency,
            b.max_joint_jump_rad,
            b.ik_iterations_mean
        );
    }
    s += &format!(
        "\ntracked queries ({TRACK_STEPS} steps from the home posture, each from the previous answer):\n{:<16} {:>10} {:>10} {:>8} {:>10} {:>10}\n",
        "branch", "IK train", "IK test", "consist.", "FK train", "FK test"
    );
    for b in &r.branches {
        s += &format!(
            "{:<16} {:>10.2} {:>10.2} {:>8.3} {:>10.2} {:>10.2}\n",
            b.name,
            mm(b.oarbf_ik_tracked_rmse_train_m),
            mm(b.oarbf_ik_tracked_rmse_test_m),
            b.consistency_tracked,
            mm(b.oarbf_fk_tracked_rmse_train_m),
            mm(b.oarbf_fk_tracked_rmse_test_m)
        );
    }
    s += &format!(
        "\nFK through the plain feedback loop (x fed back from x_home; OARBF FK above: the state minimising E^q):\n{:<16} {:>10} {:>10}\n",
        "branch", "FK train", "FK test"
    );
    for b in &r.branches {
        s += &format!(
            "{:<16} {:>10.2} {:>10.2}\n",
            b.name,
            mm(b.oarbf_fk_loop_rmse_train_m),
            mm(b.oarbf_fk_loop_rmse_test_m)
        );
    }
    s += "(RMSE in mm; consistency: smallest share over runs; jump: largest over runs)\n";
    s += &format!(
        "\noffline ARBF baseline (k-means + batch ridge fit on every {}th sample of the same run): {} units, {} samples, tracked IK test RMSE {:.2} mm, consistency {:.3}, fit {:.2} s\n",
        ARBF_KEEP_EVERY, r.arbf.units, r.arbf.samples, r.arbf.ik_rmse_m * 1e3, r.arbf.consistency, r.arbf.train_s
    );
    s += &format!("\n{:.1} s wall\n", r.wall_s);
    s
}
