//! The IPC removers never remove anything live: a creator of services on
//! one prefix runs next to a cleaner on another (tests/src/bin/ipc-race.rs)
//! for `BABBLE_RACE_SECS` seconds (40 by default; longer, up to 6 ×, until
//! each side has done the least work asserted below). The creator makes a
//! node, babble's three kinds of service and a port of each thousands of
//! times and passes a message through each, fresh ones and a set kept from
//! the start; the cleaner keeps SIGKILLing its own creators at random
//! moments and runs every remover babble has (iceoryx2's dead-node
//! clean-up, unfinished shared memory, service repair, node leftovers,
//! unregistered listener files) as fast as it can. One lost object on the
//! creator's side fails a message or a creation, and the creator exits 1.

use babble_tests::{bin, unique_prefix};
use std::process::{Command, Stdio};

fn field(out: &str, name: &str) -> u64 {
    out.split_whitespace()
        .skip_while(|w| *w != name)
        .nth(1)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no {name} in {out:?}"))
}

#[test]
fn a_cleaner_on_another_prefix_never_removes_a_live_creators_services() {
    let secs: u64 = std::env::var("BABBLE_RACE_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    let exe = bin("babble-tests", "ipc-race");
    let (a, b) = (unique_prefix("race-live"), unique_prefix("race-clean"));
    let creator = Command::new(&exe)
        .args(["create", &a, &secs.to_string()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let cleaner = Command::new(&exe)
        .args(["clean", &b, &secs.to_string(), "7"])
        .env("RUST_LOG", "error")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (c, k) = (
        creator.wait_with_output().unwrap(),
        cleaner.wait_with_output().unwrap(),
    );
    let (cout, kout) = (
        String::from_utf8_lossy(&c.stdout).into_owned(),
        String::from_utf8_lossy(&k.stdout).into_owned(),
    );
    eprintln!("creator: {cout}cleaner: {kout}");
    assert!(
        c.status.success(),
        "the creator lost something: {}",
        String::from_utf8_lossy(&c.stderr)
    );
    assert!(
        k.status.success(),
        "the cleaner failed: {}",
        String::from_utf8_lossy(&k.stderr)
    );
    let (iterations, passes, kills) = (
        field(&cout, "iterations"),
        field(&kout, "passes"),
        field(&kout, "kills"),
    );
    assert!(iterations >= 1000, "only {iterations} creations");
    assert!(passes >= 1000, "only {passes} cleaner passes");
    assert!(kills >= 100, "only {kills} creators killed");
    // Nothing of either prefix is left: the creator removes its own, the
    // cleaner's last pass what its last killed child left.
    let g = &iceoryx2::config::Config::global_config().global;
    let dir = std::path::PathBuf::from(g.root_path().to_string()).join("services");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            std::fs::read_to_string(e.path())
                .is_ok_and(|t| t.contains(&format!("\"{a}/")) || t.contains(&format!("\"{b}/")))
        })
        .map(|e| e.path())
        .collect();
    assert!(left.is_empty(), "services left behind: {left:?}");
}
