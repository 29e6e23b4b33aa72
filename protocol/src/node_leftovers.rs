//! Node files left by a process killed while it created its iceoryx2 node.
//!
//! iceoryx2 0.10 keeps a node in its node directory as `<id>/` (holding
//! `<prefix>node.details` and the node's service and port tags) plus
//! `<prefix><id>.node_monitor*` files (the monitor is the lock that tells a
//! live node from a dead one). Every node creation removes the resources of
//! dead nodes, but only of complete ones: a node killed while it was being
//! created is left behind for good — with its monitor but no details file it
//! is listed as dead and its removal fails on every later start; with a
//! details file but no monitor it is not listed at all. A babbled restarted
//! by systemd after a kill during start-up would add one such entry per
//! kill.
//!
//! The removal here is narrow: only entries that are incomplete (iceoryx2's
//! `NodeBuilder::create` writes the details, then the monitor token, and a
//! node tags services and ports only after it returns, so a node that never
//! finished its creation is referred to by nothing), whose process is gone (the pid that iceoryx2
//! puts in the id, checked in `/proc`), that no listing reports alive, and
//! that are older than [`NODE_GRACE`]. Complete dead nodes are left to
//! iceoryx2's own cleanup, which also releases their services.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Age from which an incomplete node of a dead process counts as left: a
/// guard against a process of another pid namespace that shares the
/// directory and is creating its node right now.
pub const NODE_GRACE: Duration = Duration::from_secs(1);

/// The pid iceoryx2 0.10 puts in a node id: the id is four u32s, from the
/// low end seconds, nanoseconds, pid, counter.
pub fn pid_of(id: u128) -> u32 {
    (id >> 64) as u32
}

/// The node id an entry of the node directory belongs to: `<id>` (the
/// node's directory) or `<prefix><id>.node_monitor…`.
pub fn id_of(name: &str, prefix: &str) -> Option<u128> {
    let rest = name.strip_prefix(prefix).unwrap_or(name);
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    let tail = &rest[digits.len()..];
    if !(tail.is_empty() || tail.starts_with(".node_monitor")) {
        return None;
    }
    digits.parse().ok()
}

/// One node's entries in the node directory.
#[derive(Debug, Default)]
struct Entry {
    paths: Vec<PathBuf>,
    has_details: bool,
    /// The monitor exists and is finalized (readable: iceoryx2 creates it
    /// write-only and opens it up once it is complete).
    has_monitor: bool,
    /// One of the monitor's files (`.node_monitor_context`, for one) is
    /// still write-only: its creation never finished (a live node's are
    /// all readable).
    monitor_unfinished: bool,
    newest: Option<SystemTime>,
}

/// Removes the incomplete node entries of dead processes (module doc) from
/// iceoryx2's node directory and returns the paths removed. `own` is the
/// caller's node id, never touched; `alive` are ids a listing reported
/// alive or could not read ([`not_dead`]).
pub fn remove_node_leftovers(config: &Config, own: Option<u128>, alive: &[u128]) -> Vec<PathBuf> {
    let g = &config.global;
    let dir = PathBuf::from(g.root_path().to_string()).join(g.node.directory.to_string());
    let details = format!("{}{}", g.prefix, "node.details");
    remove_in(&dir, &g.prefix.to_string(), &details, NODE_GRACE, &|id| {
        Some(id) == own || alive.contains(&id) || process_exists(pid_of(id))
    })
}

/// Whether a process with `pid` exists in this pid namespace (a zombie
/// counts: its parent has not reaped it yet).
pub(crate) fn process_exists(pid: u32) -> bool {
    pid == 0 || Path::new("/proc").join(pid.to_string()).exists()
}

