//! babbled's real-time mode against the real-time sim (real processes).
//! Functional checks only; timing figures come from bench/loop.sh.

use babble_protocol::{answer, run_mode};
use babble_tests::client::Client;
use babble_tests::{bin, node_entries_of, unique_prefix, workspace, Proc, TempDir};
use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// planar10.toml's joint limits as its file writes them (rad), which are
/// not π and π/2 to the bit.
#[allow(clippy::approx_constant)]
const BASE_LIMIT: f64 = 3.1416;
#[allow(clippy::approx_constant)]
const JOINT_LIMIT: f64 = 1.5708;

#[test]
fn realtime_loop_learns_and_allocates_nothing() {
    let dir = TempDir::new("rt");
    let prefix = unique_prefix("rt");
    let status_out = dir.path().join("status.json");
    bin("babble-sim", "babble-sim");
    let d = Proc(
        Command::new(bin("babbled", "babbled"))
            .args([
                "--scenario",
                "sim/scenarios/planar10.toml",
                "--prefix",
                &prefix,
                "--rate-hz",
                "200",
                // Wake 200 µs early and poll the clock to each deadline
                // (the loop must still learn and allocate nothing).
                "--loop-spin-us",
                "200",
                "--sim",
                "--state-dir",
            ])
            .arg(dir.path().join("state"))
            .arg("--status-out")
            .arg(&status_out)
            .current_dir(workspace())
            .env("RUST_LOG", "warn")
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    // Samples arrive once the arm has moved to and settled on each target.
    let s = c
        .status_where(Duration::from_secs(60), |s| s.samples >= 10)
        .expect("no samples learned in real-time mode");
    assert_eq!(s.mode, run_mode::INTRINSIC);
    assert_eq!(s.rate_hz, 200.0);
    // Queries are served while the loop runs.
    let a = c.ik(&[0.0, 0.6]).unwrap();
    assert_eq!(a.status, answer::OK);
    std::thread::sleep(Duration::from_secs(2));
    assert!(d.terminate().success());
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&status_out).unwrap()).unwrap();
    let lp = &j["loop"];
    assert!(lp["ticks"].as_u64().unwrap() > 400, "{lp}");
    assert_eq!(
        lp["allocations_after_warmup"], 0,
        "the control loop allocated: {lp}"
    );
    assert!(j["samples"].as_u64().unwrap() >= 10);
    // The commanded postures stayed within the joint limits.
    let q: Vec<f64> = j["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(
        q[0].abs() <= BASE_LIMIT && q[1..].iter().all(|v| v.abs() <= JOINT_LIMIT),
        "{q:?}"
    );
}

#[test]
fn a_killed_robot_means_hold_and_a_restarted_one_resumes() {
    let dir = TempDir::new("hold");
    let prefix = unique_prefix("hold");
    let sim = || {
        Proc(
            Command::new(bin("babble-sim", "babble-sim"))
                .args([
                    "serve",
                    "--scenario",
                    "sim/scenarios/planar10.toml",
                    "--prefix",
                    &prefix,
                ])
                .current_dir(workspace())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        )
    };
    let mut robot = sim();
    let log = dir.path().join("daemon.log");
    let d = Proc(
        Command::new(bin("babbled", "babbled"))
            .args([
                "--scenario",
                "sim/scenarios/planar10.toml",
                "--prefix",
                &prefix,
                "--rate-hz",
                "200",
                "--state-dir",
            ])
            .arg(dir.path().join("state"))
            .current_dir(workspace())
            .env("RUST_LOG", "info")
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    let s = c
        .status_where(Duration::from_secs(60), |s| s.samples >= 3)
        .expect("no samples");
    assert_eq!(s.mode, run_mode::INTRINSIC);
    let dead = robot.0.id();
    robot.0.kill().unwrap(); // SIGKILL: no goodbye
    robot.0.wait().unwrap();
    let h = c
        .status_where(Duration::from_secs(10), |s| s.mode == run_mode::HOLD)
        .expect("no hold after the robot died");
    assert_eq!(h.robot_connected, 0);
    assert!(
        h.reason.as_string().contains("robot silent"),
        "{}",
        h.reason.as_string()
    );
    std::thread::sleep(Duration::from_millis(500));
    let still = c
        .status_where(Duration::from_secs(5), |s| s.mode == run_mode::HOLD)
        .unwrap();
    // The dead sim's node is removed. The daemon does it when the robot
    // falls silent; another test's process creating its node may do it
    // first (iceoryx2's dead-node cleanup is machine-wide), so what is
    // checked is that it is gone, not who removed it.
    let gone = Instant::now() + Duration::from_secs(2);
    while !node_entries_of(&[dead]).is_empty() && Instant::now() < gone {
        std::thread::sleep(Duration::from_millis(20));
    }
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        node_entries_of(&[dead]).is_empty(),
        "the dead sim {dead} left {:?}\n{text}",
        node_entries_of(&[dead])
    );
    assert!(
        still.samples <= h.samples + 1,
        "learning went on without a robot"
    );
    robot = sim();
    c.status_where(Duration::from_secs(60), |s| {
        s.mode == run_mode::INTRINSIC && s.samples > still.samples + 2
    })
    .expect("did not resume with the restarted robot");
    assert!(d.terminate().success());
    drop(robot);
}
