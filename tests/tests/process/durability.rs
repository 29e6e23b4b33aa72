//! Nothing learned is lost: kill -9 at random moments, truncated and
//! bit-flipped state files. Real processes: babbled in lockstep against a
//! noise-free babble-sim, so the robot's answer to a command is a function
//! of the command alone and a run that lost nothing ends with exactly the
//! learner an uninterrupted run ends with. What is compared: the final
//! snapshot file, byte for byte (bincode of the whole learner: prototypes,
//! weights, goals, error statistics, interest, strategy, random streams).

use babble_tests::{
    bin, log_field, node_entries_of, remove_node_leftovers_of, shm_objects_of, stop_sim,
    unique_prefix, workspace, Proc, TempDir,
};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The kill moments are scaled to the uninterrupted run's duration, so the
/// tests of this file run one at a time (equal load for the reference and
/// the killed runs).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

const SCENARIO: &str = "sim/scenarios/planar10.toml";
/// Associative learner: two scheduled branches, one OARBF (the test
/// shortens the first branch's schedule).
const BRANCHES: &str = "tests/scenarios/planar10-branches.toml";

fn sim(sc: &str, prefix: &str, log: &Path) -> Proc {
    Proc(
        Command::new(bin("babble-sim", "babble-sim"))
            .args(["serve", "--scenario", sc, "--prefix", prefix])
            .args(["--lockstep", "--noise-m", "0"])
            .current_dir(workspace())
            .env("RUST_LOG", "info")
            .stderr(std::fs::File::create(log).unwrap())
            .spawn()
            .unwrap(),
    )
}

fn daemon(sc: &str, prefix: &str, state: &Path, epochs: u64, log: &Path) -> Command {
    let mut c = Command::new(bin("babbled", "babbled"));
    c.args(["--scenario", sc, "--prefix", prefix, "--lockstep"])
        .arg("--state-dir")
        .arg(state)
        .args(["--max-epochs", &epochs.to_string()])
        .current_dir(workspace())
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(log).unwrap());
    c
}

fn run_to_end(
    sc: &str,
    prefix: &str,
    state: &Path,
    epochs: u64,
    log: &Path,
) -> std::process::ExitStatus {
    daemon(sc, prefix, state, epochs, log).status().unwrap()
}

/// The newest snapshot in a state directory and its bytes.
fn newest_snapshot(state: &Path) -> (PathBuf, Vec<u8>) {
    let mut snaps: Vec<PathBuf> = std::fs::read_dir(state)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let n = p.file_name().unwrap().to_str().unwrap();
            n.starts_with("learner.") && n.ends_with(".bin") && n != "learner.bin.tmp"
        })
        .collect();
    snaps.sort();
    let p = snaps.pop().expect("no snapshot");
    let b = std::fs::read(&p).unwrap();
    (p, b)
}

/// `samples=` of the daemon's "resumed from" line.
fn resumed_samples(log: &str) -> u64 {
    let l = log
        .lines()
        .find(|l| l.contains("resumed from"))
        .unwrap_or_else(|| panic!("no resume line in {log}"));
    log_field(l, "samples").unwrap()
}

/// A reference: the uninterrupted run's final snapshot, sample commands
/// and wall-clock duration.
fn reference(sc: &str, dir: &TempDir, epochs: u64) -> (Vec<u8>, u64, Duration) {
    let prefix = unique_prefix("dur-ref");
    let s = sim(sc, &prefix, &dir.path().join("ref-sim.log"));
    let state = dir.path().join("ref-state");
    let t0 = Instant::now();
    assert!(run_to_end(sc, &prefix, &state, epochs, &dir.path().join("ref.log")).success());
    let took = t0.elapsed();
    let (_, bytes) = newest_snapshot(&state);
    (
        bytes,
        stop_sim(s, &dir.path().join("ref-sim.log")).samples,
        took,
    )
}

/// A tiny deterministic generator for the kill moments.
struct Lcg(u64);
impl Lcg {
    fn next_ms(&mut self, lo: u64, hi: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (self.0 >> 33) % (hi - lo)
    }
}

#[test]
fn kill_9_at_20_random_moments_loses_nothing() {
    let _one = one_at_a_time();
    kill_9_at_20_random_moments(SCENARIO, 2500, "kill9");
}

