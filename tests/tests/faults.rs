//! Faults around a daemon, for `BABBLE_FAULT_SECS` seconds (60 by default;
//! `bench/faults.sh` runs 600):
//!
//! - daemons (with `--sim`) on other prefixes start and die all the time,
//!   by SIGTERM or SIGKILL at random moments, start-up included;
//! - babblectl clients (ik, fk, status) and Python `babble.Client`s on the
//!   daemon's prefix are killed with SIGKILL mid-request (the package is
//!   installed in a fresh virtual environment, or taken from
//!   `BABBLE_PYTHON_VENV`);
//! - the daemon's robot (`babble-sim serve`) is killed with SIGKILL and
//!   restarted every few seconds.
//!
//! Throughout, the daemon under test must keep learning: its epoch count
//! grows in every 2 s window while its robot is up (from 1.5 s after a
//! restart to the next kill). At the end it answers a good query within
//! 100 ms and stops within 1 s of SIGTERM; every neighbour stopped by
//! SIGTERM did so within 1 s; no process of any of them is left; and no
//! IPC file of a dead process remains once the next node was created.

use babble_protocol::run_mode;
use babble_tests::client::Client;
use babble_tests::{
    bin, children, daemon_with_sim, node_entries_of, shm_objects_of, unique_prefix, workspace,
    Proc, Rng, TempDir,
};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const SCENARIO: &str = "sim/scenarios/planar10.toml";
const WINDOW: Duration = Duration::from_secs(2);
const GRACE_AFTER_RESTART: Duration = Duration::from_millis(1500);
const ROBOT_UP: Duration = Duration::from_secs(6);
const ROBOT_DOWN: Duration = Duration::from_millis(500);

/// A robot-up interval: (restarted at, killed at).
type UpInterval = (Instant, Option<Instant>);

fn kill(pid: u32, sig: i32) {
    // SAFETY: kill(2) on a process this test started.
    unsafe { libc::kill(pid as i32, sig) };
}

