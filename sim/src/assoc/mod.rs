//! Associative Goal Babbling runner (Table 5.3.1): the scenario's branches
//! (home postures) explore one after the other, each with its own LLM, all
//! feeding one OARBF; then IK/FK through the OARBF feedback loop from every
//! home posture on the training and test goals.

use babble::oarbf::associative::AssociativeGb;
use babble::oarbf::Query;
use babble::support::stats::{self, distance as dist};
use babble::Signal;
use babble_robots::scenario::Scenario;
use serde::Serialize;
use std::time::Instant;

/// Epochs between two points of the OARBF learning curve.
pub const CURVE_EVERY: u64 = 10;

/// The planar arm's solution branch: the sign of its curvature (the sum of
/// the joint angles after the base joint); curvature-up and curvature-down
/// postures of Fig. 5.3.1b have opposite signs.
pub fn curvature_sign(q: &[f64]) -> f64 {
    q[1..].iter().sum::<f64>().signum()
}

/// Whether posture `q` lies in the solution branch of `homes[b]`. Planar
/// arm: the same curvature sign. Other arms (Baxter, whose two thesis home
/// postures differ in every joint): `homes[b]` is the nearest home posture
/// in joint space, each joint scaled by its range.
pub fn in_branch(sc: &Scenario, homes: &[&[f64]], b: usize, q: &[f64]) -> bool {
    match &sc.robot {
        babble_robots::robot::Robot::Planar(_) => curvature_sign(q) == curvature_sign(homes[b]),
        _ => {
            let lim = sc.robot.limits();
            let d = |h: &[f64]| -> f64 {
                h.iter()
                    .zip(q)
                    .zip(lim)
                    .map(|((a, b), [lo, hi])| ((a - b) / (hi - lo)).powi(2))
                    .sum()
            };
            let db = d(homes[b]);
            homes.iter().all(|h| d(h) >= db)
        }
    }
}

#[derive(Debug, Clone, Default, Serialize)]
pub struct BranchResult {
    pub name: String,
    pub llm_ik_rmse_m: f64,
    pub llm_ik_rmse_test_m: f64,
    pub oarbf_ik_rmse_train_m: f64,
    pub oarbf_ik_rmse_test_m: f64,
    /// FK as babble serves it ([`babble::oarbf::Query::fk_search`]: the
    /// task state that minimises E^q, the net's output there), driven by
    /// this branch's LLM posture for each goal.
    pub oarbf_fk_rmse_train_m: f64,
    pub oarbf_fk_rmse_test_m: f64,
    /// FK through the plain feedback loop from x_home (Fig. 5.1.2b).
    pub oarbf_fk_loop_rmse_train_m: f64,
    pub oarbf_fk_loop_rmse_test_m: f64,
    /// Share of OARBF IK answers (training and test goals, from this home)
    /// whose curvature sign is the home posture's.
    pub consistency: f64,
    /// Largest joint change between consecutive OARBF IK answers along a
    /// straight task-space path (rad).
    pub max_joint_jump_rad: f64,
    pub ik_iterations_mean: f64,
    pub ik_converged_share: f64,
    /// Tracked IK (`TRACK_STEPS` steps from x_home): RMSE on training and
    /// test goals, and consistency.
    pub oarbf_ik_tracked_rmse_train_m: f64,
    pub oarbf_ik_tracked_rmse_test_m: f64,
    pub consistency_tracked: f64,
    pub oarbf_fk_tracked_rmse_train_m: f64,
    pub oarbf_fk_tracked_rmse_test_m: f64,
    /// OARBF IK RMSE on the training goals from this home, every
    /// `CURVE_EVERY` epochs of the whole run.
    pub curve_oarbf_ik_m: Vec<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct AssocRun {
    pub units: usize,
    pub beta_q: f64,
    pub prototypes: Vec<usize>,
    pub branches: Vec<BranchResult>,
    pub arbf: ArbfResult,
}

/// The offline ARBF baseline (§5.4) on every `ARBF_KEEP_EVERY`-th sample of
/// the same run: fixed `ARBF_UNITS` k-means units, batch ridge fit.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ArbfResult {
    pub units: usize,
    pub samples: usize,
    /// Tracked IK RMSE over both branches' homes, test goals (m).
    pub ik_rmse_m: f64,
    /// Tracked IK consistency over both homes (training and test goals).
    pub consistency: f64,
    pub train_s: f64,
}