/// The same with solution branches: the kills fall before, during and
/// after the second branch's start; the final learner (both branches' LLMs
/// and the OARBF) equals the uninterrupted run's, byte for byte.
#[test]
fn kill_9_with_solution_branches_loses_nothing() {
    let _one = one_at_a_time();
    // The second branch starts after 8 epochs, so that the kills fall
    // before, during and after its start.
    let dir = TempDir::new("kill9-branches-sc");
    let text = std::fs::read_to_string(workspace().join(BRANCHES)).unwrap();
    assert_eq!(text.matches("epochs = 100\n").count(), 1);
    let sc = dir.path().join("branches.toml");
    std::fs::write(&sc, text.replace("epochs = 100\n", "epochs = 8\n")).unwrap();
    let log = kill_9_at_20_random_moments(sc.to_str().unwrap(), 2000, "kill9-branches");
    assert!(
        log.contains("branch 1 (\"curvature-up\") started"),
        "the second branch did not start during the killed runs"
    );
}

/// The static configs iceoryx2 holds for babble's services on `prefix`,
/// with their modes (0600: creation unfinished, perhaps still empty; 0400:
/// finalized). Found by name (the file name is a hash of service name and
/// messaging pattern), since an unfinished one may have no content yet.
fn static_configs(prefix: &str) -> Vec<(PathBuf, u32)> {
    use babble_protocol::{repair::static_config_path, services as sv};
    use iceoryx2::prelude::{ipc, MessagingPattern as M};
    use std::os::unix::fs::PermissionsExt;
    let config = iceoryx2::config::Config::global_config();
    let mut found = Vec::new();
    for s in [
        sv::COMMAND,
        sv::STATE,
        sv::DEMO,
        sv::DEMO_OBSERVED,
        sv::IK,
        sv::FK,
    ]
    .into_iter()
    .chain([sv::CONTROL, sv::STATUS, sv::QUERY, sv::ANSWER])
    {
        for (name, pattern) in [
            (sv::name(prefix, s).unwrap(), M::PublishSubscribe),
            (sv::name(prefix, s).unwrap(), M::RequestResponse),
            (sv::event_name(prefix, s).unwrap(), M::Event),
        ] {
            let f = static_config_path::<ipc::Service>(config, &name, pattern);
            if let Ok(m) = std::fs::metadata(&f) {
                found.push((f, m.permissions().mode() & 0o777));
            }
        }
    }
    found
}

