//! An arm that does not settle on its targets teaches babbled nothing:
//! each unsettled movement is counted (the arm made it) and tried again,
//! never learned from; after three tries babbled holds and says which joint
//! is how far off; a restart replays the counted tries from the log; once
//! the arm settles again, `resume` learns on. Real processes: babble-sim's
//! joint 0 stops 0.05 rad short of every target (`--fault-sag-rad`) for a
//! while, then no longer.

use babble_protocol::{movement, op, run_mode};
use babble_tests::client::Client;
use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SCENARIO: &str = "sim/scenarios/planar10.toml";

fn babbled(prefix: &str, state: &Path) -> Proc {
    Proc(
        Command::new(bin("babbled", "babbled"))
            .args(["--scenario", SCENARIO, "--prefix", prefix])
            .args(["--rate-hz", "200", "--settle-timeout-s", "0.3"])
            .arg("--state-dir")
            .arg(state)
            .current_dir(workspace())
            .env("RUST_LOG", "warn")
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn wait_for_line(log: &Path, line: &str, timeout: Duration) {
    let t0 = Instant::now();
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.contains(line) {
            return;
        }
        assert!(
            t0.elapsed() < timeout,
            "no {line:?} in {}:\n{text}",
            log.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn an_arm_that_never_settles_teaches_nothing_and_holds() {
    let dir = TempDir::new("unsettled");
    let prefix = unique_prefix("unsettled");
    let state = dir.path().join("state");
    let sim_log = dir.path().join("sim.log");
    let sim = Proc(
        Command::new(bin("babble-sim", "babble-sim"))
            .args(["serve", "--scenario", SCENARIO, "--prefix", &prefix])
            .args(["--fault-sag-rad", "0.05", "--fault-sag-s", "12"])
            .current_dir(workspace())
            .env("RUST_LOG", "info")
            .stderr(std::fs::File::create(&sim_log).unwrap())
            .spawn()
            .unwrap(),
    );
    let c = Client::new(&prefix);
    let d = babbled(&prefix, &state);
    let held = c
        .status_where(Duration::from_secs(30), |s| s.mode == run_mode::HOLD)
        .expect("babbled did not hold on an arm that never settles");
    let reason = held.reason.as_string();
    assert!(
        reason.contains("did not settle")
            && reason.contains("3 tries")
            && reason.contains("joint 0"),
        "{reason}"
    );
    // Nothing learned; the three tries of the first training command counted.
    assert_eq!(held.samples, 0, "learned from an unsettled movement");
    assert_eq!(
        held.movements[movement::TRAINING],
        3,
        "{:?}",
        held.movements
    );
    assert_eq!(
        held.movements.iter().sum::<u64>(),
        3,
        "{:?}",
        held.movements
    );
    assert!(held.robot_time_s > 0.0);

    // A crash: the restarted daemon replays the counted tries from the log
    // and tries three more while the joint still sags.
    let mut d = d;
    d.0.kill().unwrap(); // SIGKILL
    d.0.wait().unwrap();
    let d = babbled(&prefix, &state);
    let held = c
        .status_where(Duration::from_secs(30), |s| {
            s.mode == run_mode::HOLD && s.movements[movement::TRAINING] >= 6
        })
        .expect("no hold after the restart");
    assert_eq!(held.samples, 0, "learned from an unsettled movement");
    assert_eq!(
        held.movements.iter().sum::<u64>(),
        6,
        "{:?}",
        held.movements
    );
    std::thread::sleep(Duration::from_millis(500));
    let still = c.status_where(Duration::from_secs(2), |_| true).unwrap();
    assert_eq!((still.mode, still.samples), (run_mode::HOLD, 0));

    // The arm settles again; resume learns on.
    wait_for_line(&sim_log, "joint 0 no longer sags", Duration::from_secs(30));
    let a = c.control(op::RESUME, &[]).expect("no answer to resume");
    assert_eq!(a.status, babble_protocol::answer::OK);
    c.status_where(Duration::from_secs(30), |s| {
        s.mode == run_mode::INTRINSIC && s.samples >= 5
    })
    .expect("did not learn after resume");
    assert!(d.terminate().success());
    assert!(sim.terminate().success());
}