pub const ARBF_UNITS: usize = 300;
pub const ARBF_KEEP_EVERY: usize = 10;
/// Ridge λ of the batch fit. Pilot (2 runs, tracked IK test RMSE /
/// consistency): 1e-6 → 383 mm / 0.47, 1e-2 → 44 mm / 0.62, 1 → 30 mm / 1.0.
pub const ARBF_RIDGE: f64 = 1.0;

/// Per goal: the true IK error (m), the answer (rad), and (iterations,
/// converged).
type IkErrors = (Vec<f64>, Vec<Vec<f64>>, Vec<(usize, bool)>);

fn ik_errors(
    sc: &Scenario,
    a: &AssociativeGb,
    q: &mut Query,
    goals: &[Vec<f64>],
    q_prev: &[f64],
) -> IkErrors {
    let (n, m) = (sc.robot.dim(), sc.robot.dof());
    let (mut qo, mut xo, mut x) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
    let mut errs = Vec::with_capacity(goals.len());
    let mut answers = Vec::with_capacity(goals.len());
    let mut its = Vec::with_capacity(goals.len());
    for g in goals {
        let o = q
            .ik(a.net(), g, q_prev, &mut qo, &mut xo)
            .expect("goals are checked");
        babble::goal_babbling::learner::clamp_to_limits(&mut qo, sc.robot.limits());
        sc.robot.fk(&qo, &mut x);
        errs.push(dist(&x, g));
        answers.push(qo.clone());
        its.push((o.iterations, o.converged));
    }
    (errs, answers, its)
}

/// Steps of a tracked IK query: x* moves from x_home to the goal along a
/// straight line, each step's query starting from the previous answer (as a
/// controller following a path does).
pub const TRACK_STEPS: usize = 20;

/// Tracked IK to every goal from (x_home, q_home): errors and final answers.
fn tracked_ik(
    sc: &Scenario,
    net: &babble::oarbf::Oarbf,
    q: &mut Query,
    goals: &[Vec<f64>],
    x_home: &[f64],
    q_home: &[f64],
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let (n, m) = (sc.robot.dim(), sc.robot.dof());
    let (mut qo, mut xo, mut x) = (vec![0.0; m], vec![0.0; n], vec![0.0; n]);
    let mut errs = Vec::with_capacity(goals.len());
    let mut answers = Vec::with_capacity(goals.len());
    for g in goals {
        q.ik_tracked(net, x_home, g, q_home, TRACK_STEPS, &mut qo, &mut xo)
            .expect("finite");
        babble::goal_babbling::learner::clamp_to_limits(&mut qo, sc.robot.limits());
        sc.robot.fk(&qo, &mut x);
        errs.push(dist(&x, g));
        answers.push(qo.clone());
    }
    (errs, answers)
}