/// When, after its spawn, babbled creates its IPC services: watched on one
/// uninterrupted start (the sim's services exist already).
fn service_creation_window(prefix: &str, dir: &TempDir) -> (Duration, Duration) {
    let before = static_configs(prefix).len();
    let state = dir.path().join("probe-state");
    let log = dir.path().join("probe.log");
    let t0 = Instant::now();
    let mut child = daemon(SCENARIO, prefix, &state, 1, &log).spawn().unwrap();
    let (mut first, mut last, mut seen) = (None, Duration::ZERO, before);
    while child.try_wait().unwrap().is_none() {
        let n = static_configs(prefix).len();
        if n > seen {
            let t = t0.elapsed();
            first.get_or_insert(t);
            last = t;
            seen = n;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(child.wait().unwrap().success(), "{text}");
    let first = first.unwrap_or_else(|| panic!("no service of '{prefix}' appeared: {text}"));
    (
        first.saturating_sub(Duration::from_millis(5)),
        last + Duration::from_millis(5),
    )
}

/// A kill -9 while a process creates an IPC service can leave the service
/// half-created (its static config created but not finalized); iceoryx2
/// alone then refuses every later open or create of it with
/// HangsInCreation, so babbled could not start again on that prefix (the
/// repair itself is unit-tested in shared/src/protocol/repair.rs on a
/// deterministic half-created service). 20 kills of babbled at random
/// moments of the start-up window where it creates its services (measured
/// on one start), then a start that must run to its end; nothing of the
/// prefix may be left once daemon and sim have stopped.
#[test]
fn kill_9_during_service_creation_never_blocks_the_next_start() {
    let _one = one_at_a_time();
    let dir = TempDir::new("kill9-startup");
    let prefix = unique_prefix("dur-start");
    let sim_log = dir.path().join("sim.log");
    let s = sim(SCENARIO, &prefix, &sim_log);
    let state = dir.path().join("state");

    let (from, to) = service_creation_window(&prefix, &dir);
    let mut rng = Lcg(0x57a7_2026);
    let mut killed = Vec::new();
    for i in 0..20 {
        let log = dir.path().join(format!("run{i}.log"));
        let mut child = daemon(SCENARIO, &prefix, &state, 200, &log)
            .spawn()
            .unwrap();
        let us = rng.next_ms(from.as_micros() as u64, to.as_micros() as u64 + 1);
        std::thread::sleep(Duration::from_micros(us));
        child.kill().unwrap(); // SIGKILL (or a no-op on a run that ended)
        child.wait().unwrap();
        killed.push(child.id());
    }
    let last_log = dir.path().join("final.log");
    let status = run_to_end(SCENARIO, &prefix, &state, 200, &last_log);
    let text = std::fs::read_to_string(&last_log).unwrap();
    assert!(
        status.success(),
        "the start after 20 kills in {from:?}..{to:?} failed:\n{text}"
    );
    stop_sim(s, &sim_log);
    let left = static_configs(&prefix);
    assert!(left.is_empty(), "left after both stopped: {left:?}");
    let left = remove_node_leftovers_of(&killed);
    assert!(left.is_empty(), "node files of the killed runs: {left:?}");
}

/// The shared-memory object holding a service's dynamic config: iceoryx2
/// 0.10 names it `<prefix><hash>_<id>.dynamic` with id = (unique_value <<
/// 64) | payload_value of the static config's `unique_service_id`.
fn dynamic_config_of(static_config: &Path) -> PathBuf {
    let text = std::fs::read_to_string(static_config).unwrap();
    let field = |key: &str| -> u128 {
        text.lines()
            .find_map(|l| {
                l.strip_prefix(key)?
                    .trim()
                    .strip_prefix('=')?
                    .trim()
                    .parse()
                    .ok()
            })
            .unwrap_or_else(|| panic!("no {key} in {}:\n{text}", static_config.display()))
    };
    let id = (field("unique_value") << 64) | field("payload_value");
    let suffix = format!("_{id}.dynamic");
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.to_string_lossy().ends_with(&suffix))
        .unwrap_or_else(|| panic!("no /dev/shm/*{suffix} for {}", static_config.display()))
}

/// Whether the sim logging to `log` says it serves within 30 s.
fn serves_within_30_s(log: &Path) -> bool {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.contains("babble-sim serving") {
            return true;
        }
        if Instant::now() > deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A process killed between creating a shared-memory object and sizing it
/// leaves it with size 0, and iceoryx2 0.10 waits forever to open such an
/// object; the dead-node cleanup of every later node creation opens it, so
/// (seen once in the kill -9 test of solution branches) the next babbled
/// hung in start-up for good. Reproduced deterministically: a sim is
/// killed once it serves, and its state service's dynamic config is cut
/// back to what a creator killed at that moment leaves (size 0,
/// write-only). The next program that creates a node (babblectl) must
/// answer, and the object must be gone.
#[test]
fn a_zero_size_object_left_by_a_killed_creator_never_hangs_the_next_start() {
    use std::os::unix::fs::PermissionsExt;
    let _one = one_at_a_time();
    let dir = TempDir::new("kill9-unsized");
    let prefix = unique_prefix("dur-unsized");
    let log = dir.path().join("sim.log");
    let mut s = sim(SCENARIO, &prefix, &log);
    assert!(serves_within_30_s(&log), "the sim did not come up");
    s.0.kill().unwrap();
    s.0.wait().unwrap();
    let killed = s.0.id();
    let state = {
        use babble_protocol::{repair::static_config_path, services as sv};
        use iceoryx2::prelude::{ipc, MessagingPattern};
        static_config_path::<ipc::Service>(
            iceoryx2::config::Config::global_config(),
            &sv::name(&prefix, sv::STATE).unwrap(),
            MessagingPattern::PublishSubscribe,
        )
    };
    let shm = dynamic_config_of(&state);
    std::fs::File::options()
        .write(true)
        .open(&shm)
        .unwrap()
        .set_len(0)
        .unwrap();
    std::fs::set_permissions(&shm, std::fs::Permissions::from_mode(0o200)).unwrap();

    let t0 = Instant::now();
    let mut ctl = Command::new(bin("babblectl", "babblectl"))
        .args(["--prefix", &prefix, "status"])
        .current_dir(workspace())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    while ctl.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let hung = ctl.try_wait().unwrap().is_none();
    if hung {
        ctl.kill().unwrap();
    }
    let out = ctl.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // Clean up before asserting, so a failure leaves nothing behind.
    let _ = std::fs::remove_file(&shm);
    let left = remove_node_leftovers_of(&[killed]);
    assert!(
        !hung,
        "babblectl hung for 30 s on a zero-size object:\n{err}"
    );
    assert!(
        err.contains("no babbled answers"),
        "babblectl did not get as far as asking: {:?} {err}",
        out.status
    );
    assert!(!shm.exists(), "{} is still there", shm.display());
    assert!(left.is_empty(), "node files of the killed sim: {left:?}");
    // The service whose dynamic config went is usable again: a new sim on
    // the same prefix serves.
    let log2 = dir.path().join("sim2.log");
    let s2 = sim(SCENARIO, &prefix, &log2);
    let up = serves_within_30_s(&log2);
    stop_sim(s2, &log2);
    let text = std::fs::read_to_string(&log2).unwrap();
    assert!(up, "a new sim on the prefix did not come up:\n{text}");
    let services = static_configs(&prefix);
    assert!(services.is_empty(), "services left: {services:?}");
}

/// Returns the killed runs' logs, concatenated.
fn kill_9_at_20_random_moments(sc: &str, epochs: u64, tag: &str) -> String {
    let dir = TempDir::new(tag);
    // The kill moments: uniform in [LO, hi] ms after the start, hi such
    // that the 20 runs together last at most 40 % of the uninterrupted
    // run, so no run can reach the end before its kill (the margin covers
    // load changes between the reference and the killed runs). On a
    // machine fast enough to make the run too short for that, the epochs
    // are doubled (up to 3 times) and the reference is run again.
    const LO: u64 = 100;
    let kill_range = |took: Duration| {
        let budget_ms = took.as_millis() as u64 * 2 / 5;
        (2 * budget_ms / 20).saturating_sub(LO).min(450)
    };
    let mut epochs = epochs;
    let mut attempt = 0;
    let (want, ref_samples, took, hi) = loop {
        let ref_dir = TempDir::new(&format!("{tag}-ref{attempt}"));
        let (want, ref_samples, took) = reference(sc, &ref_dir, epochs);
        let hi = kill_range(took);
        if hi >= LO + 40 {
            break (want, ref_samples, took, hi);
        }
        attempt += 1;
        assert!(
            attempt <= 3,
            "the uninterrupted run of {epochs} epochs took only {took:?}: raise the epochs"
        );
        eprintln!("the uninterrupted run of {epochs} epochs took only {took:?}: doubling them");
        epochs *= 2;
    };

    let prefix = unique_prefix("dur-kill");
    let sim_log = dir.path().join("sim.log");
    let s = sim(sc, &prefix, &sim_log);
    let state = dir.path().join("state");
    let mut rng = Lcg(0x5eed_2026);
    let mut resumed_at = Vec::new();
    let mut logs = String::new();
    let mut killed = Vec::new();
    for i in 0..20 {
        let log = dir.path().join(format!("run{i}.log"));
        let mut child = daemon(sc, &prefix, &state, epochs, &log).spawn().unwrap();
        let ms = rng.next_ms(LO, hi);
        std::thread::sleep(Duration::from_millis(ms));
        assert!(
            child.try_wait().unwrap().is_none(),
            "run {i} ended before its kill at {ms} ms (the uninterrupted run took {took:?})"
        );
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        killed.push(child.id());
        let text = std::fs::read_to_string(&log).unwrap();
        logs.push_str(&text);
        if i > 0 {
            if let Some(l) = text.lines().find(|l| l.contains("resumed from")) {
                resumed_at.push(log_field(l, "samples").unwrap());
            }
        }
    }
    // The sample count only moves forward across restarts.
    assert!(
        resumed_at.windows(2).all(|w| w[0] <= w[1]),
        "{resumed_at:?}"
    );
    assert!(*resumed_at.last().unwrap() > 0, "{resumed_at:?}");
    let last_log = dir.path().join("final.log");
    let status = run_to_end(sc, &prefix, &state, epochs, &last_log);
    let text = std::fs::read_to_string(&last_log).unwrap();
    assert!(status.success(), "{text}");
    assert!(text.contains("resumed from"), "{text}");
    let (_, got) = newest_snapshot(&state);
    let samples = stop_sim(s, &sim_log).samples;
    let left = remove_node_leftovers_of(&killed);
    assert!(left.is_empty(), "node files of the killed runs: {left:?}");
    // At most the sample under way at each kill is executed twice.
    let redone = samples - ref_samples;
    eprintln!(
        "kill -9 x20 at {LO}..{hi} ms (uninterrupted run {took:?}): resumed at samples {resumed_at:?}; sample commands {samples} vs {ref_samples} uninterrupted ({redone} executed twice)"
    );
    assert!(redone <= 20, "{redone} samples executed twice in 20 kills");
    assert!(
        got == want,
        "the learner after 20 kills differs from the uninterrupted run's"
    );
    logs
}

/// A clean run of `epochs` into a fresh state directory.
fn clean_state(dir: &TempDir, tag: &str, prefix: &str, epochs: u64) -> PathBuf {
    let state = dir.path().join(tag);
    let log = dir.path().join(format!("{tag}-first.log"));
    assert!(run_to_end(SCENARIO, prefix, &state, epochs, &log).success());
    state
}

fn flip(path: &Path, at_fraction: f64) {
    let mut b = std::fs::read(path).unwrap();
    let i = ((b.len() as f64) * at_fraction) as usize;
    b[i] ^= 0x20;
    std::fs::write(path, b).unwrap();
}

#[test]
fn damaged_snapshots_and_logs_fall_back_or_stop_with_the_file_named() {
    const FIRST: u64 = 6;
    const EPOCHS: u64 = 12;
    let dir = TempDir::new("damage");
    let (want, _, _) = reference(SCENARIO, &dir, EPOCHS);
    let prefix = unique_prefix("dur-damage");
    let sim_log = dir.path().join("sim.log");
    let s = sim(SCENARIO, &prefix, &sim_log);
    let resume = |state: &Path, tag: &str| -> (std::process::ExitStatus, String) {
        let log = dir.path().join(format!("{tag}.log"));
        let st = run_to_end(SCENARIO, &prefix, state, EPOCHS, &log);
        (st, std::fs::read_to_string(&log).unwrap())
    };
    let gen = |state: &Path, g: u64| state.join(format!("learner.{g:08}.bin"));
    let log_of = |state: &Path, g: u64| state.join(format!("samples.{g:08}.log"));

    // (a) The newest snapshot bit-flipped: the previous generation plus
    // both logs give the same learner; the bad file is kept aside.
    let state = clean_state(&dir, "a", &prefix, FIRST);
    assert!(gen(&state, 2).exists() && log_of(&state, 1).exists());
    flip(&gen(&state, 2), 0.5);
    let (st, text) = resume(&state, "a");
    assert!(st.success(), "{text}");
    assert!(
        text.contains("learner.00000002.bin") && text.contains("checksum"),
        "{text}"
    );
    assert!(state.join("learner.00000002.bin.corrupt").exists());
    assert!(newest_snapshot(&state).1 == want, "(a) differs");

    // (b) A crash before the final snapshot, mid-write of the last record:
    // the partial record is dropped (and said so); its sample is redone.
    let state = clean_state(&dir, "b", &prefix, FIRST);
    std::fs::remove_file(gen(&state, 2)).unwrap();
    std::fs::remove_file(log_of(&state, 2)).unwrap();
    let l = log_of(&state, 1);
    let len = std::fs::metadata(&l).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&l)
        .unwrap()
        .set_len(len - 5)
        .unwrap();
    let (st, text) = resume(&state, "b");
    assert!(st.success(), "{text}");
    assert!(
        text.contains("dropped a partial or damaged tail") && text.contains("kept"),
        "{text}"
    );
    // Everything but the cut record was replayed: all FIRST epochs' samples
    // (the cut one was the last test-goal try, not a sample).
    assert_eq!(resumed_samples(&text), FIRST * 100, "{text}");
    assert!(newest_snapshot(&state).1 == want, "(b) differs");

    // (c) A bit flip in the middle of the log: replay stops there, the rest
    // is learned again from the robot; still the same learner.
    let state = clean_state(&dir, "c", &prefix, FIRST);
    std::fs::remove_file(gen(&state, 2)).unwrap();
    std::fs::remove_file(log_of(&state, 2)).unwrap();
    flip(&log_of(&state, 1), 0.5);
    let (st, text) = resume(&state, "c");
    assert!(st.success(), "{text}");
    assert!(text.contains("dropped a partial or damaged tail"), "{text}");
    let n = resumed_samples(&text);
    assert!(n > 0 && n < FIRST * 100, "{n}: {text}");
    assert!(newest_snapshot(&state).1 == want, "(c) differs");

    // (d) Every snapshot unusable (one flipped, one foreign): no start, the
    // files named, nothing touched.
    let state = clean_state(&dir, "d", &prefix, FIRST);
    flip(&gen(&state, 2), 0.3);
    std::fs::write(gen(&state, 1), b"not a babble file at all").unwrap();
    let before: Vec<_> = std::fs::read_dir(&state)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let (st, text) = resume(&state, "d");
    assert_eq!(st.code(), Some(1), "{text}");
    assert!(
        text.contains("learner.00000001.bin")
            && text.contains("learner.00000002.bin")
            && text.contains("move the directory aside"),
        "{text}"
    );
    let after: Vec<_> = std::fs::read_dir(&state)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before.len(), after.len());
    drop(s);
}

