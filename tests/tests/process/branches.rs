//! Solution branches and the OARBF in the daemon: a real babbled +
//! babble-sim (lockstep) on the 10-DoF planar arm with two scheduled home
//! postures, operated through babblectl: the schedule starts the second
//! branch, IK through the OARBF feedback loop stays in the branch it starts
//! from, FK answers, `home set` switches to an existing branch and starts a
//! new one, bad requests are refused with a reason, and everything survives
//! a restart.

use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const SCENARIO: &str = "tests/scenarios/planar10-branches.toml";
const DOWN: &str = "-0.942478,-0.232711,-0.232711,-0.232711,-0.232711,-0.232711,-0.232711,-0.232711,-0.232711,-0.232711";

use babble_tests::{babblectl as ctl, babblectl_json as json};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn daemon(prefix: &str, state: &Path) -> Proc {
    Proc(
        Command::new(bin("babbled", "babbled"))
            .args([
                "--scenario",
                SCENARIO,
                "--prefix",
                prefix,
                "--lockstep",
                "--sim",
            ])
            .arg("--state-dir")
            .arg(state)
            .current_dir(workspace())
            .env("RUST_LOG", "warn")
            .spawn()
            .unwrap(),
    )
}

/// Polls `babblectl status` until `done` holds (60 s at most).
fn wait_status(prefix: &str, what: &str, done: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let o = ctl(prefix, &["--json", "status"]);
        if o.status.success() {
            let s: Value = serde_json::from_slice(&o.stdout).unwrap();
            if done(&s) {
                return s;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}: {s}"
            );
        } else {
            assert!(
                Instant::now() < deadline,
                "timed out waiting for {what}: {}",
                stderr(&o)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The planar arm's true forward kinematics (10 links of 0.1 m).
fn planar_fk(q: &[f64]) -> [f64; 2] {
    let (mut a, mut p) = (0.0, [0.0, 0.0]);
    for v in q {
        a += v;
        p[0] += 0.1 * f64::cos(a);
        p[1] += 0.1 * f64::sin(a);
    }
    p
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn branch_names(prefix: &str) -> (Vec<String>, u64) {
    let l = json(prefix, &["home", "list"]);
    let names = l["branches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap().to_string())
        .collect();
    (names, l["active"].as_u64().unwrap())
}

#[test]
fn branches_oarbf_queries_and_home_switching() {
    let dir = TempDir::new("branches");
    let state = dir.path().join("state");
    let prefix = unique_prefix("branches");
    bin("babble-sim", "babble-sim");
    let d = daemon(&prefix, &state);

    // The schedule: curvature-down for 100 epochs, then curvature-up.
    let s = wait_status(&prefix, "the second branch and 200 epochs", |s| {
        s["branch"] == 1 && s["epoch"].as_u64().unwrap() >= 200
    });
    assert!(
        s["units"].as_u64().unwrap() > s["prototypes"].as_u64().unwrap(),
        "the net holds both branches' units: {s}"
    );
    assert_eq!(
        branch_names(&prefix),
        (vec!["curvature-down".into(), "curvature-up".into()], 1)
    );
    assert_eq!(json(&prefix, &["pause"])["status"], "ok");

    // IK through the OARBF from each branch's home posture: answers stay in
    // that branch (sign of the curvature), reach the target, and carry the
    // net's predicted position; the branch LLMs answer too.
    let goals = [
        [-0.6, -0.4],
        [-0.45, 0.0],
        [-0.3, 0.4],
        [-0.45, -0.4],
        [-0.6, 0.2],
        [-0.3, -0.2],
        [-0.45, 0.4],
    ];
    for (index, branch, sign) in [(0, "curvature-down", -1.0), (1, "curvature-up", 1.0)] {
        for solver in ["oarbf", "llm"] {
            let (mut errs, mut fk_errs, mut pred_errs, mut inside) =
                (Vec::new(), Vec::new(), Vec::new(), 0);
            for g in goals {
                let (x0, x1) = (g[0].to_string(), g[1].to_string());
                let a = json(
                    &prefix,
                    &["ik", "--solver", solver, "--branch", branch, "--", &x0, &x1],
                );
                assert_eq!(a["status"], "ok", "{a}");
                assert_eq!(a["solver"], solver, "{a}");
                let q = floats(&a["q"]);
                assert_eq!(q.len(), 10);
                let x = planar_fk(&q);
                errs.push(((x[0] - g[0]).powi(2) + (x[1] - g[1]).powi(2)).sqrt());
                if q[1..].iter().sum::<f64>().signum() == sign {
                    inside += 1;
                }
                if solver == "oarbf" {
                    assert_eq!(a["converged"], true, "{a}");
                    let p = floats(&a["x"]);
                    pred_errs.push(((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt());
                    // FK of the answer through the feedback loop.
                    let mut args = vec!["fk".to_string(), "--".to_string()];
                    args.extend(q.iter().map(|v| v.to_string()));
                    let args: Vec<&str> = args.iter().map(String::as_str).collect();
                    let f = json(&prefix, &args);
                    assert_eq!(f["solver"], "oarbf", "{f}");
                    let p = floats(&f["x"]);
                    fk_errs.push(((p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2)).sqrt());
                } else {
                    assert_eq!(a["branch"], index, "{a}");
                }
            }
            assert!(
                inside >= goals.len() - 1,
                "{branch}/{solver}: {inside} of {} answers in the branch",
                goals.len()
            );
            let e = median(errs.clone());
            assert!(
                e < 0.04,
                "{branch}/{solver}: median IK error {e} m ({errs:?})"
            );
            if solver == "oarbf" {
                // The net's own prediction of where its answer lands.
                let p = median(pred_errs.clone());
                assert!(
                    p < 0.03,
                    "{branch}: predicted x off by {p} m ({pred_errs:?})"
                );
                // FK of the answer as babbled serves it (the state in which
                // the net reproduces the posture; docs/results/table-5.3.1.md "FK"): the plain
                // loop from the nearest unit's position gave 110–220 mm.
                let f = median(fk_errs.clone());
                assert!(f < 0.03, "{branch}: median FK error {f} m ({fk_errs:?})");
            }
        }
    }
    // Tracked IK (the target moved from the home's position in 20 steps):
    // every answer stays in the branch it starts from.
    for (branch, sign) in [("curvature-down", -1.0), ("curvature-up", 1.0)] {
        let mut errs = Vec::new();
        for g in goals {
            let (x0, x1) = (g[0].to_string(), g[1].to_string());
            let a = json(
                &prefix,
                &["ik", "--branch", branch, "--track", "20", "--", &x0, &x1],
            );
            assert_eq!(a["solver"], "oarbf", "{a}");
            let q = floats(&a["q"]);
            assert_eq!(
                q[1..].iter().sum::<f64>().signum(),
                sign,
                "{branch}: tracked answer for {g:?} left the branch: {a}"
            );
            assert!(a["iterations"].as_u64().unwrap() >= 20, "{a}");
            let x = planar_fk(&q);
            errs.push(((x[0] - g[0]).powi(2) + (x[1] - g[1]).powi(2)).sqrt());
        }
        let e = median(errs.clone());
        assert!(
            e < 0.04,
            "{branch}/tracked: median IK error {e} m ({errs:?})"
        );
    }
    // Tracking is for the OARBF's loop: with the LLM it is a usage error.
    let o = ctl(
        &prefix,
        &[
            "ik", "--solver", "llm", "--track", "5", "--", "-0.45", "0.0",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = ctl(&prefix, &["ik", "--track", "100000", "--", "-0.45", "0.0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));

    // Unknown branch names and indices are refused with the list.
    let o = ctl(&prefix, &["ik", "--branch", "nope", "--", "-0.45", "0.0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("curvature-up"), "{}", stderr(&o));
    let o = ctl(&prefix, &["ik", "--branch", "7", "--", "-0.45", "0.0"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no branch 7"), "{}", stderr(&o));
    assert_eq!(json(&prefix, &["resume"])["status"], "ok");

    // Back to the first branch by its posture (no name), at the epoch end.
    let a = json(&prefix, &["home", "set", DOWN]);
    assert!(
        a["reason"]
            .as_str()
            .unwrap()
            .contains("switching to branch 0"),
        "{a}"
    );
    wait_status(&prefix, "branch 0", |s| s["branch"] == 0);
    // A new branch: the arm goes to its home posture, then explores.
    let side = "0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3,0.3";
    let a = json(&prefix, &["home", "set", side, "--name", "side"]);
    assert!(
        a["reason"].as_str().unwrap().contains("new branch 2"),
        "{a}"
    );
    let s = wait_status(&prefix, "branch 2", |s| s["branch"] == 2);
    assert!(
        s["strategy_event"].as_str().unwrap().contains("side"),
        "{s}"
    );
    let (names, active) = branch_names(&prefix);
    assert_eq!((names.len(), active), (3, 2), "{names:?}");
    // A name that exists with another posture: refused, exit 1.
    let o = ctl(&prefix, &["home", "set", DOWN, "--name", "side"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another home posture"),
        "{}",
        stderr(&o)
    );
    // Bad names and postures: exit 2, nothing sent.
    let o = ctl(&prefix, &["home", "set", side, "--name", "a b"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = ctl(&prefix, &["home", "set", "0.3,0.3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // Outside the joint limits: the daemon refuses (exit 1).
    let o = ctl(&prefix, &["home", "set", "0,3,0,0,0,0,0,0,0,0"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("outside its limits"), "{}", stderr(&o));

    // Restart: the branches, the active one and the net come back.
    let e = s["epoch"].as_u64().unwrap();
    wait_status(&prefix, "a few epochs of branch 2", |s| {
        s["epoch"].as_u64().unwrap() >= e + 5
    });
    let before = json(&prefix, &["status"]);
    assert!(d.terminate().success());
    let _d = daemon(&prefix, &state);
    let after = wait_status(&prefix, "the restarted daemon", |s| {
        s["robot_connected"] == true
    });
    assert_eq!(after["branch"], 2, "{after}");
    assert!(
        after["units"].as_u64().unwrap() >= before["units"].as_u64().unwrap(),
        "{before} / {after}"
    );
    assert_eq!(branch_names(&prefix).0, names);
}