fn evaluate(sc: &Scenario, a: &AssociativeGb, b: usize, q: &mut Query) -> BranchResult {
    let br = &a.branches()[b];
    let (n, m) = (sc.robot.dim(), sc.robot.dof());
    let llm_err = |goals: &[Vec<f64>]| -> Vec<f64> {
        goals
            .iter()
            .map(|g| dist(&sc.robot.fk_vec(&br.gb.estimate(g).unwrap()), g))
            .collect()
    };
    let (ik_tr, ans_tr, it_tr) = ik_errors(sc, a, q, &sc.train, &br.q_home);
    let (ik_te, ans_te, it_te) = ik_errors(sc, a, q, &sc.test, &br.q_home);
    let homes: Vec<&[f64]> = a.branches().iter().map(|b| b.q_home.as_slice()).collect();
    let all: Vec<&Vec<f64>> = ans_tr.iter().chain(&ans_te).collect();
    let consistent = all.iter().filter(|q| in_branch(sc, &homes, b, q)).count();
    // FK through the plain loop: drive with this branch's LLM posture for
    // each goal, start at x_home.
    let (mut xo, mut qo) = (vec![0.0; n], vec![0.0; m]);
    let mut fk_err = |goals: &[Vec<f64>]| -> Vec<f64> {
        goals
            .iter()
            .map(|g| {
                let qs = br.gb.estimate(g).unwrap();
                q.fk(a.net(), &qs, &br.x_home, &mut xo, &mut qo).unwrap();
                dist(&xo, &sc.robot.fk_vec(&qs))
            })
            .collect()
    };
    let (fk_tr, fk_te) = (fk_err(&sc.train), fk_err(&sc.test));
    // Tracked FK: q* moves from q_home to the branch LLM's posture in
    // TRACK_STEPS steps, x̂ fed back from the previous answer.
    let mut fk_tracked = |goals: &[Vec<f64>]| -> Vec<f64> {
        goals
            .iter()
            .map(|g| {
                let qs = br.gb.estimate(g).unwrap();
                let mut prev = br.x_home.clone();
                for k in 1..=TRACK_STEPS {
                    let t = k as f64 / TRACK_STEPS as f64;
                    let qt: Vec<f64> = br
                        .q_home
                        .iter()
                        .zip(&qs)
                        .map(|(h, s)| h + t * (s - h))
                        .collect();
                    q.fk(a.net(), &qt, &prev, &mut xo, &mut qo).unwrap();
                    prev.copy_from_slice(&xo);
                }
                dist(&xo, &sc.robot.fk_vec(&qs))
            })
            .collect()
    };
    let (fkt_tr, fkt_te) = (fk_tracked(&sc.train), fk_tracked(&sc.test));
    let mut fk_search = |goals: &[Vec<f64>]| -> Vec<f64> {
        goals
            .iter()
            .map(|g| {
                let qs = br.gb.estimate(g).unwrap();
                q.fk_search(a.net(), &qs, &mut xo, &mut qo).unwrap();
                dist(&xo, &sc.robot.fk_vec(&qs))
            })
            .collect()
    };
    let (fks_tr, fks_te) = (fk_search(&sc.train), fk_search(&sc.test));
    let (tr_err, tr_ans) = tracked_ik(sc, a.net(), q, &sc.train, &br.x_home, &br.q_home);
    let (te_err, te_ans) = tracked_ik(sc, a.net(), q, &sc.test, &br.x_home, &br.q_home);
    let tracked: Vec<&Vec<f64>> = tr_ans.iter().chain(&te_ans).collect();
    let tracked_consistent = tracked
        .iter()
        .filter(|q| in_branch(sc, &homes, b, q))
        .count();
    // Straight path from the first to the last training goal, 100 steps,
    // each query starting from the previous answer.
    let (p0, p1) = (&sc.train[0], &sc.train[sc.train.len() - 1]);
    let mut prev = br.q_home.clone();
    let (mut qa, mut xa) = (vec![0.0; m], vec![0.0; n]);
    let mut jump: f64 = 0.0;
    for k in 0..=100 {
        let t = k as f64 / 100.0;
        let x: Vec<f64> = p0.iter().zip(p1).map(|(a, b)| a + t * (b - a)).collect();
        q.ik(a.net(), &x, &prev, &mut qa, &mut xa).unwrap();
        if k > 0 {
            jump = qa
                .iter()
                .zip(&prev)
                .map(|(a, b)| (a - b).abs())
                .fold(jump, f64::max);
        }
        prev.copy_from_slice(&qa);
    }
    let its: Vec<(usize, bool)> = it_tr.into_iter().chain(it_te).collect();
    let test_rmse = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            stats::rmse(v)
        }
    };
    BranchResult {
        name: br.name.clone(),
        llm_ik_rmse_m: stats::rmse(&llm_err(&sc.train)),
        llm_ik_rmse_test_m: test_rmse(&llm_err(&sc.test)),
        oarbf_ik_rmse_train_m: stats::rmse(&ik_tr),
        oarbf_ik_rmse_test_m: test_rmse(&ik_te),
        oarbf_fk_rmse_train_m: stats::rmse(&fks_tr),
        oarbf_fk_rmse_test_m: test_rmse(&fks_te),
        oarbf_fk_loop_rmse_train_m: stats::rmse(&fk_tr),
        oarbf_fk_loop_rmse_test_m: test_rmse(&fk_te),
        consistency: consistent as f64 / all.len() as f64,
        max_joint_jump_rad: jump,
        ik_iterations_mean: stats::mean(&its.iter().map(|i| i.0 as f64).collect::<Vec<_>>()),
        ik_converged_share: its.iter().filter(|i| i.1).count() as f64 / its.len() as f64,
        oarbf_ik_tracked_rmse_train_m: stats::rmse(&tr_err),
        oarbf_ik_tracked_rmse_test_m: test_rmse(&te_err),
        consistency_tracked: tracked_consistent as f64 / tracked.len() as f64,
        oarbf_fk_tracked_rmse_train_m: stats::rmse(&fkt_tr),
        oarbf_fk_tracked_rmse_test_m: test_rmse(&fkt_te),
        curve_oarbf_ik_m: Vec::new(),
    }
}

