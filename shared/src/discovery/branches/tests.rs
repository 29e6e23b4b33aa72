use super::*;
use crate::goal_babbling::llm::Scratch;
use crate::goal_babbling::selection::Signal;
use crate::oarbf::Query;

/// A 3-link planar arm, links 0.4 / 0.3 / 0.3 m, every joint within ±60°.
const LIM: [[f64; 2]; 3] = [[-1.047, 1.047], [-1.047, 1.047], [-1.047, 1.047]];
fn fk(q: &[f64]) -> Vec<f64> {
    let (mut a, mut x, mut y) = (0.0, 0.0, 0.0);
    for (qi, l) in q.iter().zip([0.4, 0.3, 0.3]) {
        a += qi;
        x += l * f64::cos(a);
        y += l * f64::sin(a);
    }
    vec![x, y]
}

/// Goals on a 0.1 m grid over the region the arm reaches (tips of a
/// posture grid, snapped to the goal grid, one per cell).
fn whole_region_goals() -> Vec<Vec<f64>> {
    let mut cells = std::collections::BTreeSet::new();
    let k = 24;
    for i in 0..=k {
        for j in 0..=k {
            for l in 0..=k {
                let f = |t: usize| -1.0 + 2.0 * t as f64 / k as f64;
                let x = fk(&[f(i), f(j), f(l)]);
                cells.insert(((x[0] / 0.1).round() as i64, (x[1] / 0.1).round() as i64));
            }
        }
    }
    cells
        .into_iter()
        .map(|(a, b)| vec![a as f64 * 0.1, b as f64 * 0.1])
        .collect()
}

fn params() -> LearningParams {
    LearningParams {
        eta: 0.3,
        radius: 0.1,
        sigma: 0.05,
        kappa: 1.0,
        step_length: Some(0.03),
        w_eff_max: Some(1.0),
        samples_per_epoch: 100,
        signal: Signal::Random,
        ..Default::default()
    }
}

fn validate(goals: &[Vec<f64>], est: impl Fn(&[f64]) -> Vec<f64>) -> Vec<f64> {
    goals.iter().map(|g| dist(&fk(&est(g)), g)).collect()
}

const HOME: [f64; 3] = [0.3, 0.4, 0.4];

fn learner(goals: Vec<Vec<f64>>) -> BranchingGb {
    BranchingGb::new(
        params(),
        BranchParams::for_radius(0.1),
        LIM.to_vec(),
        &HOME,
        &fk(&HOME),
        goals,
        7,
    )
    .unwrap()
}

fn run_branching(goals: Vec<Vec<f64>>, epochs: usize) -> BranchingGb {
    let mut bg = learner(goals);
    run_epochs(&mut bg, epochs);
    bg
}

fn run_epochs(bg: &mut BranchingGb, epochs: usize) {
    for _ in 0..epochs {
        loop {
            let q = bg.next_command().to_vec();
            assert!(q.iter().zip(LIM).all(|(v, [lo, hi])| *v >= lo && *v <= hi));
            if bg.observe(&fk(&q)).unwrap().epoch_done {
                break;
            }
        }
        let a = bg.active();
        let errs = validate(bg.validation_goals(), |g| bg.branch(a).estimate(g).unwrap());
        bg.end_epoch(&errs).unwrap();
    }
}

