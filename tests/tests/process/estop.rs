//! A robot that reports an e-stop (flags::ESTOP in its states) puts babbled
//! in `hold`: nothing is learned, real-time mode sends nothing, and it
//! resumes when the robot is released. Real processes: the sim's simulated
//! e-stop is engaged with SIGUSR1 and released with SIGUSR2.

use babble_protocol::run_mode;
use babble_tests::client::Client;
use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use std::process::{Command, Stdio};
use std::time::Duration;

fn estop_holds_and_release_resumes(lockstep: bool) {
    let tag = if lockstep { "estop-ls" } else { "estop-rt" };
    let dir = TempDir::new(tag);
    let prefix = unique_prefix(tag);
    let sim_log = dir.path().join("sim.log");
    let mut sim_cmd = Command::new(bin("babble-sim", "babble-sim"));
    sim_cmd
        .args([
            "serve",
            "--scenario",
            "sim/scenarios/planar10.toml",
            "--prefix",
            &prefix,
        ])
        .current_dir(workspace())
        .env("RUST_LOG", "info")
        .stderr(std::fs::File::create(&sim_log).unwrap());
    let mut d_cmd = Command::new(bin("babbled", "babbled"));
    d_cmd
        .args([
            "--scenario",
            "sim/scenarios/planar10.toml",
            "--prefix",
            &prefix,
        ])
        .arg("--state-dir")
        .arg(dir.path().join("state"))
        .current_dir(workspace())
        .env("RUST_LOG", "warn")
        .stderr(Stdio::null());
    if lockstep {
        sim_cmd.arg("--lockstep");
        d_cmd.args(["--lockstep", "--log-fsync-every", "100"]);
    } else {
        d_cmd.args(["--rate-hz", "200"]);
    }
    let sim = Proc(sim_cmd.spawn().unwrap());
    let d = Proc(d_cmd.spawn().unwrap());
    let c = Client::new(&prefix);
    c.status_where(Duration::from_secs(60), |s| s.samples >= 3)
        .expect("no samples");
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(sim.0.id() as i32, libc::SIGUSR1) };
    let held = c
        .status_where(Duration::from_secs(5), |s| s.mode == run_mode::HOLD)
        .expect("no hold after the e-stop");
    let reason = held.reason.as_string();
    assert!(reason.contains("e-stop"), "{reason}");
    std::thread::sleep(Duration::from_millis(300));
    let s1 = c.status_where(Duration::from_secs(2), |_| true).unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let s2 = c.status_where(Duration::from_secs(2), |_| true).unwrap();
    assert_eq!(s2.mode, run_mode::HOLD);
    assert_eq!(s1.samples, s2.samples, "learning went on during the e-stop");
    unsafe { libc::kill(sim.0.id() as i32, libc::SIGUSR2) };
    c.status_where(Duration::from_secs(30), |s| {
        s.mode == run_mode::INTRINSIC && s.samples > s2.samples + 2
    })
    .expect("did not resume after the e-stop was released");
    assert!(d.terminate().success());
    assert!(sim.terminate().success());
    let text = std::fs::read_to_string(&sim_log).unwrap();
    assert!(
        text.contains("e-stop engaged") && text.contains("e-stop released"),
        "{text}"
    );
}

#[test]
fn estop_in_real_time() {
    estop_holds_and_release_resumes(false);
}

#[test]
fn estop_in_lockstep() {
    estop_holds_and_release_resumes(true);
}