/// A branch's name, home posture (rad) and its position there (m).
type Home = (String, Vec<f64>, Vec<f64>);

/// The branch homes and epochs of a scenario.
pub(super) fn schedule(sc: &Scenario) -> (Vec<Home>, Vec<u64>) {
    if sc.branches.is_empty() {
        (
            vec![("home".into(), sc.home.clone(), sc.x_home.clone())],
            vec![500],
        )
    } else {
        (
            sc.branches
                .iter()
                .map(|b| (b.name.clone(), b.home.clone(), b.x_home.clone()))
                .collect(),
            sc.branches.iter().map(|b| b.epochs).collect(),
        )
    }
}

/// One run; `tick` once per epoch.
pub fn run_assoc_one(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    tick: &(dyn Fn() + Sync),
) -> AssocRun {
    let cfg = sc.oarbf.as_ref().expect("an [oarbf] section");
    let homes = schedule(sc).0;
    let mut query = Query::new(cfg.query, sc.robot.dim() + sc.robot.dof(), 1024);
    let mut curves = vec![Vec::new(); homes.len()];
    let mut kept = Vec::new();
    let a = learn(
        sc,
        signal,
        run,
        ARBF_KEEP_EVERY,
        &mut kept,
        &mut |a, total| {
            tick();
            if total % CURVE_EVERY == 0 {
                for (k, (_, qh, _)) in homes.iter().enumerate() {
                    let (ik, _, _) = ik_errors(sc, a, &mut query, &sc.train, qh);
                    curves[k].push(stats::rmse(&ik));
                }
            }
        },
    );
    let mut branches: Vec<BranchResult> = (0..homes.len())
        .map(|b| evaluate(sc, &a, b, &mut query))
        .collect();
    for (b, c) in branches.iter_mut().zip(curves) {
        b.curve_oarbf_ik_m = c;
    }
    // The offline baseline on the same run's stored samples.
    let t = Instant::now();
    let units = ARBF_UNITS.min(kept.len());
    let net = babble::oarbf::arbf::fit(
        &sc.workspace,
        sc.robot.limits(),
        &kept,
        units,
        cfg.beta_x,
        cfg.beta_q,
        20,
        ARBF_RIDGE,
        seed_of(sc, signal, run),
    )
    .expect("enough samples for the baseline");
    let train_s = t.elapsed().as_secs_f64();
    let mut q2 = Query::new(cfg.query, sc.robot.dim() + sc.robot.dof(), units);
    let (mut errs, mut consistent, mut total) = (Vec::new(), 0, 0);
    let homes: Vec<&[f64]> = a.branches().iter().map(|b| b.q_home.as_slice()).collect();
    for (b, br) in a.branches().iter().enumerate() {
        let (e, ans_te) = tracked_ik(sc, &net, &mut q2, &sc.test, &br.x_home, &br.q_home);
        errs.extend(e);
        let (_, ans_tr) = tracked_ik(sc, &net, &mut q2, &sc.train, &br.x_home, &br.q_home);
        for q in ans_tr.iter().chain(&ans_te) {
            total += 1;
            consistent += in_branch(sc, &homes, b, q) as usize;
        }
    }
    AssocRun {
        units: a.net().units(),
        beta_q: a.net().beta_q(),
        prototypes: a.branches().iter().map(|b| b.gb.llm().len()).collect(),
        branches,
        arbf: ArbfResult {
            units,
            samples: kept.len(),
            ik_rmse_m: stats::rmse(&errs),
            consistency: consistent as f64 / total as f64,
            train_s,
        },
    }
}