/// Every branch feeds one OARBF (SPEC §3.6): a unit per LLM prototype
/// of every branch (parameter sharing; a branch's first one at its
/// home), the net only listens (the branches learn exactly as without
/// it), and it survives a save and restore with the learner.
#[test]
fn every_branch_found_feeds_the_net() {
    let goals = whole_region_goals();
    let bounds = [[-1.1, 1.1], [-1.1, 1.1]];
    let mut bg = learner(goals.clone());
    bg.attach_net(&bounds, 20.0, None).unwrap();
    assert_eq!(bg.net().unwrap().units(), 1);
    assert_eq!(
        bg.net().unwrap().beta_q(),
        crate::oarbf::eq_5_2_beta_q(2, 3, 20.0)
    );
    let mut plain = learner(goals);
    let (mut opened, mut rolled) = (0, 0);
    for _ in 0..15 {
        run_epochs(&mut bg, 10);
        run_epochs(&mut plain, 10);
        for e in bg.take_events() {
            match e {
                BranchEvent::Opened { .. } => opened += 1,
                BranchEvent::RolledBack { .. } => rolled += 1,
                BranchEvent::Damped { .. } => {}
            }
        }
    }
    assert!(opened >= 1, "no branch opened");
    assert_eq!(bg.branch_count(), plain.branch_count());
    for b in 0..bg.branch_count() {
        assert_eq!(bg.branch(b).llm(), plain.branch(b).llm(), "branch {b}");
    }
    let prototypes: usize = (0..bg.branch_count())
        .map(|b| bg.branch(b).llm().len())
        .sum();
    let units = bg.net().unwrap().units();
    // A branch that returns to its snapshot drops prototypes; the net
    // keeps the units they made.
    if rolled == 0 {
        assert_eq!(units, prototypes);
    } else {
        assert!(
            units >= prototypes,
            "{units} units, {prototypes} prototypes"
        );
    }
    // The net learned the arm: its IK loop from branch 0's home lands
    // near goals close to that home.
    let mut qy = Query::new(crate::oarbf::QueryParams::default(), 5, units);
    let (q0, x0) = bg.home(0);
    let (q0, x0) = (q0.to_vec(), x0.to_vec());
    let near: Vec<&Vec<f64>> = bg.goals().iter().filter(|g| dist(g, &x0) < 0.25).collect();
    let (mut q, mut xh) = (vec![0.0; 3], vec![0.0; 2]);
    let errs: Vec<f64> = near
        .iter()
        .map(|g| {
            qy.ik(bg.net().unwrap(), g, &q0, &mut q, &mut xh).unwrap();
            crate::goal_babbling::learner::clamp_to_limits(&mut q, LIM.as_ref());
            dist(&fk(&q), g)
        })
        .collect();
    // Coarse (96 units after 150 epochs: 3-link arm, βx 5-200 alike),
    // but well inside the home posture's own distance to the goals.
    let from_home: Vec<f64> = near.iter().map(|g| dist(g, &x0)).collect();
    assert!(
        rmse(&errs) < 0.6 * rmse(&from_home),
        "net IK RMSE {:.1} mm near home, the home posture {:.1} mm",
        rmse(&errs) * 1e3,
        rmse(&from_home) * 1e3
    );
    // Attached only to a fresh learner.
    assert!(bg.attach_net(&bounds, 20.0, None).is_err());
    // Saved and restored (the net stored next to the learner): equal,
    // and it goes on learning the same way.
    // (Compared as saved: the net's query buffers are not state.)
    let saved = |b: &BranchingGb| {
        bincode::serde::encode_to_vec((b, b.net().unwrap()), bincode::config::standard()).unwrap()
    };
    let bytes = saved(&bg);
    let ((mut back, net), _): ((BranchingGb, Oarbf), _) =
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
    assert!(back.net().is_none());
    back.restore_net(net);
    assert_eq!(saved(&back), bytes);
    run_epochs(&mut bg, 3);
    run_epochs(&mut back, 3);
    assert_eq!(saved(&back), saved(&bg));
    assert_ne!(saved(&bg), bytes, "3 more epochs changed nothing");
}

/// The point of branch discovery: over the whole region of an arm with
/// ±60° joints, the learner opens branches from postures it observed
/// and ends well below one branch from the same home posture with the
/// same samples.
#[test]
fn opens_branches_and_beats_one_branch_over_the_whole_region() {
    let goals = whole_region_goals();
    assert!(goals.len() > 80, "{} goals", goals.len());
    let epochs = 250;
    let bg = run_branching(goals.clone(), epochs);
    let (mut gb, _) =
        GoalBabbling::new(params(), LIM.to_vec(), &HOME, &fk(&HOME), goals.clone(), 7).unwrap();
    for _ in 0..epochs {
        loop {
            let q = gb.next_command().to_vec();
            if gb.observe(&fk(&q)).unwrap().epoch_done {
                break;
            }
        }
        let errs = validate(gb.goals(), |g| gb.estimate(g).unwrap());
        gb.end_epoch(&errs).unwrap();
    }
    let one = rmse(&validate(&goals, |g| gb.estimate(g).unwrap()));
    let many = rmse(&validate(&goals, |g| bg.estimate(g).unwrap()));
    assert!(bg.branch_count() >= 2, "{} branches", bg.branch_count());
    assert!(
        many < 0.75 * one,
        "branching {many:.4} m vs one branch {one:.4} m"
    );
    let report = bg.reach_report();
    assert_eq!(report.len(), goals.len() + 1, "G holds x_home too");
    // Every branch's home was observed by the arm, not computed.
    for b in 1..bg.branch_count() {
        let (q, x) = bg.home(b);
        assert!(dist(&fk(q), x) < 1e-12, "branch {b}'s home");
    }
}

