//! babbled + babble-sim as real processes over real iceoryx2 services.

use babble_protocol::{answer, op, run_mode, verdict};
use babble_tests::client::Client;
use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::Duration;

const SCENARIO: &str = "sim/scenarios/planar10.toml";

fn daemon(prefix: &str, state: &std::path::Path, extra: &[&str]) -> Command {
    bin("babble-sim", "babble-sim"); // --sim starts it from the same directory
    let mut c = Command::new(bin("babbled", "babbled"));
    c.args([
        "--scenario",
        SCENARIO,
        "--prefix",
        prefix,
        "--lockstep",
        "--state-dir",
    ])
    .arg(state)
    .args(extra)
    .current_dir(workspace())
    .env("RUST_LOG", "warn");
    c
}

#[test]
fn lockstep_run_equals_the_offline_runner() {
    let dir = TempDir::new("eq");
    let prefix = unique_prefix("eq");
    let status = dir.path().join("status.json");
    let out = daemon(
        &prefix,
        &dir.path().join("state"),
        &[
            "--sim",
            "--max-epochs",
            "20",
            "--status-out",
            status.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    assert!(
        out.status.success(),
        "babbled failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&status).unwrap()).unwrap();
    for key in [
        "mode",
        "epoch",
        "samples",
        "val_rmse_m",
        "test_rmse_m",
        "prototypes",
        "units",
        "branch",
        "robot_connected",
        "loop",
    ] {
        assert!(s.get(key).is_some(), "status lacks {key}: {s}");
    }
    for key in [
        "rate_hz",
        "period_p50_us",
        "period_p99_us",
        "lateness_p99_us",
        "overruns",
    ] {
        assert!(s["loop"].get(key).is_some(), "status.loop lacks {key}");
    }
    assert_eq!(s["epoch"], 20);
    assert_eq!(s["samples"], 2000);

    let json = dir.path().join("runner.json");
    let r = Command::new(bin("babble-sim", "babble-sim"))
        .args([
            "experiment",
            "--scenario",
            SCENARIO,
            "--signals",
            "interest",
            "--runs",
            "1",
            "--epochs",
            "20",
            "--quiet",
            "--json",
        ])
        .arg(&json)
        .current_dir(workspace())
        .output()
        .unwrap();
    assert!(r.status.success());
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let sig = &r["signals"]["interest"];
    // Same algorithm, same seed, noise-free robot: the same numbers, exactly.
    assert_eq!(
        s["val_rmse_m"].as_f64(),
        sig["curve_val_rmse_m"][19].as_f64()
    );
    assert_eq!(
        s["test_rmse_m"].as_f64(),
        sig["curve_test_rmse_m"][19].as_f64()
    );
    assert_eq!(s["prototypes"].as_f64(), sig["prototypes_mean"].as_f64());
}

#[test]
fn queries_demos_and_control_against_a_running_daemon() {
    let dir = TempDir::new("q");
    let prefix = unique_prefix("q");
    let status_out = dir.path().join("status.json");
    let state = dir.path().join("state");
    let d = Proc(
        daemon(
            &prefix,
            &state,
            &["--sim", "--status-out", status_out.to_str().unwrap()],
        )
        .stderr(Stdio::null())
        .spawn()
        .unwrap(),
    );
    let c = Client::new(&prefix);
    let s = c
        .status_where(Duration::from_secs(30), |s| s.epoch >= 3)
        .expect("no status with epoch >= 3");
    assert_eq!(s.mode, run_mode::INTRINSIC);
    assert_eq!(s.robot_connected, 1);

    // IK for a training goal: a posture within the limits.
    let a = c.ik(&[0.0, 0.6]).expect("no IK answer");
    assert_eq!(a.status, answer::OK, "{}", a.reason.as_string());
    assert_eq!(a.joints, 10);
    assert!(a.q[..10].iter().all(|v| v.is_finite()));
    assert_eq!(a.converged, 1);
    // Refused with a reason, not garbage.
    let a = c.ik(&[5.0, 0.0]).unwrap();
    assert_eq!(a.status, answer::REJECTED);
    assert!(
        a.reason
            .as_string()
            .contains("outside the workspace bounds"),
        "{}",
        a.reason.as_string()
    );
    let a = c.ik(&[f64::NAN, 0.0]).unwrap();
    assert_eq!(a.status, answer::REJECTED);
    assert!(a.reason.as_string().contains("not finite"));
    let a = c.ik(&[0.1, 0.2, 0.3]).unwrap();
    assert_eq!(a.status, answer::REJECTED);
    let a = c.fk(&[0.0; 10]).unwrap();
    assert_eq!(a.status, answer::UNAVAILABLE);

    // Demonstrations: outside the workspace → rejected; x_home → known; far
    // outside the learned region → novel: it joins G and the extrinsic
    // phase starts (status mode "extrinsic", the transition in status).
    let v = c.demo(&[3.0, 0.0]).unwrap();
    assert_eq!(v.verdict, verdict::REJECTED);
    assert!(
        v.reason.as_string().contains("outside the workspace"),
        "{}",
        v.reason.as_string()
    );
    let v = c.demo(&[0.0, 0.6675]).unwrap();
    assert_eq!(
        v.verdict,
        verdict::KNOWN,
        "{} ({} m)",
        v.reason.as_string(),
        v.error_m
    );
    let goals_before = c.control(op::LIST_GOALS, &[]).unwrap().reason.as_string();
    let v = c.demo(&[0.95, 0.1]).unwrap();
    assert_eq!(
        v.verdict,
        verdict::NOVEL,
        "{} ({} m)",
        v.reason.as_string(),
        v.error_m
    );
    assert!(
        v.nd > 0.0 && v.nnd > 0.0 && v.nnd <= 1.0,
        "ND {} NND {}",
        v.nd,
        v.nnd
    );
    // The verdict names the strategy after the demo: the novel goal
    // started the extrinsic phase.
    assert!(
        v.reason.as_string().contains("strategy extrinsic"),
        "{}",
        v.reason.as_string()
    );
    let goals_after = c.control(op::LIST_GOALS, &[]).unwrap().reason.as_string();
    assert_eq!(
        (goals_before.as_str(), goals_after.as_str()),
        ("33 goals", "34 goals")
    );
    // Status reports the transition (published with the verdict). In
    // lockstep an epoch takes ~35 ms: a client starved for a few epochs
    // (2 busy cores in CI) may find the 4-message status buffer already
    // holding the phase's next event, which can only follow an entry.
    const PHASE_EVENTS: [&str; 6] = [
        "extrinsic phase entered",
        "extrinsic phase done",
        "extrinsic episode stopped",
        "switched back to intrinsic",
        "extrinsic phase resumed",
        "episode over",
    ];
    let s = c
        .status_where(Duration::from_secs(5), |s| {
            let e = s.strategy_event.as_string();
            PHASE_EVENTS.iter().any(|p| e.contains(p))
        })
        .expect("no strategy transition in status");
    if s.strategy_event.as_string().contains(PHASE_EVENTS[0]) {
        assert_eq!(
            s.mode,
            run_mode::EXTRINSIC,
            "{}",
            s.strategy_event.as_string()
        );
    }

    // Control.
    assert_eq!(c.control(op::PAUSE, &[]).unwrap().status, answer::OK);
    let p = c
        .status_where(Duration::from_secs(5), |s| s.mode == run_mode::PAUSED)
        .expect("no paused status");
    std::thread::sleep(Duration::from_millis(400));
    let still = c
        .status_where(Duration::from_secs(5), |s| s.mode == run_mode::PAUSED)
        .unwrap();
    assert_eq!(p.samples, still.samples, "learning went on while paused");
    assert_eq!(c.control(op::RESUME, &[]).unwrap().status, answer::OK);
    c.status_where(Duration::from_secs(5), |s| {
        s.mode != run_mode::PAUSED && s.samples > p.samples
    })
    .expect("did not resume");
    let a = c.control(op::SAVE, &[]).unwrap();
    let reason = a.reason.as_string();
    assert_eq!(a.status, answer::OK, "{reason}");
    let saved = reason.strip_prefix("saved ").expect(&reason);
    assert!(std::path::Path::new(saved).starts_with(&state), "{reason}");
    assert!(std::path::Path::new(saved).exists(), "{reason}");

    // SIGTERM: a clean stop with the final status written.
    let code = d.terminate();
    assert!(code.success(), "babbled exited with {code:?}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&status_out).unwrap()).unwrap();
    assert_eq!(s["mode"], "stopped");
    assert!(s["last_demo"].as_str().unwrap().contains("novel"));
}

#[test]
fn no_robot_is_a_clear_error() {
    let dir = TempDir::new("norobot");
    let out = daemon(
        &unique_prefix("norobot"),
        dir.path(),
        &["--connect-timeout-s", "0.5"],
    )
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no robot answered") && err.contains("--sim"),
        "{err}"
    );
}

#[test]
fn a_corrupt_checkpoint_is_refused_by_name() {
    let dir = TempDir::new("corrupt");
    std::fs::write(
        dir.path().join("learner.bin"),
        b"BABBLE\0\x01 but then garbage",
    )
    .unwrap();
    let out = daemon(
        &unique_prefix("corrupt"),
        dir.path(),
        &["--sim", "--max-epochs", "1"],
    )
    .output()
    .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("learner.bin") && err.contains("move the directory aside"),
        "{err}"
    );
}

#[test]
fn observed_demonstrations_are_judged_like_client_demos() {
    let dir = TempDir::new("obs");
    let prefix = unique_prefix("obs");
    // planar10 plus a demonstration schedule played by the sim (the robot's
    // perception of a human): one far outside the learned region, one
    // outside the workspace bounds.
    let base = std::fs::read_to_string(workspace().join(SCENARIO)).unwrap();
    let scenario = dir.path().join("demo.toml");
    std::fs::write(&scenario, format!("{base}\n[[demos]]\ngoal = [0.95, 0.1]\nepoch = 3\n\n[[demos]]\ngoal = [3.0, 0.0]\nepoch = 4\n")).unwrap();
    let log = dir.path().join("daemon.log");
    bin("babble-sim", "babble-sim");
    let d = Proc(
        Command::new(bin("babbled", "babbled"))
            .arg("--scenario")
            .arg(&scenario)
            .args(["--prefix", &prefix, "--lockstep", "--sim", "--state-dir"])
            .arg(dir.path().join("state"))
            .current_dir(workspace())
            .env("RUST_LOG", "info")
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    c.status_where(Duration::from_secs(60), |s| {
        s.last_demo.as_string().contains("rejected")
    })
    .expect("the out-of-bounds demonstration was not judged");
    let goals = c.control(op::LIST_GOALS, &[]).unwrap().reason.as_string();
    assert_eq!(
        goals, "34 goals",
        "the novel demonstration should have joined G"
    );
    assert!(d.terminate().success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("[0.9500, 0.1000] m: novel"), "{text}");
    assert!(text.contains("extrinsic phase entered"), "{text}");
    assert!(text.contains("outside the workspace bounds"), "{text}");
}