fn seed_of(sc: &Scenario, signal: Signal, run: usize) -> u64 {
    babble::support::seeds::arbf_baseline(babble::support::seeds::run(sc.seed, signal, run))
}

/// Runs the scenario's branch schedule; `after_epoch(learner, epochs so
/// far)` after every epoch; every `keep_every`-th training sample (x, q) is
/// appended to `kept` (0: none). Returns the trained learner.
pub fn learn(
    sc: &Scenario,
    signal: Signal,
    run: usize,
    keep_every: usize,
    kept: &mut Vec<(Vec<f64>, Vec<f64>)>,
    after_epoch: &mut dyn FnMut(&AssociativeGb, u64),
) -> AssociativeGb {
    let cfg = sc.oarbf.as_ref().expect("an [oarbf] section");
    let seed = babble::support::seeds::run(sc.seed, signal, run);
    let mut params = sc.learning.clone();
    params.signal = signal;
    let (homes, epochs) = schedule(sc);
    let mut a = AssociativeGb::new(
        params,
        sc.robot.limits().to_vec(),
        &homes,
        sc.train.clone(),
        &sc.workspace,
        cfg.beta_x,
        seed,
    )
    .expect("scenario was validated");
    if let Some(b) = cfg.beta_q {
        a.set_beta_q(b).expect("scenario was validated");
    }
    let mut obs_rng = babble::support::seeds::observation(seed);
    let mut x = vec![0.0; sc.robot.dim()];
    let mut total = 0u64;
    let mut seen = 0usize;
    for (b, &e) in epochs.iter().enumerate() {
        a.switch_to(b).expect("branch exists");
        for _ in 0..e {
            loop {
                let q = a.next_command();
                sc.robot.fk(q, &mut x);
                if sc.noise_m > 0.0 {
                    for v in x.iter_mut() {
                        *v += sc.noise_m * obs_rng.normal();
                    }
                }
                let out = a.observe(&x).expect("finite");
                if out.sample && keep_every > 0 {
                    seen += 1;
                    if seen.is_multiple_of(keep_every) {
                        kept.push((x.clone(), a.active_gb().command().to_vec()));
                    }
                }
                if out.epoch_done {
                    break;
                }
            }
            let gb = a.active_gb();
            let errs: Vec<f64> = gb
                .goals()
                .iter()
                .map(|g| {
                    let mut o = sc.robot.fk_vec(&gb.estimate(g).unwrap());
                    if sc.noise_m > 0.0 {
                        o.iter_mut()
                            .for_each(|v| *v += sc.noise_m * obs_rng.normal());
                    }
                    dist(&o, g)
                })
                .collect();
            a.end_epoch(&errs).expect("one error per goal");
            total += 1;
            after_epoch(&a, total);
        }
    }
    a
}

mod report;
pub use report::*;
