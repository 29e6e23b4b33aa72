//! babbled as a systemd `Type=notify` service, with a stand-in for systemd:
//! the test owns the `$NOTIFY_SOCKET` datagram socket and records what the
//! daemon (a real process, with the real sim) tells the service manager.

use babble_tests::{bin, unique_prefix, workspace, Proc, TempDir};
use std::os::unix::net::UnixDatagram;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Messages received on the socket, with their arrival time.
type Log = Arc<Mutex<Vec<(Instant, String)>>>;

fn listen(sock: UnixDatagram) -> Log {
    let log: Log = Arc::default();
    let l = log.clone();
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        loop {
            match sock.recv(&mut buf) {
                Ok(n) => l.lock().unwrap().push((
                    Instant::now(),
                    String::from_utf8_lossy(&buf[..n]).into_owned(),
                )),
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(_) => return,
            }
            if Arc::strong_count(&l) == 1 {
                return; // the test is done
            }
        }
    });
    log
}

fn first(log: &Log, what: &str) -> Option<Instant> {
    log.lock()
        .unwrap()
        .iter()
        .find(|(_, m)| m.lines().any(|l| l == what))
        .map(|(t, _)| *t)
}

fn count_between(log: &Log, what: &str, from: Instant, to: Instant) -> usize {
    log.lock()
        .unwrap()
        .iter()
        .filter(|(t, m)| *t >= from && *t <= to && m.lines().any(|l| l == what))
        .count()
}

fn wait_for(log: &Log, what: &str, timeout: Duration) -> Instant {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(t) = first(log, what) {
            return t;
        }
        assert!(
            Instant::now() < deadline,
            "no {what} within {timeout:?}; got {:?}",
            log.lock().unwrap()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// babbled with `--sim` under a stand-in notify socket; the watchdog
/// interval is 300 ms.
fn start(dir: &TempDir, prefix: &str, extra: &[&str]) -> (Proc, Log) {
    let sock_path = dir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    let log = listen(sock);
    bin("babble-sim", "babble-sim");
    let d = Proc(
        Command::new(bin("babbled", "babbled"))
            .args([
                "--scenario",
                "sim/scenarios/planar10.toml",
                "--prefix",
                prefix,
                "--sim",
                "--state-dir",
            ])
            .arg(dir.path().join("state"))
            .args(extra)
            .env("NOTIFY_SOCKET", &sock_path)
            .env("WATCHDOG_USEC", "300000")
            .env("RUST_LOG", "warn")
            .current_dir(workspace())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    (d, log)
}

#[test]
fn ready_then_periodic_watchdog_then_stopping_on_sigterm() {
    let dir = TempDir::new("notify");
    let prefix = unique_prefix("notify");
    let (d, log) = start(&dir, &prefix, &["--lockstep"]);
    let ready = wait_for(&log, "READY=1", Duration::from_secs(60));
    // Nothing but READY comes first, and it carries a STATUS line.
    {
        let l = log.lock().unwrap();
        assert!(l[0].1.starts_with("READY=1\nSTATUS=learning"), "{l:?}");
    }
    // The services are up when READY arrives: a client finds the daemon.
    let c = babble_tests::client::Client::new(&prefix);
    assert!(c.status_where(Duration::from_secs(5), |_| true).is_some());
    std::thread::sleep(Duration::from_secs(3));
    let pets = count_between(&log, "WATCHDOG=1", ready, Instant::now());
    // 3 s at one look per 75 ms: about 40; at least one per 300 ms interval.
    assert!(pets >= 10, "{pets} WATCHDOG=1 in 3 s");
    assert_eq!(first(&log, "STOPPING=1"), None);
    let sent_term = Instant::now();
    let status = d.terminate();
    assert!(status.success(), "{status:?}");
    let stopping = wait_for(&log, "STOPPING=1", Duration::from_secs(2));
    assert!(stopping >= sent_term);
    // Nothing after STOPPING=1.
    let l = log.lock().unwrap();
    assert!(l.last().unwrap().1.contains("STOPPING=1"), "{l:?}");
}

#[test]
fn a_stalled_control_loop_stops_the_watchdog() {
    let dir = TempDir::new("stall");
    let prefix = unique_prefix("stall");
    // Real-time mode: the loop thread stalls while the learner thread keeps
    // cycling, so the watchdog must look at the loop itself.
    let (d, log) = start(
        &dir,
        &prefix,
        &["--rate-hz", "100", "--fault-stall-after-s", "4"],
    );
    let ready = wait_for(&log, "READY=1", Duration::from_secs(60));
    let started = Instant::now();
    std::thread::sleep(Duration::from_millis(1500));
    let before = count_between(&log, "WATCHDOG=1", ready, Instant::now());
    assert!(before >= 4, "{before} WATCHDOG=1 before the stall");
    // The stall starts at most 4 s after READY; allow one watchdog interval
    // for the last pet, then watch 2 s (more than 6 intervals) of silence.
    let quiet_from = started + Duration::from_millis(4000 + 300);
    let now = Instant::now();
    if quiet_from > now {
        std::thread::sleep(quiet_from - now);
    }
    std::thread::sleep(Duration::from_secs(2));
    let after = count_between(&log, "WATCHDOG=1", quiet_from, Instant::now());
    assert_eq!(after, 0, "the watchdog was petted during the stall");
    // The daemon still shuts down on request and says so.
    assert!(d.terminate().success());
    wait_for(&log, "STOPPING=1", Duration::from_secs(2));
}