fn remove_in(
    dir: &Path,
    prefix: &str,
    details: &str,
    grace: Duration,
    keep: &dyn Fn(u128) -> bool,
) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    let mut nodes: std::collections::BTreeMap<u128, Entry> = Default::default();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(id) = id_of(&name, prefix) else {
            continue;
        };
        let n = nodes.entry(id).or_default();
        let path = e.path();
        let mtime = e.metadata().and_then(|m| m.modified()).ok();
        n.newest = n.newest.max(mtime);
        if path.is_dir() {
            n.has_details = path.join(details).exists();
        } else if name.contains(".node_monitor") {
            use std::os::unix::fs::PermissionsExt;
            let readable = e
                .metadata()
                .is_ok_and(|m| m.permissions().mode() & 0o400 != 0);
            if name.ends_with(".node_monitor") {
                n.has_monitor = readable;
            }
            n.monitor_unfinished |= !readable;
        }
        n.paths.push(path);
    }
    let now = SystemTime::now();
    for (id, n) in nodes {
        let complete = n.has_details && n.has_monitor && !n.monitor_unfinished;
        let age = n
            .newest
            .and_then(|t| now.duration_since(t).ok())
            .unwrap_or(Duration::ZERO);
        if complete || age < grace || keep(id) {
            continue;
        }
        for p in n.paths {
            let r = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            if r.is_ok() {
                removed.push(p);
            }
        }
    }
    removed
}

/// Ids of the nodes a listing reports alive or cannot read (another
/// user's): never removed. (A half-created node lists as undefined or
/// dead; its pid decides.)
pub fn not_dead<S: Service>(config: &Config) -> Vec<u128> {
    let mut ids = Vec::new();
    let _ = Node::<S>::list(config, |state| {
        match &state {
            NodeState::Alive(v) => ids.push(v.id().value()),
            NodeState::Inaccessible(id) => ids.push(id.value()),
            NodeState::Undefined(_) | NodeState::Dead(_) => {}
        }
        CallbackProgression::Continue
    });
    ids
}

/// Where POSIX shared memory lives on Linux.
const SHM_DIR: &str = "/dev/shm";

/// A listener port's event resources, both named after the listener id:
/// its storage `/dev/shm/<prefix><hash>_<listener id>.event_mgmt` and its
/// wake-up socket `<root>/<prefix><listener id>.event` (`<root>` is
/// `/tmp/iceoryx2/`). iceoryx2 0.10 creates them before it registers the
/// listener with its service, so a process killed in between leaves them
/// behind, and no dead-node cleanup knows of them (seen in the fault test:
/// babblectl killed mid-start). Only the listener's own
/// process uses them as its own; notifiers open them by name and skip a
/// listener whose resources are gone. So those whose creator's pid (in the
/// listener id, as in a node id) no longer exists are removed, once older
/// than [`NODE_GRACE`].
///
/// The same goes for a connection between two ports,
/// `/dev/shm/<prefix><hash>_<sender port id>_<receiver port id>.connection`,
/// once **both** ports' processes are gone: only those two ports use it
/// (seen in the fault test: a connection from babbled's server to a
/// babblectl killed while they connected outlived both).
pub fn remove_dead_listener_storages(config: &Config) -> Vec<PathBuf> {
    let g = &config.global;
    let prefix = g.prefix.to_string();
    let suffix = g.service.event_connection_suffix.to_string();
    let exists = |pid| process_exists(pid);
    let shm = Path::new(SHM_DIR);
    let mut removed = dead_port_files_in(
        shm,
        &prefix,
        &format!("{suffix}_mgmt"),
        1,
        NODE_GRACE,
        &exists,
    );
    removed.extend(dead_port_files_in(
        Path::new(&g.root_path().to_string()),
        &prefix,
        &suffix,
        1,
        NODE_GRACE,
        &exists,
    ));
    removed.extend(dead_port_files_in(
        shm,
        &prefix,
        &g.service.connection_suffix.to_string(),
        2,
        NODE_GRACE,
        &exists,
    ));
    removed
}

/// Removes the regular files (or sockets: never a directory or a link)
/// `<dir>/<prefix><stem><suffix>` at least `grace` old for which
/// `remove(stem, metadata)` says so; returns them.
pub(crate) fn remove_old_files_in(
    dir: &Path,
    prefix: &str,
    suffix: &str,
    grace: Duration,
    remove: &dyn Fn(&str, &std::fs::Metadata) -> bool,
) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return removed;
    };
    let now = SystemTime::now();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name
            .strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(suffix))
        else {
            continue;
        };
        let Ok(meta) = e.path().symlink_metadata() else {
            continue;
        };
        if meta.is_dir() || meta.file_type().is_symlink() {
            continue;
        }
        let old = meta
            .modified()
            .ok()
            .and_then(|t| now.duration_since(t).ok())
            .is_some_and(|age| age >= grace);
        if old && remove(stem, &meta) && std::fs::remove_file(e.path()).is_ok() {
            removed.push(e.path());
        }
    }
    removed
}