/// A goal nobody can reach is reported with its best error, and it
/// does not spoil the goals that are reached: their RMSE stays within
/// 1.5× of a run without it.
#[test]
fn unreachable_goal_is_reported_not_chased() {
    let goals = whole_region_goals();
    let mut with_far = goals.clone();
    with_far.push(vec![3.0, 0.0]);
    let bg = run_branching(with_far, 150);
    let report = bg.reach_report();
    let far = report
        .iter()
        .find(|r| r.position == vec![3.0, 0.0])
        .unwrap();
    assert!(!far.reached && far.best_error_m > 1.9, "{far:?}");
    let spoilt = rmse(&validate(&goals, |g| bg.estimate(g).unwrap()));
    let clean = run_branching(goals.clone(), 150);
    let base = rmse(&validate(&goals, |g| clean.estimate(g).unwrap()));
    assert!(
        spoilt < 1.5 * base,
        "with the far goal {spoilt:.4} m, without {base:.4} m"
    );
}

/// Between the goals, answers anchored on observed samples beat the
/// branches' maps alone (median 1.8 mm against 6.7 mm here; the RMSE
/// is dominated by points no branch reaches), and stay inside the
/// joint limits.
#[test]
fn anchored_answers_beat_the_maps_alone_between_the_goals() {
    let bg = run_branching(whole_region_goals(), 150);
    assert!(!bg.anchors().is_empty());
    let mut rng = Rng::derive(99, &[1]);
    let tests: Vec<Vec<f64>> = (0..200)
        .map(|_| fk(&LIM.map(|[lo, hi]| lo + (hi - lo) * rng.uniform())))
        .collect();
    let mut s = Scratch::default();
    let mut q = vec![0.0; 3];
    let (mut anchored, mut alone) = (Vec::new(), Vec::new());
    for x in &tests {
        bg.estimate_into(x, &mut q, &mut s).unwrap();
        assert!(q.iter().zip(LIM).all(|(v, [lo, hi])| *v >= lo && *v <= hi));
        anchored.push(dist(&fk(&q), x));
        bg.branch(bg.chooser().branch_for(x, None))
            .estimate_into(x, &mut q, &mut s)
            .unwrap();
        alone.push(dist(&fk(&q), x));
    }
    let (a, b) = (rmse(&anchored), rmse(&alone));
    let med = |v: &[f64]| crate::support::stats::median(v).unwrap();
    let (ma, mb) = (med(&anchored), med(&alone));
    assert!(
        ma < 0.5 * mb && a <= b,
        "median anchored {ma:.4} m, maps alone {mb:.4} m; RMSE {a:.4} m, {b:.4} m"
    );
}

#[test]
fn the_answering_branch_is_near_its_anchor_when_errors_nearby_are_alike() {
    let goals = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
    // Branch 0 is 2 mm better on the goals nearby; x is 0.4 m from
    // the nearest goal.
    let err = |k: usize, _: usize| if k == 0 { 0.010 } else { 0.012 };
    let x = [0.4, 0.4];
    assert_eq!(pick_branch(&goals, 2, err, |_| None, &x), 0);
    // Branch 1 observed the arm 5 mm from x, branch 0 not within its
    // anchor cells: 0.012 + 0.005 beats 0.010 + 0.4 (the goal distance).
    let near1 = |k: usize| (k == 1).then_some(0.005);
    assert_eq!(pick_branch(&goals, 2, err, near1, &x), 1);
    // At a goal (distance 0) the errors alone decide.
    assert_eq!(pick_branch(&goals, 2, err, near1, &[1.0, 0.0]), 0);
    // Both have an anchor: the errors plus the anchor distances decide.
    assert_eq!(
        pick_branch(&goals, 2, err, |k| Some([0.001, 0.004][k]), &x),
        0
    );
    assert_eq!(
        pick_branch(&goals, 2, err, |k| Some([0.004, 0.0001][k]), &x),
        1
    );
    // One branch: no choice; no goals: branch 0.
    assert_eq!(pick_branch(&goals, 1, err, near1, &x), 0);
    assert_eq!(pick_branch(&[], 2, err, |_| None, &x), 0);
}

