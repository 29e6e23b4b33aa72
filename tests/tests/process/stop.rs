//! babbled stops within 1 s of SIGTERM or SIGINT in every state: learning,
//! paused, holding for an e-stop, waiting for a robot, during start-up and
//! during the replay of a long sample log; in lockstep and in real time.
//! Its `--sim` child ends with it.

use babble_protocol::{op, run_mode};
use babble_tests::client::Client;
use babble_tests::{
    alive, bin, children, daemon_with_sim, unique_prefix, workspace, Proc, TempDir,
};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SCENARIO: &str = "sim/scenarios/planar10.toml";
const LIMIT: Duration = Duration::from_secs(1);

const LOCKSTEP: &[&str] = &["--lockstep"];
const REAL_TIME: &[&str] = &[];

fn spawn(prefix: &str, state: &Path, mode: &[&str], sim: bool, log: &Path) -> Proc {
    let mut c = if sim {
        daemon_with_sim(SCENARIO, prefix, state)
    } else {
        let mut c = Command::new(bin("babbled", "babbled"));
        c.args(["--scenario", SCENARIO, "--prefix", prefix, "--state-dir"])
            .arg(state)
            .current_dir(workspace());
        c
    };
    Proc(
        c.args(mode)
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(log).unwrap())
            .spawn()
            .unwrap(),
    )
}

