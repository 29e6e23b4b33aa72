//! The planar 10-link arm of planar10-oarbf: babble's OARBF IK (the
//! feedback-loop query from a home posture) against the `k` crate's
//! numeric Jacobian IK on the same chain (built joint by joint from the
//! scenario's link lengths and limits), side by side: accuracy (true FK of
//! the answer), branch consistency (the answer keeps the home posture's
//! curvature sign, as in the Table 5.3.1 runner), time per query (median of
//! 5 repeats × 20 passes over the goals). k runs at the OARBF's measured
//! RMSE as tolerance ("equal accuracy") and at 0.1 mm. Run by
//! bench/planar_ik.sh.

use babble::oarbf::Query;
use babble::Signal;
use babble_robots::scenario::Scenario;
use babble_sim::assoc::{in_branch, learn};
use k::nalgebra::{Translation3, Vector3};
use k::prelude::*;

mod common;
use common::{dist, pct, rmse, us_per_query};

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "sim/scenarios/planar10-oarbf.toml".into());
    let sc = Scenario::load(std::path::Path::new(&path)).expect("scenario");
    let babble_robots::robot::Robot::Planar(arm) = &sc.robot else {
        panic!("a planar scenario, please")
    };
    let a = learn(&sc, Signal::Random, 0, 0, &mut Vec::new(), &mut |_, _| {});
    let net = a.net();
    let cfg = sc.oarbf.as_ref().expect("an [oarbf] scenario");
    let homes: Vec<&[f64]> = a.branches().iter().map(|b| b.q_home.as_slice()).collect();
    let goals: Vec<&Vec<f64>> = sc.train.iter().chain(&sc.test).collect();
    let mut x = vec![0.0; 2];
    println!(
        "planar 10-link arm ({}), {} goals (train + test) from each of {} home postures; errors against the true FK (mm); µs per query in process",
        sc.name,
        goals.len(),
        homes.len()
    );
    println!(
        "{:<46} {:>8} {:>8} {:>8} {:>12} {:>7} {:>9}",
        "solver", "RMSE", "p50", "max", "consistent", "failed", "µs/query"
    );
    let row = |name: &str, errs: &[f64], consistent: usize, failed: usize, us: f64| {
        let r = rmse(errs);
        println!(
            "{:<46} {:>8.2} {:>8.2} {:>8.2} {:>8}/{:<3} {:>7} {:>9.2}",
            name,
            r,
            pct(errs, 0.5),
            pct(errs, 1.0),
            consistent,
            errs.len(),
            failed,
            us
        );
        r
    };

    // babble: OARBF through the feedback loop, from each home posture.
    let (n, m) = (net.input_dim(), net.joints());
    let mut query = Query::new(cfg.query, n + m, net.units());
    let (mut qo, mut xo) = (vec![0.0; m], vec![0.0; n]);
    let (mut errs, mut consistent) = (Vec::new(), 0);
    for (b, h) in homes.iter().enumerate() {
        for g in &goals {
            query.ik(net, g, h, &mut qo, &mut xo).unwrap();
            sc.robot.fk(&qo, &mut x);
            errs.push(dist(&x, g) * 1e3);
            consistent += usize::from(in_branch(&sc, &homes, b, &qo));
        }
    }
    let us = us_per_query(homes.len() * goals.len(), || {
        for h in &homes {
            for g in &goals {
                std::hint::black_box(query.ik(net, g, h, &mut qo, &mut xo).unwrap());
            }
        }
    });
    let oarbf_rmse_mm = row(
        &format!("babble OARBF ({} units)", net.units()),
        &errs,
        consistent,
        0,
        us,
    );

    // k: the same chain, joint by joint.
    let limits = sc.robot.limits();
    let mut nodes = Vec::new();
    for (i, [lo, hi]) in limits.iter().enumerate() {
        let offset = if i == 0 { 0.0 } else { arm.links[i - 1] };
        nodes.push(
            k::NodeBuilder::new()
                .name(&format!("j{i}"))
                .translation(Translation3::new(offset, 0.0, 0.0))
                .joint_type(k::JointType::Rotational {
                    axis: Vector3::z_axis(),
                })
                .limits(Some(k::joint::Range::new(*lo, *hi)))
                .into_node(),
        );
    }
    let tip = k::NodeBuilder::new()
        .name("tip")
        .translation(Translation3::new(*arm.links.last().unwrap(), 0.0, 0.0))
        .joint_type(k::JointType::Fixed)
        .into_node();
    nodes.push(tip);
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    let chain = k::Chain::from_root(nodes[0].clone());
    let kc = k::SerialChain::new_unchecked(chain);
    let constraints = k::Constraints {
        position_z: false,
        rotation_x: false,
        rotation_y: false,
        rotation_z: false,
        ..Default::default()
    };
    // The chain is the sim's: same FK at the home posture.
    kc.set_joint_positions_clamped(homes[0]);
    kc.update_transforms();
    sc.robot.fk(homes[0], &mut x);
    let t = kc.end_transform().translation.vector;
    assert!(
        dist(&[t.x, t.y], &x) < 1e-9,
        "k chain differs from the sim's"
    );
    for (tol_m, tries, label) in [
        (oarbf_rmse_mm * 1e-3, 100usize, "the OARBF's RMSE"),
        (1e-4, 100, "0.1 mm"),
    ] {
        let solver = k::JacobianIkSolver::new(tol_m, 1.0, 0.5, tries);
        let solve = |g: &[f64], h: &[f64]| -> (Vec<f64>, bool) {
            kc.set_joint_positions_clamped(h);
            kc.update_transforms();
            let mut target = kc.end_transform();
            target.translation.vector = Vector3::new(g[0], g[1], 0.0);
            let ok = solver
                .solve_with_constraints(&kc, &target, &constraints)
                .is_ok();
            (kc.joint_positions(), ok)
        };
        let (mut errs, mut consistent, mut failed) = (Vec::new(), 0, 0);
        for (b, h) in homes.iter().enumerate() {
            for g in &goals {
                let (q, ok) = solve(g, h);
                failed += usize::from(!ok);
                sc.robot.fk(&q, &mut x);
                errs.push(dist(&x, g) * 1e3);
                consistent += usize::from(in_branch(&sc, &homes, b, &q));
            }
        }
        let us = us_per_query(homes.len() * goals.len(), || {
            for h in &homes {
                for g in &goals {
                    std::hint::black_box(solve(g, h));
                }
            }
        });
        row(
            &format!("k JacobianIkSolver (tol {label}: {:.2} mm)", tol_m * 1e3),
            &errs,
            consistent,
            failed,
            us,
        );
    }
}