#[test]
fn skipping_branches_that_cannot_win_picks_what_scoring_all_picks() {
    let mut rng = Rng::derive(5, &[2]);
    let goals: Vec<Vec<f64>> = (0..20)
        .map(|_| vec![rng.uniform(), rng.uniform()])
        .collect();
    for _ in 0..2000 {
        let nb = 1 + (rng.uniform() * 8.0) as usize;
        // Coarse values, so that ties occur.
        let err: Vec<Vec<f64>> = (0..nb)
            .map(|_| {
                (0..20)
                    .map(|_| (rng.uniform() * 4.0).floor() * 0.01)
                    .collect()
            })
            .collect();
        let anchor: Vec<Option<f64>> = (0..nb)
            .map(|_| (rng.uniform() < 0.6).then(|| (rng.uniform() * 3.0).floor() * 0.01))
            .collect();
        let x = [rng.uniform(), rng.uniform()];
        let got = pick_branch(&goals, nb, |k, i| err[k][i], |k| anchor[k], &x);
        // Every branch scored, the first of equal scores kept.
        let mut near: Vec<(f64, usize)> = goals
            .iter()
            .enumerate()
            .map(|(i, g)| (dist(g, &x), i))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut want = (0, f64::INFINITY);
        for k in 0..nb {
            let (mut s, mut w) = (0.0, 0.0);
            for &(d, i) in &near[..3] {
                s += err[k][i] / (d + 1e-6);
                w += 1.0 / (d + 1e-6);
            }
            let score = s / w + anchor[k].map_or(near[0].0, |d| d.min(near[0].0));
            if score < want.1 {
                want = (k, score);
            }
        }
        assert_eq!(if nb == 1 { 0 } else { want.0 }, got);
    }
}

#[test]
fn bad_parameters_are_named() {
    let mut bp = BranchParams::for_radius(0.1);
    bp.reach_m = f64::NAN;
    bp.max_branches = 0;
    let e = BranchingGb::new(
        params(),
        bp,
        LIM.to_vec(),
        &[0.0; 3],
        &fk(&[0.0; 3]),
        vec![],
        1,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("branches.reach_m = NaN") && e.contains("branches.max_branches = 0"),
        "{e}"
    );
}

/// A branch opened toward a goal holds the goals on the way to it, up
/// to WAY_SPACINGS spacings from its home, and those within 1.5
/// spacings of its home; a far goal is not among them.
#[test]
fn a_branch_opened_toward_a_goal_holds_the_way_there() {
    let line: Vec<Vec<f64>> = (0..=10).map(|i| vec![0.1 * i as f64, -2.0]).collect();
    let mut bg = learner(line.clone());
    assert!((bg.spacing - 0.1).abs() < 1e-9, "{}", bg.spacing);
    let holds = |bg: &BranchingGb, b: usize| -> Vec<usize> {
        (0..line.len())
            .filter(|&i| bg.branches[b].enabled[i])
            .collect()
    };
    let x_new = [0.0, -2.0];
    for (toward, want) in [
        (Some(2), vec![0, 1, 2, 3]),
        (Some(10), vec![0, 1, 2, 3, 4]),
        (None, vec![0, 1]),
    ] {
        let (gb, _) =
            GoalBabbling::new(params(), LIM.to_vec(), &HOME, &x_new, bg.goals.clone(), 1).unwrap();
        bg.push(gb, &HOME, &x_new, toward);
        assert_eq!(holds(&bg, bg.branches.len() - 1), want, "toward {toward:?}");
    }
}

/// The spacing is the grid's, whatever a single far goal adds.
#[test]
fn goal_spacing_is_the_median_nearest_neighbour_distance() {
    let mut g: Vec<Vec<f64>> = (0..5).map(|i| vec![0.1 * i as f64, 0.0]).collect();
    g.push(vec![3.0, 0.0]);
    let refs: Vec<&[f64]> = g.iter().map(|v| v.as_slice()).collect();
    assert!((goal_spacing(&refs) - 0.1).abs() < 1e-12);
    assert_eq!(goal_spacing(&refs[..1]), 0.0);
}

#[test]
fn rule_follows_the_radius() {
    let b = BranchParams::for_radius(0.2);
    assert!((b.reach_m - 0.02).abs() < 1e-12 && (b.memory_cell_m - 0.1).abs() < 1e-12);
    assert!(b.problems().is_empty());
}

