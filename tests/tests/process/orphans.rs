//! A daemon that dies takes its `--sim` child with it: babbled killed with
//! SIGKILL in lockstep and in real time, its babble-sim must end within
//! 3 s, and nothing of the killed daemon's node may be left after the
//! clean-up every next start runs.

use babble_tests::client::Client;
use babble_tests::{
    alive, children, daemon_with_sim, remove_node_leftovers_of, unique_prefix, Proc, TempDir,
};
use std::process::Stdio;
use std::time::{Duration, Instant};

fn kill_daemon_and_watch_its_sim(mode: &[&str]) {
    let dir = TempDir::new("orphan");
    let prefix = unique_prefix("orphan");
    let mut d = Proc(
        daemon_with_sim(
            "sim/scenarios/planar10.toml",
            &prefix,
            &dir.path().join("state"),
        )
        .args(mode)
        .env("RUST_LOG", "warn")
        .stderr(Stdio::null())
        .spawn()
        .unwrap(),
    );
    let daemon = d.0.id();
    Client::new(&prefix)
        .status_where(Duration::from_secs(60), |s| {
            s.robot_connected != 0 && s.samples > 0
        })
        .expect("the daemon never learned from its sim");
    let sims = children(daemon);
    assert_eq!(sims.len(), 1, "babbled's children: {sims:?}");
    let sim = sims[0];
    d.0.kill().unwrap(); // SIGKILL: no clean-up of its own
    d.0.wait().unwrap();
    let deadline = Instant::now() + Duration::from_secs(3);
    while alive(sim) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let orphan = alive(sim);
    if orphan {
        // SAFETY: kill(2) on the sim this test started, so it is not left.
        unsafe { libc::kill(sim as i32, libc::SIGKILL) };
    }
    let left = remove_node_leftovers_of(&[daemon]);
    assert!(
        !orphan,
        "babble-sim {sim} outlived its killed daemon {daemon} by 3 s"
    );
    assert!(left.is_empty(), "left: {left:?}");
}

#[test]
fn a_daemon_killed_in_lockstep_takes_its_sim_with_it() {
    kill_daemon_and_watch_its_sim(&["--lockstep"]);
}

#[test]
fn a_daemon_killed_in_real_time_takes_its_sim_with_it() {
    kill_daemon_and_watch_its_sim(&[]);
}