/// The files `<dir>/<prefix>[<hash>_]<id>[_<id>…]<suffix>` that name
/// exactly `ids` port ids (the last `_`-separated parts), all of processes
/// that do not exist, at least `grace` old, removed.
fn dead_port_files_in(
    dir: &Path,
    prefix: &str,
    suffix: &str,
    ids: usize,
    grace: Duration,
    exists: &dyn Fn(u32) -> bool,
) -> Vec<PathBuf> {
    remove_old_files_in(dir, prefix, suffix, grace, &|stem, _| {
        let parsed: Option<Vec<u128>> = stem
            .rsplit('_')
            .take(ids)
            .map(|d| d.parse::<u128>().ok())
            .collect();
        parsed.is_some_and(|p| p.len() == ids && p.iter().all(|&id| !exists(pid_of(id))))
    })
}

/// Removes the leftovers (module doc, and [`remove_dead_listener_storages`])
/// next to `node`; logs one line.
pub fn remove_and_log<S: Service>(node: &Node<S>) -> usize {
    let config = node.config();
    let mut removed =
        remove_node_leftovers(config, Some(node.id().value()), &not_dead::<S>(config));
    removed.extend(remove_dead_listener_storages(config));
    if let Some(first) = removed.first() {
        tracing::warn!(
            files = removed.len(),
            first = %first.display(),
            "removed IPC files that killed processes left (incomplete nodes, unregistered listener storages, connections of dead ports)"
        );
    }
    removed.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// Only an old listener file (storage or socket) whose listener id
    /// names a pid that does not exist goes; a live pid's, a young one,
    /// other objects and a directory of the same name stay.
    #[test]
    fn dead_listener_files_are_removed_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("babble-evmgmt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (dead, live, dead_dir) = (4_000_001u32, 4_000_002u32, 4_000_003u32);
        let f = |pid: u32, suffix: &str| dir.join(format!("{P}{}{suffix}", id(pid, 3)));
        for p in [
            f(dead, ".event_mgmt"),
            f(live, ".event_mgmt"),
            f(dead, ".data"),
            f(dead, ".event"),
        ] {
            touch(&p);
        }
        std::fs::create_dir_all(f(dead_dir, ".event")).unwrap();
        let exists = |pid: u32| pid == live;
        // Too young: nothing.
        assert!(
            dead_port_files_in(&dir, P, ".event_mgmt", 1, Duration::from_secs(60), &exists)
                .is_empty()
        );
        let removed = dead_port_files_in(&dir, P, ".event_mgmt", 1, Duration::ZERO, &exists);
        assert_eq!(removed, vec![f(dead, ".event_mgmt")]);
        assert!(f(live, ".event_mgmt").exists() && f(dead, ".data").exists());
        assert!(f(dead, ".event").exists());
        let removed = dead_port_files_in(&dir, P, ".event", 1, Duration::ZERO, &exists);
        assert_eq!(removed, vec![f(dead, ".event")]);
        assert!(f(dead_dir, ".event").is_dir());
        // Connections: only one whose two ends are both dead.
        let conn = |a: u32, b: u32| dir.join(format!("{P}h_{}_{}.connection", id(a, 1), id(b, 2)));
        for p in [conn(dead, dead_dir), conn(dead, live), conn(live, dead)] {
            touch(&p);
        }
        let removed = dead_port_files_in(&dir, P, ".connection", 2, Duration::ZERO, &exists);
        assert_eq!(removed, vec![conn(dead, dead_dir)]);
        assert!(conn(dead, live).exists() && conn(live, dead).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    const P: &str = "iox2_";
    const D: &str = "iox2_node.details";

    fn id(pid: u32, counter: u32) -> u128 {
        ((counter as u128) << 96) | ((pid as u128) << 64) | (7 << 32) | 1_700_000_000
    }

    fn touch(p: &Path) {
        std::fs::write(p, b"").unwrap();
    }

    /// A node's entries: `kind` "complete", "no-details" (monitor, empty
    /// dir), "no-monitor" (details, no monitor), "unfinished" (details and
    /// a monitor still write-only), "unfinished-context" (details, a
    /// finalized monitor, its context still write-only: seen in the
    /// 10-minute fault test). The leftovers of 300 kills of babblectl
    /// at random moments of its start-up were of these kinds (and partial
    /// sets of monitor files).
    fn node(dir: &Path, id: u128, kind: &str) {
        use std::os::unix::fs::PermissionsExt;
        let d = dir.join(id.to_string());
        std::fs::create_dir_all(&d).unwrap();
        if kind != "no-details" {
            touch(&d.join(D));
        }
        if kind != "no-monitor" {
            for s in [
                ".node_monitor",
                ".node_monitor_owner_lock",
                ".node_monitor_context",
            ] {
                let f = dir.join(format!("{P}{id}{s}"));
                touch(&f);
                if kind == "unfinished"
                    || (kind == "unfinished-context" && s == ".node_monitor_context")
                {
                    let mode = std::fs::Permissions::from_mode(0o200);
                    std::fs::set_permissions(&f, mode).unwrap();
                }
            }
        }
    }

    #[test]
    fn the_pid_is_the_third_u32_of_the_id() {
        assert_eq!(pid_of(id(4242, 3)), 4242);
        // The layout is iceoryx2's: check it on a real node.
        let node = crate::services::node::<ipc::Service>("leftovers-test").unwrap();
        assert_eq!(pid_of(node.id().value()), std::process::id());
    }

    #[test]
    fn entry_names_parse_to_their_node() {
        assert_eq!(id_of("12345", P), Some(12345));
        assert_eq!(id_of("iox2_12345.node_monitor_context", P), Some(12345));
        assert_eq!(id_of("iox2_12345.node_monitor", P), Some(12345));
        assert_eq!(id_of("iox2_12345.something_else", P), None);
        assert_eq!(id_of("notes", P), None);
    }

    #[test]
    fn only_incomplete_old_entries_of_gone_processes_are_removed() {
        let tmp =
            std::env::temp_dir().join(format!("babble-node-leftovers-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).unwrap();
        let dead = 1;
        let live = 2;
        node(&tmp, id(dead, 1), "no-details");
        node(&tmp, id(dead, 2), "no-monitor");
        node(&tmp, id(dead, 5), "unfinished");
        node(&tmp, id(dead, 6), "unfinished-context");
        node(&tmp, id(dead, 3), "complete"); // iceoryx2's own cleanup's
        node(&tmp, id(live, 4), "no-details"); // its process still runs
        touch(&tmp.join("unrelated"));
        let keep = |i: u128| pid_of(i) == live;
        // Too young: nothing goes.
        assert!(remove_in(&tmp, P, D, Duration::from_secs(3600), &keep).is_empty());
        let removed = remove_in(&tmp, P, D, Duration::ZERO, &keep);
        assert_eq!(
            removed.len(),
            (1 + 3) + 1 + (1 + 3) + (1 + 3),
            "{removed:?}"
        );
        let left: Vec<String> = std::fs::read_dir(&tmp)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        for gone in [id(dead, 1), id(dead, 2), id(dead, 5), id(dead, 6)] {
            assert!(left.iter().all(|n| id_of(n, P) != Some(gone)), "{left:?}");
        }
        for kept in [id(dead, 3), id(live, 4)] {
            assert_eq!(
                left.iter().filter(|n| id_of(n, P) == Some(kept)).count(),
                4,
                "{left:?}"
            );
        }
        assert!(left.contains(&"unrelated".to_string()));
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    #[test]
    fn a_running_process_counts_as_existing() {
        assert!(process_exists(std::process::id()));
        let mut c = std::process::Command::new("true").spawn().unwrap();
        let pid = c.id();
        c.wait().unwrap();
        assert!(!process_exists(pid));
    }
}