/// The reach line fits its length at its longest (1000 goals, none reached,
/// errors of any size) and lists the worst goals whole, never a cut one.
#[test]
fn the_reach_line_fits_its_length_and_lists_whole_goals() {
    let line = |errors: &[f64], reach_m: f64, max_len: usize| {
        let report: Vec<GoalReach> = errors
            .iter()
            .enumerate()
            .map(|(i, &e)| GoalReach {
                goal: i,
                position: vec![0.0; 3],
                best_error_m: e,
                branch: 0,
                reached: e <= reach_m,
            })
            .collect();
        reach_summary(&report, reach_m, max_len)
    };
    assert_eq!(
        line(&[0.001, 0.002], 0.01, 120),
        "all 2 goals reached below 10.0 mm"
    );
    assert_eq!(
        line(&[0.001, 0.05, 0.02], 0.01, 120),
        "2 of 3 goals not reached below 10.0 mm: #1 50 mm, #2 20 mm"
    );
    assert_eq!(
        line(&[f64::MAX, 1e299], 1e300, 120),
        "1 of 2 goals not reached below > 1e6 mm: #0 > 1e6 mm"
    );
    let worst: Vec<f64> = (0..1000)
        .map(|i| if i % 2 == 0 { f64::MAX } else { 1e3 + i as f64 })
        .collect();
    for max_len in [60, 80, 120] {
        let s = line(&worst, 1e-3, max_len);
        assert!(s.len() <= max_len, "{} > {max_len}: {s}", s.len());
        assert!(
            s.starts_with("1000 of 1000 goals not reached below 1.0 mm:"),
            "{s}"
        );
        assert!(s.ends_with('…'), "{s}");
        if max_len == 120 {
            assert!(s.contains("#0 > 1e6 mm, #2 > 1e6 mm, #4 > 1e6 mm"), "{s}");
        }
        // Every listed goal is whole: "#index error mm".
        for item in s
            .split(':')
            .nth(1)
            .unwrap()
            .split(',')
            .filter(|i| i.contains('#'))
        {
            assert!(item.trim().ends_with(" mm"), "{item:?} in {s}");
        }
    }
}

/// Every branch event's brief line fits the status field at its worst
/// (epoch u64::MAX, the largest anchor-addressable branch, the last goal).
#[test]
fn every_brief_branch_event_fits_its_status_field() {
    use crate::goal_babbling::learner::MAX_GOALS;
    use crate::support::brief::BRIEF_LEN;
    let (epoch, branch, goal) = (u64::MAX, u16::MAX as usize, MAX_GOALS - 1);
    for m in [f64::MAX, f64::NAN, -999.0] {
        for ev in [
            BranchEvent::Opened {
                branch,
                epoch,
                goal,
                error_m: m,
                x_home: vec![-1e300; 3],
                distance_m: m,
            },
            BranchEvent::Damped {
                branch,
                goal,
                epoch,
                error_m: m,
            },
            BranchEvent::RolledBack {
                branch,
                epoch,
                rmse_m: m,
                snapshot_rmse_m: m,
            },
        ] {
            let b = ev.brief();
            assert!(b.len() <= BRIEF_LEN, "{} bytes > {BRIEF_LEN}: {b}", b.len());
        }
    }
}

/// `sigma_max`: the noise scale is 2·RMS / r of every goal's best error,
/// within [1, σ_max / σ]; 1 without it; it shrinks as the goals are
/// reached.
#[test]
fn exploration_scale_follows_the_error_over_the_branches() {
    let goals = whole_region_goals();
    let x_home = fk(&HOME);
    // Before the first validation every goal's error is its distance
    // from x_home.
    let rms = |bg: &BranchingGb| crate::support::stats::rmse(&bg.best_errors());
    let start =
        (goals.iter().map(|g| dist(g, &x_home).powi(2)).sum::<f64>() / goals.len() as f64).sqrt();
    assert_eq!(learner(goals.clone()).noise_scale(), 1.0);
    for max in [0.5, 0.1, 0.05] {
        let mut p = params();
        p.sigma_max = Some(max);
        let bg = BranchingGb::new(
            p,
            BranchParams::for_radius(0.1),
            LIM.to_vec(),
            &HOME,
            &x_home,
            goals.clone(),
            7,
        )
        .unwrap();
        let r = rms(&bg);
        assert!((r - start).abs() < 0.02, "{r} {start}");
        let want = (2.0 * r / 0.1).clamp(1.0, max / 0.05);
        assert!(
            (bg.noise_scale() - want).abs() < 1e-12,
            "{}",
            bg.noise_scale()
        );
    }
    let mut p = params();
    p.sigma_max = Some(0.5);
    let mut bg = BranchingGb::new(
        p,
        BranchParams::for_radius(0.1),
        LIM.to_vec(),
        &HOME,
        &x_home,
        goals,
        7,
    )
    .unwrap();
    let s0 = bg.noise_scale();
    run_epochs(&mut bg, 30);
    let want = (2.0 * rms(&bg) / 0.1).clamp(1.0, 10.0);
    assert!((bg.noise_scale() - want).abs() < 1e-12);
    assert!(bg.noise_scale() < s0, "{} !< {s0}", bg.noise_scale());
}
