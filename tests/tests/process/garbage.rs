//! Arbitrary bit patterns on every service babbled listens to, from another
//! process, while it learns: it refuses them and keeps working.

use babble_protocol::{answer, verdict};
use babble_tests::client::Client;
use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use std::process::{Command, Stdio};
use std::time::Duration;

#[test]
fn garbage_on_every_service_is_refused_and_the_daemon_keeps_learning() {
    let dir = TempDir::new("garbage");
    let prefix = unique_prefix("garbage");
    let log = dir.path().join("daemon.log");
    bin("babble-sim", "babble-sim");
    let d = Proc(
        Command::new(bin("babbled", "babbled"))
            .args([
                "--scenario",
                "sim/scenarios/planar10.toml",
                "--prefix",
                &prefix,
            ])
            .args([
                "--lockstep",
                "--sim",
                "--log-fsync-every",
                "100",
                "--state-dir",
            ])
            .arg(dir.path().join("state"))
            .current_dir(workspace())
            .env("RUST_LOG", "warn")
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    let before = c
        .status_where(Duration::from_secs(30), |s| s.epoch >= 1)
        .expect("no first epoch");
    let out = Command::new(bin("babble-tests", "garbage"))
        .args([&prefix, "5", "2026"])
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    assert!(out.status.success());
    let report = String::from_utf8_lossy(&out.stdout).to_string();
    let count = |k: &str| -> u64 {
        let at = report.find(&format!("{k} ")).unwrap() + k.len() + 1;
        report[at..].split(' ').next().unwrap().parse().unwrap()
    };
    for k in ["state", "demo_observed", "ik", "fk", "demo", "control"] {
        assert!(count(k) > 500, "{k}: {report}");
    }
    // Still learning, still answering, still sane.
    let after = c
        .status_where(Duration::from_secs(10), |s| {
            s.samples > before.samples + 500
        })
        .expect("learning stopped under garbage");
    assert!(after.robot_connected == 1);
    let ik = c.ik(&[0.0, 0.6]).expect("no IK answer after the garbage");
    assert_eq!(ik.status, answer::OK);
    let v = c
        .demo(&[5.0, 5.0])
        .expect("no demo answer after the garbage");
    assert_eq!(v.verdict, verdict::REJECTED);
    assert!(d.terminate().success());
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(!text.contains("panicked"), "{text}");
    // Refusals are rate-limited: thousands of bad messages, a few log lines.
    assert!(
        text.lines().count() < 100,
        "{} log lines",
        text.lines().count()
    );
}