/// SIGTERM and the time to exit (10 s at most, then SIGKILL).
fn terminate(p: &mut std::process::Child) -> (Duration, Option<i32>) {
    let t = Instant::now();
    kill(p.id(), libc::SIGTERM);
    loop {
        if let Some(s) = p.try_wait().unwrap() {
            return (t.elapsed(), s.code());
        }
        if t.elapsed() > Duration::from_secs(10) {
            let _ = p.kill();
            let _ = p.wait();
            return (t.elapsed(), None);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn robot(prefix: &str) -> std::process::Child {
    Command::new(bin("babble-sim", "babble-sim"))
        .args([
            "serve",
            "--scenario",
            SCENARIO,
            "--prefix",
            prefix,
            "--lockstep",
        ])
        .current_dir(workspace())
        .env("RUST_LOG", "error")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Processes whose command line names `needle` (a prefix of this test).
fn processes_naming(needle: &str) -> Vec<(u32, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        let zombie = std::fs::read_to_string(e.path().join("stat"))
            .map(|s| {
                s.rsplit(')')
                    .next()
                    .unwrap_or("")
                    .trim_start()
                    .starts_with('Z')
            })
            .unwrap_or(true);
        if cmd.contains(needle) && !zombie {
            out.push((pid, cmd));
        }
    }
    out
}

/// The interpreter of a virtual environment with the `babble` package:
/// `BABBLE_PYTHON_VENV`'s, or a fresh one in `dir` (`BABBLE_PYTHON`, default
/// `python3`, with `venv`; pip fetches iceoryx2 and numpy from PyPI).
fn python_with_babble(dir: &std::path::Path) -> std::path::PathBuf {
    if let Some(v) = std::env::var_os("BABBLE_PYTHON_VENV") {
        return std::path::PathBuf::from(v).join("bin/python");
    }
    let python = std::env::var("BABBLE_PYTHON").unwrap_or_else(|_| "python3".into());
    let venv = dir.join("venv");
    let src = dir.join("python");
    let ok = |c: &mut Command, what: &str| {
        let out = c
            .output()
            .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
        assert!(
            out.status.success(),
            "{what} failed: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    };
    ok(
        Command::new(&python).args(["-m", "venv"]).arg(&venv),
        &format!("`{python} -m venv` (Debian: apt install python3-venv)"),
    );
    // A copy: pip's build writes beside the sources.
    ok(
        Command::new("cp")
            .arg("-r")
            .arg(workspace().join("python"))
            .arg(&src),
        "copying python/",
    );
    ok(
        Command::new(venv.join("bin/python"))
            .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .arg(&src),
        "pip install ./python",
    );
    venv.join("bin/python")
}

/// A left process's state, signals and per-thread wait channel, for the
/// failure message.
fn process_report(pid: u32) -> String {
    let proc_dir = std::path::PathBuf::from(format!("/proc/{pid}"));
    let status = std::fs::read_to_string(proc_dir.join("status")).unwrap_or_default();
    let keep = ["State", "PPid", "SigPnd", "ShdPnd", "SigBlk", "SigCgt"];
    let mut out: Vec<String> = status
        .lines()
        .filter(|l| keep.iter().any(|k| l.starts_with(&format!("{k}:"))))
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect();
    if let Ok(tasks) = std::fs::read_dir(proc_dir.join("task")) {
        for t in tasks.flatten() {
            let read = |f: &str| std::fs::read_to_string(t.path().join(f)).unwrap_or_default();
            out.push(format!(
                "thread {} {} wchan {}",
                t.file_name().to_string_lossy(),
                read("comm").trim(),
                read("wchan").trim()
            ));
        }
    }
    out.join("; ")
}

#[derive(Default)]
struct Tally {
    neighbours: AtomicU64,
    neighbour_terms: AtomicU64,
    neighbour_kills: AtomicU64,
    neighbour_forced: AtomicU64,
    neighbour_slow_stops: Mutex<Vec<String>>,
    /// The last log lines of neighbours whose stop the deadline forced.
    forced_logs: Mutex<Vec<String>>,
    neighbour_max_stop_us: AtomicU64,
    clients_killed: AtomicU64,
    python_clients_killed: AtomicU64,
    robot_restarts: AtomicU64,
    /// Every pid started (daemons, their sims, clients, robots).
    pids: Mutex<Vec<u32>>,
}

#[test]
fn the_daemon_keeps_learning_while_neighbours_clients_and_its_robot_die() {
    // Its Python clients need a virtual environment with the package.
    if !babble_tests::PYTHON_VENV.met(
        "the_daemon_keeps_learning_while_neighbours_clients_and_its_robot_die",
        std::env::var_os("BABBLE_PYTHON_VENV").is_some() || babble_tests::python_has_venv(),
    ) {
        return;
    }
    let secs: u64 = std::env::var("BABBLE_FAULT_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let dir = TempDir::new("faults");
    let python = python_with_babble(dir.path());
    let prefix = unique_prefix("faults");
    let tally = Arc::new(Tally::default());
    let done = Arc::new(AtomicBool::new(false));

    // The daemon under test and its robot (ours, so that it can be killed).
    let r = Proc(robot(&prefix));
    tally.pids.lock().unwrap().push(r.0.id());
    let log = dir.path().join("babbled.log");
    let mut d = Proc(
        Command::new(bin("babbled", "babbled"))
            .args(["--scenario", SCENARIO, "--prefix", &prefix, "--lockstep"])
            .arg("--state-dir")
            .arg(dir.path().join("state"))
            .current_dir(workspace())
            .env("RUST_LOG", "warn")
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    tally.pids.lock().unwrap().push(d.0.id());
    let monitor = Client::new(&prefix);
    monitor
        .status_where(Duration::from_secs(60), |s| s.epoch > 0)
        .expect("the daemon under test never learned");
    let start = Instant::now();
    let end = start + Duration::from_secs(secs);

    // Robot-up intervals, as (restarted at, killed at).
    let intervals: Arc<Mutex<Vec<UpInterval>>> = Arc::new(Mutex::new(vec![(Instant::now(), None)]));

    let mut threads = Vec::new();
    // Neighbours on three prefixes of their own, reused so that each start
    // also meets what the previous one there left.
    {
        let (tally, done, prefix, dir) = (
            tally.clone(),
            done.clone(),
            prefix.clone(),
            dir.path().to_path_buf(),
        );
        threads.push(std::thread::spawn(move || {
            let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
            let mut k = 0u64;
            while !done.load(Ordering::Relaxed) {
                let p = format!("{prefix}-n{}", k % 3);
                let state = dir.join(format!("n{k}"));
                let lockstep = k.is_multiple_of(2);
                let mut c = daemon_with_sim(SCENARIO, &p, &state);
                if lockstep {
                    c.arg("--lockstep");
                }
                let nlog = dir.join(format!("n{k}.log"));
                let mut child = c
                    .env("RUST_LOG", "info")
                    .stdout(Stdio::null())
                    .stderr(std::fs::File::create(&nlog).unwrap())
                    .spawn()
                    .unwrap();
                tally.neighbours.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(rng.below(1500)));
                let mut pids = vec![child.id()];
                pids.extend(children(child.id()));
                if rng.below(2) == 0 {
                    let (took, code) = terminate(&mut child);
                    tally.neighbour_terms.fetch_add(1, Ordering::Relaxed);
                    tally
                        .neighbour_max_stop_us
                        .fetch_max(took.as_micros() as u64, Ordering::Relaxed);
                    // A SIGTERM before main() registered its handler ends
                    // it by default action (no code): also a stop.
                    // Status 3: the stop deadline ended it (a stop that
                    // landed inside one of iceoryx2's own waits during
                    // start-up): still a stop, counted.
                    if code == Some(3) {
                        tally.neighbour_forced.fetch_add(1, Ordering::Relaxed);
                        let text = std::fs::read_to_string(&nlog).unwrap_or_default();
                        let lines: Vec<&str> = text.lines().collect();
                        tally.forced_logs.lock().unwrap().push(format!(
                            "neighbour {k} ({}), forced after {took:?}: {}",
                            if lockstep { "lockstep" } else { "real time" },
                            lines[lines.len().saturating_sub(6)..].join(" | ")
                        ));
                    }
                    if took > Duration::from_secs(1) || code.is_some_and(|c| c != 0 && c != 3) {
                        let text = std::fs::read_to_string(&nlog).unwrap_or_default();
                        let tail: Vec<&str> = text.lines().take(60).collect();
                        tally.neighbour_slow_stops.lock().unwrap().push(format!(
                            "neighbour {k} ({}): {took:?}, exit {code:?}; its log ends: {:?}",
                            if lockstep { "lockstep" } else { "real time" },
                            tail
                        ));
                    }
                } else {
                    let _ = child.kill();
                    let _ = child.wait();
                    tally.neighbour_kills.fetch_add(1, Ordering::Relaxed);
                }
                tally.pids.lock().unwrap().extend(pids);
                let _ = std::fs::remove_dir_all(&state);
                let _ = std::fs::remove_file(&nlog);
                k += 1;
            }
        }));
    }
    // Clients killed mid-request.
    {
        let (tally, done, prefix) = (tally.clone(), done.clone(), prefix.clone());
        threads.push(std::thread::spawn(move || {
            let mut rng = Rng(0xD1B5_4A32_D192_ED03);
            let q = ["0.1"; 10];
            let mut k = 0u64;
            while !done.load(Ordering::Relaxed) {
                let python_turn = k % 4 == 3;
                let mut child = if python_turn {
                    Command::new(&python)
                        .args([
                            "-c",
                            "import sys, babble\nc = babble.Client(sys.argv[1])\nwhile True: c.ik([0.3, 0.4]); c.status()",
                            &prefix,
                        ])
                        .stdout(Stdio::null())
                        .stderr(Stdio::null())
                        .spawn()
                        .unwrap()
                } else {
                    let mut c = Command::new(bin("babblectl", "babblectl"));
                    c.args(["--prefix", &prefix]);
                    match k % 3 {
                        0 => c.args(["ik", "0.3", "0.4"]),
                        1 => c.arg("fk").args(q),
                        _ => c.arg("status"),
                    };
                    c.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap()
                };
                let wait = if python_turn { 100 + rng.below(400) } else { rng.below(30) };
                std::thread::sleep(Duration::from_millis(wait));
                let _ = child.kill();
                let _ = child.wait();
                tally.pids.lock().unwrap().push(child.id());
                let n = if python_turn {
                    &tally.python_clients_killed
                } else {
                    &tally.clients_killed
                };
                n.fetch_add(1, Ordering::Relaxed);
                k += 1;
            }
        }));
    }
    // The robot: killed and restarted.
    let robot_thread = {
        let (tally, done, prefix, intervals) = (
            tally.clone(),
            done.clone(),
            prefix.clone(),
            intervals.clone(),
        );
        std::thread::spawn(move || {
            let mut r = r;
            loop {
                let up_until = Instant::now() + ROBOT_UP;
                while Instant::now() < up_until && !done.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(20));
                }
                if done.load(Ordering::Relaxed) {
                    return r;
                }
                let _ = r.0.kill();
                let _ = r.0.wait();
                intervals.lock().unwrap().last_mut().unwrap().1 = Some(Instant::now());
                std::thread::sleep(ROBOT_DOWN);
                r = Proc(robot(&prefix));
                tally.pids.lock().unwrap().push(r.0.id());
                tally.robot_restarts.fetch_add(1, Ordering::Relaxed);
                intervals.lock().unwrap().push((Instant::now(), None));
            }
        })
    };

    // The monitor: the daemon's epoch, every 50 ms.
    let mut epochs: Vec<(Instant, u64)> = Vec::new();
    while Instant::now() < end {
        if let Some(s) = monitor.status_where(Duration::from_millis(50), |_| true) {
            epochs.push((Instant::now(), s.epoch));
        }
    }
    done.store(true, Ordering::Relaxed);
    for t in threads {
        t.join().unwrap();
    }
    let mut r = robot_thread.join().unwrap();
    let finished = Instant::now();

    // Every whole 2 s window inside a robot-up interval.
    let epoch_at = |t: Instant| {
        epochs
            .iter()
            .take_while(|(at, _)| *at <= t)
            .last()
            .map(|e| e.1)
    };
    let (mut windows, mut stalls) = (0, Vec::new());
    for (up, down) in intervals.lock().unwrap().iter() {
        let mut w = *up + GRACE_AFTER_RESTART;
        let last = down.unwrap_or(finished);
        while w + WINDOW <= last {
            let (a, b) = (epoch_at(w), epoch_at(w + WINDOW));
            windows += 1;
            if !matches!((a, b), (Some(a), Some(b)) if b > a) {
                stalls.push(format!(
                    "window at {:.1} s: epoch {a:?} → {b:?}",
                    (w - start).as_secs_f64()
                ));
            }
            w += WINDOW;
        }
    }

    // The end: a good query within 100 ms, then the stop within 1 s.
    let st = monitor.status_where(Duration::from_secs(5), |s| s.mode != run_mode::HOLD);
    let Some(st) = st else {
        let last = monitor.status_where(Duration::from_secs(1), |_| true);
        panic!(
            "no status outside hold for 5 s at the end (last: {:?}, reason {:?}; last epochs {:?})\nlog:\n{}",
            last.map(|s| (s.mode, s.epoch)),
            last.map(|s| s.reason.as_string()),
            &epochs[epochs.len().saturating_sub(5)..].iter().map(|e| e.1).collect::<Vec<_>>(),
            std::fs::read_to_string(&log).unwrap_or_default()
        );
    };
    let t = Instant::now();
    let a = monitor.ik(&[0.3, 0.4]).expect("no IK answer at the end");
    let query = t.elapsed();
    assert_eq!(a.status, 0, "{}", a.reason.as_string());
    drop(monitor);
    let (stop, code) = terminate(&mut d.0);
    let _ = terminate(&mut r.0);
    let text = std::fs::read_to_string(&log).unwrap_or_default();

    // No process of anyone is left: a sim whose daemon was killed last
    // gets its SIGTERM from the kernel and has its own 1 s to stop.
    let gone_by = Instant::now() + Duration::from_millis(1500);
    let mut left = processes_naming(&prefix);
    while !left.is_empty() && Instant::now() < gone_by {
        std::thread::sleep(Duration::from_millis(20));
        left = processes_naming(&prefix);
    }
    let left: Vec<String> = left
        .into_iter()
        .map(|(pid, cmd)| {
            let what = process_report(pid);
            kill(pid, libc::SIGKILL);
            format!("{pid} {cmd}: {what}")
        })
        .collect();
    // The next node (its creation runs the dead-node clean-up), then what
    // iceoryx2 cannot remove itself, once a second old (node_leftovers).
    drop(Client::new(&unique_prefix("faults-after")));
    std::thread::sleep(Duration::from_millis(1200));
    drop(Client::new(&unique_prefix("faults-after")));
    let pids = tally.pids.lock().unwrap().clone();
    let nodes = node_entries_of(&pids);
    let shm = shm_objects_of(&pids);

    let slow = tally.neighbour_slow_stops.lock().unwrap().clone();
    for f in tally.forced_logs.lock().unwrap().iter() {
        eprintln!("{f}");
    }
    eprintln!(
        "fault test, {secs} s: {} neighbours ({} SIGTERM, slowest stop {:.0} ms, {} of them forced by the deadline; {} SIGKILL), \
         {} babblectl and {} Python clients killed mid-request, {} robot restarts; \
         {windows} windows of 2 s with the robot up, {} without a new epoch; final epoch {}, \
         good query in {:.2} ms, stop in {:.0} ms (exit {code:?}); {} processes left, \
         {} node entries and {} shared-memory objects of dead processes left; \
         the daemon removed {} unfinished IPC objects",
        tally.neighbours.load(Ordering::Relaxed),
        tally.neighbour_terms.load(Ordering::Relaxed),
        tally.neighbour_max_stop_us.load(Ordering::Relaxed) as f64 / 1e3,
        tally.neighbour_forced.load(Ordering::Relaxed),
        tally.neighbour_kills.load(Ordering::Relaxed),
        tally.clients_killed.load(Ordering::Relaxed),
        tally.python_clients_killed.load(Ordering::Relaxed),
        tally.robot_restarts.load(Ordering::Relaxed),
        stalls.len(),
        st.epoch,
        query.as_secs_f64() * 1e3,
        stop.as_secs_f64() * 1e3,
        left.len(),
        nodes.len(),
        shm.len(),
        text.matches("removed an unfinished IPC shared-memory object")
            .count(),
    );
    assert!(
        tally.python_clients_killed.load(Ordering::Relaxed) > 0,
        "no Python client was killed"
    );
    assert!(
        windows >= (secs as usize) / 4,
        "only {windows} windows checked"
    );
    assert!(
        stalls.is_empty(),
        "the daemon stalled: {stalls:?}\nlog:\n{text}"
    );
    assert!(
        query <= Duration::from_millis(100),
        "good query took {query:?}"
    );
    assert!(
        stop <= Duration::from_secs(1),
        "stop took {stop:?}\nlog:\n{text}"
    );
    assert_eq!(code, Some(0), "daemon exit; log:\n{text}");
    assert!(
        slow.is_empty(),
        "neighbours that did not stop within 1 s: {slow:?}"
    );
    assert!(left.is_empty(), "processes left: {left:?}");
    assert!(
        nodes.is_empty() && shm.is_empty(),
        "IPC files of dead processes: {nodes:?} {shm:?}"
    );
}