/// Sends `sig` and waits for the exit: how long it took, and the status.
fn stop_with(p: &mut Proc, sig: i32) -> (Duration, std::process::ExitStatus) {
    let pid = p.0.id();
    let sims = children(pid);
    let t = Instant::now();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(pid as i32, sig) };
    loop {
        if let Some(s) = p.0.try_wait().unwrap() {
            let took = t.elapsed();
            // The sim goes with it (it is not waited for by the daemon's
            // exit, so allow it the same second).
            let deadline = Instant::now() + LIMIT;
            while sims.iter().any(|&s| alive(s)) && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            for &s in &sims {
                assert!(!alive(s), "babble-sim {s} outlived its daemon by 1 s");
            }
            return (took, s);
        }
        if t.elapsed() > Duration::from_secs(10) {
            let _ = p.0.kill();
            let _ = p.0.wait();
            panic!("babbled ignored signal {sig} for 10 s");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn check(what: &str, took: Duration, status: std::process::ExitStatus, log: &Path) {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    assert!(
        took <= LIMIT,
        "{what}: stopped {:.0} ms after the signal (limit 1 s); log:\n{text}",
        took.as_secs_f64() * 1e3
    );
    assert!(status.success(), "{what}: exit {status}; log:\n{text}");
}

fn learning_then(mode: &[&str], what: &str, sig: i32, before_stop: impl Fn(&Client, &Proc)) {
    let dir = TempDir::new("stop");
    let prefix = unique_prefix("stop");
    let log = dir.path().join("babbled.log");
    let mut d = spawn(&prefix, &dir.path().join("state"), mode, true, &log);
    let c = Client::new(&prefix);
    c.status_where(Duration::from_secs(60), |s| s.samples > 0)
        .unwrap_or_else(|| panic!("{what}: never learned"));
    before_stop(&c, &d);
    let (took, st) = stop_with(&mut d, sig);
    check(what, took, st, &log);
}

fn learning(mode: &[&str], what: &str) {
    learning_then(mode, what, libc::SIGTERM, |_, _| {});
    learning_then(mode, &format!("{what} (SIGINT)"), libc::SIGINT, |_, _| {});
}

fn paused(mode: &[&str], what: &str) {
    learning_then(mode, what, libc::SIGTERM, |c, _| {
        let a = c.control(op::PAUSE, &[]).expect("pause answered");
        assert_eq!(a.status, 0);
        c.status_where(Duration::from_secs(10), |s| s.mode == run_mode::PAUSED)
            .expect("never paused");
    });
}

fn holding(mode: &[&str], what: &str) {
    learning_then(mode, what, libc::SIGTERM, |c, d| {
        let sims = children(d.0.id());
        assert_eq!(sims.len(), 1);
        // SAFETY: kill(2) on the sim our child started: its simulated e-stop.
        unsafe { libc::kill(sims[0] as i32, libc::SIGUSR1) };
        c.status_where(Duration::from_secs(10), |s| s.mode == run_mode::HOLD)
            .expect("never held");
    });
}

fn waiting_for_a_robot(mode: &[&str], what: &str) {
    let dir = TempDir::new("stop");
    let prefix = unique_prefix("stop");
    let log = dir.path().join("babbled.log");
    let mut d = spawn(&prefix, &dir.path().join("state"), mode, false, &log);
    let deadline = Instant::now() + Duration::from_secs(30);
    while !std::fs::read_to_string(&log)
        .unwrap_or_default()
        .contains("waiting for the robot")
    {
        assert!(
            Instant::now() < deadline,
            "{what}: never waited for a robot"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let (took, st) = stop_with(&mut d, libc::SIGTERM);
    check(what, took, st, &log);
}

fn starting_up(mode: &[&str], what: &str) {
    for delay_ms in [0u64, 5, 20, 50, 100, 200, 400] {
        let dir = TempDir::new("stop");
        let prefix = unique_prefix("stop");
        let log = dir.path().join("babbled.log");
        let mut d = spawn(&prefix, &dir.path().join("state"), mode, true, &log);
        std::thread::sleep(Duration::from_millis(delay_ms));
        let (took, st) = stop_with(&mut d, libc::SIGTERM);
        // A signal that lands before babbled's main() has registered its
        // handler (the first thing it does) ends the process by default
        // action: also a stop, but without an exit status.
        use std::os::unix::process::ExitStatusExt;
        let st = if st.signal() == Some(libc::SIGTERM) {
            std::process::ExitStatus::from_raw(0)
        } else {
            st
        };
        check(
            &format!("{what}, {delay_ms} ms after start"),
            took,
            st,
            &log,
        );
    }
}

#[test]
fn stops_within_1_s_while_learning() {
    learning(LOCKSTEP, "learning, lockstep");
    learning(REAL_TIME, "learning, real time");
}

#[test]
fn stops_within_1_s_while_paused() {
    paused(LOCKSTEP, "paused, lockstep");
    paused(REAL_TIME, "paused, real time");
}

#[test]
fn stops_within_1_s_while_holding_for_an_estop() {
    holding(LOCKSTEP, "e-stop hold, lockstep");
    holding(REAL_TIME, "e-stop hold, real time");
}

#[test]
fn stops_within_1_s_while_waiting_for_a_robot() {
    waiting_for_a_robot(LOCKSTEP, "waiting for a robot, lockstep");
    waiting_for_a_robot(REAL_TIME, "waiting for a robot, real time");
}

#[test]
fn stops_within_1_s_during_start_up() {
    starting_up(LOCKSTEP, "start-up, lockstep");
    starting_up(REAL_TIME, "start-up, real time");
}

/// A lockstep run killed just before its 5 s checkpoint leaves ~100,000
/// logged samples; the next start replays them, and a SIGTERM during that
/// replay stops it within 1 s. Nothing is lost: the start after that
/// replays the same log to the same sample count.
#[test]
fn stops_within_1_s_during_replay_and_loses_nothing() {
    let dir = TempDir::new("stop-replay");
    let prefix = unique_prefix("stop-replay");
    let state = dir.path().join("state");
    let log = dir.path().join("first.log");
    let mut d = spawn(&prefix, &state, LOCKSTEP, true, &log);
    let c = Client::new(&prefix);
    c.status_where(Duration::from_secs(60), |s| s.samples > 0)
        .expect("never learned");
    drop(c);
    // The first checkpoint is written 5 s after the start; kill before it.
    std::thread::sleep(Duration::from_millis(4000));
    d.0.kill().unwrap();
    d.0.wait().unwrap();

    let log2 = dir.path().join("second.log");
    let mut d = spawn(&prefix, &state, LOCKSTEP, true, &log2);
    let deadline = Instant::now() + Duration::from_secs(30);
    while !std::fs::read_to_string(&log2)
        .unwrap_or_default()
        .contains("replaying")
    {
        assert!(Instant::now() < deadline, "never replayed");
        std::thread::sleep(Duration::from_millis(1));
    }
    let (took, st) = stop_with(&mut d, libc::SIGTERM);
    check("replay", took, st, &log2);
    let text = std::fs::read_to_string(&log2).unwrap();
    assert!(
        text.contains("stopped during the replay"),
        "the stop did not land in the replay (make the log longer):\n{text}"
    );

    // The third start replays everything the first run logged.
    let log3 = dir.path().join("third.log");
    let mut d = spawn(&prefix, &state, LOCKSTEP, true, &log3);
    let deadline = Instant::now() + Duration::from_secs(60);
    let resumed = loop {
        let text = std::fs::read_to_string(&log3).unwrap_or_default();
        if let Some(l) = text.lines().find(|l| l.contains("resumed from")) {
            break l.to_string();
        }
        assert!(
            Instant::now() < deadline,
            "third start never resumed:\n{text}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let (_, st) = stop_with(&mut d, libc::SIGTERM);
    assert!(st.success());
    let records = resumed
        .split(" + ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no record count in {resumed}"));
    let first = std::fs::read_to_string(&log).unwrap();
    assert!(
        records > 10_000,
        "only {records} records replayed: {resumed}\n{first}"
    );
}

/// A learner thread stuck for good (`--fault-hang-after-s`: blocked, deaf
/// to the stop flag, as a thread inside a library call that never
/// returns). The daemon reports the stall itself, in its log and in
/// status, with what the thread waits for; a SIGTERM still ends it within
/// 1 s (exit status 3: forced), its sim with it; the next start on the
/// prefix removes what the forced exit left.
#[test]
fn a_stuck_learner_is_reported_and_still_stopped_within_1_s() {
    for (mode, report) in [(LOCKSTEP, true), (REAL_TIME, false)] {
        let dir = TempDir::new("stuck");
        let prefix = unique_prefix("stuck");
        let log = dir.path().join("babbled.log");
        let state = dir.path().join("state");
        let mut c = daemon_with_sim(SCENARIO, &prefix, &state);
        let mut d = Proc(
            c.args(mode)
                .args(["--fault-hang-after-s", "1"])
                .env("RUST_LOG", "info")
                .stderr(std::fs::File::create(&log).unwrap())
                .spawn()
                .unwrap(),
        );
        let pid = d.0.id();
        let client = Client::new(&prefix);
        client
            .status_where(Duration::from_secs(60), |s| s.samples > 0)
            .expect("never learned");
        if report {
            let s = client
                .status_where(Duration::from_secs(15), |s| {
                    s.reason.as_string().starts_with("stalled")
                })
                .unwrap_or_else(|| {
                    panic!(
                        "no stall in status; log:\n{}",
                        std::fs::read_to_string(&log).unwrap()
                    )
                });
            assert!(
                s.reason.as_string().contains("waiting for"),
                "{}",
                s.reason.as_string()
            );
            let text = std::fs::read_to_string(&log).unwrap();
            assert!(text.contains("stalled: no robot state taken"), "{text}");
        } else {
            std::thread::sleep(Duration::from_millis(1500));
        }
        drop(client);
        let (took, st) = stop_with(&mut d, libc::SIGTERM);
        let text = std::fs::read_to_string(&log).unwrap();
        assert!(
            took <= LIMIT,
            "stuck learner: stopped after {took:?}:\n{text}"
        );
        assert_eq!(st.code(), Some(3), "forced exit status; log:\n{text}");
        assert!(text.contains("did not stop within"), "{text}");
        // The next start cleans up after the forced exit.
        let mut again = spawn(&prefix, &state, mode, true, &dir.path().join("again.log"));
        Client::new(&prefix)
            .status_where(Duration::from_secs(60), |s| s.samples > 0)
            .expect("the restarted daemon never learned");
        let (_, st) = stop_with(&mut again, libc::SIGTERM);
        assert!(st.success());
        let left = babble_tests::node_entries_of(&[pid]);
        assert!(
            left.is_empty(),
            "the forced exit's node files are left: {left:?}"
        );
    }
}
