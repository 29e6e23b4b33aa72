//! The safety layer between the learner and the robot, with a broken
//! learner (hidden `--fault-learner`: a joint just beyond its limit,
//! commands ×1000, or a NaN): real
//! babbled and babble-sim processes. The sim validates every command it
//! receives on its own and counts refusals (out-of-limit or non-finite
//! commands) in its closing log line, so `refused=0` there means no unsafe
//! command ever reached the robot.

use babble_protocol::{answer, op, run_mode};
use babble_tests::client::Client;
use babble_tests::{bin, stop_sim, unique_prefix, workspace, Proc, TempDir};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

/// planar10.toml's joint limits as its file writes them (rad), which are
/// not π and π/2 to the bit.
#[allow(clippy::approx_constant)]
const BASE_LIMIT: f64 = 3.1416;
#[allow(clippy::approx_constant)]
const JOINT_LIMIT: f64 = 1.5708;

const SCENARIO: &str = "sim/scenarios/planar10.toml";

fn sim(prefix: &str, lockstep: bool, log: &Path) -> Proc {
    let mut c = Command::new(bin("babble-sim", "babble-sim"));
    c.args(["serve", "--scenario", SCENARIO, "--prefix", prefix]);
    if lockstep {
        c.arg("--lockstep");
    }
    Proc(
        c.current_dir(workspace())
            .env("RUST_LOG", "info")
            .stderr(std::fs::File::create(log).unwrap())
            .spawn()
            .unwrap(),
    )
}

fn daemon(prefix: &str, dir: &TempDir, extra: &[&str]) -> Command {
    let mut c = Command::new(bin("babbled", "babbled"));
    c.args(["--scenario", SCENARIO, "--prefix", prefix, "--state-dir"])
        .arg(dir.path().join("state"))
        .arg("--status-out")
        .arg(dir.path().join("status.json"))
        .args(extra)
        .current_dir(workspace())
        .env("RUST_LOG", "warn")
        .stderr(std::fs::File::create(dir.path().join("daemon.log")).unwrap());
    c
}

/// (commands received, refused) from the sim's closing line.
fn sim_counts(s: Proc, log: &Path) -> (u64, u64) {
    let c = stop_sim(s, log);
    (c.received, c.refused)
}

fn within_limits(j: &Value) {
    // planar10's joint limits (scenario file): ±3.1416, then ±1.5708 rad.
    for (i, v) in j["q"].as_array().unwrap().iter().enumerate() {
        let lim = if i == 0 { BASE_LIMIT } else { JOINT_LIMIT };
        let v = v.as_f64().unwrap();
        assert!((-lim..=lim).contains(&v), "joint {i}: {j}");
    }
}

#[test]
fn commands_beyond_a_limit_are_clamped_into_it_lockstep() {
    let dir = TempDir::new("safety-beyond");
    let prefix = unique_prefix("safety-beyond");
    let log = dir.path().join("sim.log");
    let s = sim(&prefix, true, &log);
    let st = daemon(
        &prefix,
        &dir,
        &[
            "--lockstep",
            "--max-epochs",
            "2",
            "--fault-learner",
            "beyond",
        ],
    )
    .status()
    .unwrap();
    assert!(
        st.success(),
        "{}",
        std::fs::read_to_string(dir.path().join("daemon.log")).unwrap()
    );
    let (received, refused) = sim_counts(s, &log);
    assert!(received > 200, "{received}");
    assert_eq!(refused, 0, "an out-of-limit command reached the robot");
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("status.json")).unwrap())
            .unwrap();
    // One clamped joint per learner command: all the sim received but the
    // start-up handshake (the home posture, sent before the learner runs).
    let clamped = j["safety_clamped"].as_u64().unwrap();
    assert!(
        clamped + 3 >= received && clamped < received,
        "{clamped} of {received}: {j}"
    );
    within_limits(&j);
}

#[test]
fn exploding_learner_output_means_hold_and_nothing_sent_lockstep() {
    let dir = TempDir::new("safety-explode");
    let prefix = unique_prefix("safety-explode");
    let log = dir.path().join("sim.log");
    let s = sim(&prefix, true, &log);
    let d = Proc(
        daemon(&prefix, &dir, &["--lockstep", "--fault-learner", "explode"])
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    let held = c
        .status_where(Duration::from_secs(30), |s| s.mode == run_mode::HOLD)
        .expect("no hold after an exploding command");
    let reason = held.reason.as_string();
    assert!(reason.contains("far beyond its limits"), "{reason}");
    assert_eq!(held.samples, 0);
    assert!(d.terminate().success());
    let (received, refused) = sim_counts(s, &log);
    assert_eq!(refused, 0, "an out-of-limit command reached the robot");
    // Only the start-up handshake (the home posture) reached the robot.
    assert!(received <= 3, "{received} commands reached the robot");
}

#[test]
fn a_nan_from_the_learner_means_hold_and_nothing_sent() {
    let dir = TempDir::new("safety-nan");
    let prefix = unique_prefix("safety-nan");
    let log = dir.path().join("sim.log");
    let s = sim(&prefix, true, &log);
    let d = Proc(
        daemon(&prefix, &dir, &["--lockstep", "--fault-learner", "nan:150"])
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    let held = c
        .status_where(Duration::from_secs(30), |s| s.mode == run_mode::HOLD)
        .expect("no hold after a NaN command");
    let reason = held.reason.as_string();
    assert!(
        reason.contains("non-finite") && reason.contains("joint 0"),
        "{reason}"
    );
    assert_eq!(held.samples, 150);
    // Holding, not dead: queries are answered, learning does not go on.
    assert_eq!(c.ik(&[0.0, 0.6]).unwrap().status, answer::OK);
    std::thread::sleep(Duration::from_millis(500));
    let still = c.status_where(Duration::from_secs(2), |_| true).unwrap();
    assert_eq!((still.mode, still.samples), (run_mode::HOLD, 150));
    // `resume` retries the same command: refused again.
    assert_eq!(c.control(op::RESUME, &[]).unwrap().status, answer::OK);
    let again = c
        .status_where(Duration::from_secs(5), |s| {
            s.mode == run_mode::HOLD && s.reason.as_string().contains("non-finite")
        })
        .expect("a resumed broken learner must hold again");
    assert_eq!(again.samples, 150);
    assert!(d.terminate().success());
    let (_, refused) = sim_counts(s, &log);
    assert_eq!(refused, 0, "a non-finite command reached the robot");
}

#[test]
fn commands_beyond_a_limit_are_clamped_in_real_time_too() {
    let dir = TempDir::new("safety-rt");
    let prefix = unique_prefix("safety-rt");
    let log = dir.path().join("sim.log");
    let s = sim(&prefix, false, &log);
    let d = Proc(
        daemon(
            &prefix,
            &dir,
            &["--rate-hz", "200", "--fault-learner", "beyond"],
        )
        .stdout(Stdio::null())
        .spawn()
        .unwrap(),
    );
    let c = Client::new(&prefix);
    c.status_where(Duration::from_secs(60), |s| s.samples >= 5)
        .expect("no samples in real time");
    assert!(d.terminate().success());
    let (received, refused) = sim_counts(s, &log);
    assert!(received > 100, "{received}");
    assert_eq!(refused, 0);
    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("status.json")).unwrap())
            .unwrap();
    assert!(j["safety_clamped"].as_u64().unwrap() > 0, "{j}");
    assert_eq!(j["loop"]["allocations_after_warmup"], 0, "{j}");
    within_limits(&j);
}