/// A process killed while iceoryx2 creates its node leaves node files that
/// iceoryx2 0.10 never removes (a monitor not yet finalized, a directory
/// without details, …; under systemd one set per killed start). babblectl
/// is killed at random moments of its start-up until some kills have left
/// such files; the next babble program must remove them (once they are
/// `NODE_GRACE` old), and the shared memory the killed starts left
/// unfinished with them, and leave every other node alone.
#[test]
fn node_files_of_processes_killed_during_start_up_are_removed_by_the_next_start() {
    use babble_protocol::node_leftovers::NODE_GRACE;
    let _one = one_at_a_time();
    let prefix = unique_prefix("dur-nodes");
    let ctl = || {
        let mut c = Command::new(bin("babblectl", "babblectl"));
        c.args(["--prefix", &prefix, "status"])
            .current_dir(workspace())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        c
    };
    let mut rng = Lcg(0x0de5_2026);
    let (mut killed, mut leaving) = (Vec::new(), 0);
    let mut hi_us = 8_000;
    for i in 0..400 {
        let mut child = ctl().spawn().unwrap();
        std::thread::sleep(Duration::from_micros(rng.next_ms(0, hi_us)));
        child.kill().unwrap(); // SIGKILL (or a no-op on a run that ended)
        child.wait().unwrap();
        killed.push(child.id());
        if !node_entries_of(&[child.id()]).is_empty() {
            leaving += 1;
        }
        if leaving >= 10 {
            break;
        }
        // A slower machine: move the kills later.
        if i % 50 == 49 {
            hi_us *= 2;
        }
    }
    let before = node_entries_of(&killed).len();
    eprintln!(
        "{} kills (last window 0..{hi_us} us), {leaving} left node files ({before} files now)",
        killed.len()
    );
    // A live node (this test's own) beside them, over NODE_GRACE old too.
    let own =
        babble_protocol::services::node::<iceoryx2::prelude::ipc::Service>("dur-nodes").unwrap();
    let own_files = node_entries_of(&[std::process::id()]).len();
    std::thread::sleep(NODE_GRACE + Duration::from_millis(200));
    let out = ctl().output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    let left: Vec<PathBuf> = node_entries_of(&killed).into_iter().map(|e| e.1).collect();
    let own_left = node_entries_of(&[std::process::id()]).len();
    drop(own);
    // Shared memory of the killed starts: iceoryx2 removes what a complete
    // dead node had; babble what a killed creator left unfinished.
    let shm = shm_objects_of(&killed);
    // Clean up before asserting, so a failure leaves nothing behind.
    let stuck = remove_node_leftovers_of(&killed);
    for f in &shm {
        let _ = std::fs::remove_file(f);
    }
    assert!(
        leaving > 0,
        "none of {} kills hit the node creation",
        killed.len()
    );
    assert!(
        left.is_empty(),
        "{} of {before} node files of {leaving} killed starts are still there after the next start: {left:?}\n{err}",
        left.len()
    );
    assert!(stuck.is_empty(), "{stuck:?}");
    assert!(
        shm.is_empty(),
        "shared memory of the killed starts: {shm:?}"
    );
    assert!(
        own_files >= 4 && own_left == own_files,
        "a live node's files: {own_files} before, {own_left} after"
    );
}
