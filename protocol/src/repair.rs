//! Services left half-created by a process killed while it created them.
//!
//! iceoryx2 0.10 creates a service in steps: the creator's service tag, the
//! static config file (written with mode 0600 and fsynced, then made
//! read-only: "finalized"), the service's resources, the dynamic config. A
//! process killed between the first and the last step leaves a service that
//! nobody can open or create again: every `open_or_create` waits for the
//! creation to finish and fails with `HangsInCreation` (or, while the file is
//! still 0600, does so at once). iceoryx2's dead-node cleanup removes the dead
//! creator's tag but not an unfinalized static config (it reads as "no
//! service"), so a daemon killed during start-up could otherwise never be
//! restarted on the same prefix (seen in the kill -9 durability test).
//!
//! The repair is deliberately narrow: it touches only the one service being
//! opened, and only when no node that may be alive holds a service tag for
//! it: every process that creates or opens a service first creates its
//! tag, so a service no live node has tagged is used by nobody.

use iceoryx2::node::{CleanupState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::service_hash::ServiceHash;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Where POSIX shared memory lives on Linux (iceoryx2's `shm_open` names).
const SHM_DIR: &str = "/dev/shm";

/// Age from which an unfinished iceoryx2 shared-memory object (zero size,
/// or not yet finalized) counts as left by a killed creator: a live
/// creator sizes it right after creating it (two consecutive system calls)
/// and finalizes it right after initializing it (not timed here; 1 s is far
/// above what a start-up takes).
pub const UNFINISHED_GRACE: Duration = Duration::from_secs(1);

/// What [`remove_unfinished_shared_memory`] found.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Unfinished {
    /// Unfinished objects older than [`UNFINISHED_GRACE`], removed.
    pub removed: Vec<PathBuf>,
    /// Unfinished objects still younger than that, left alone.
    pub young: usize,
}

/// iceoryx2 0.10 creates a shared-memory object (a service's dynamic
/// config, for one) and sizes it in a second step. A process killed in
/// between leaves it with size 0, and opening it then waits forever
/// (iceoryx2-cal's `open_impl` retries `MappingSizeIsZero` without its
/// timeout). The dead-node cleanup that every `NodeBuilder::create()` runs
/// opens the dynamic config of each service the dead node had tagged, so
/// one such object makes every later node creation hang (seen in the kill -9
/// durability test: a restarted babbled hung in start-up for good). A
/// zero-size object can never be opened, so removing it loses nothing.
///
/// iceoryx2 also creates each object write-only and makes it readable
/// only once it is initialized ("finalized"); with a sim, babbled and
/// babblectl running, all 26 objects were `rw-------` (the global
/// management file `rw-rw-rw-`). A creator killed before that (a listener port's
/// `event_mgmt`, for one) leaves an object that nobody can open and that
/// iceoryx2's dead-node cleanup leaves in place (seen after the kill tests:
/// 2 KiB each). It is removed the same way.
///
/// Removes the unfinished (zero-size or write-only) objects with
/// iceoryx2's prefix that are older than [`UNFINISHED_GRACE`]. With
/// `wait`, younger ones are waited for (a live creator finishes them in
/// the meantime) and looked at again.
pub fn remove_unfinished_shared_memory(config: &Config, wait: bool) -> Unfinished {
    let prefix = config.global.prefix.to_string();
    let mut out = Unfinished::default();
    for _ in 0..3 {
        let (removed, youngest) =
            remove_unfinished_in(Path::new(SHM_DIR), &prefix, UNFINISHED_GRACE);
        out.removed.extend(removed);
        out.young = youngest.len();
        match youngest.into_iter().min() {
            Some(left) if wait => {
                // In slices, so that a stop is not held up (stop::give_up_when).
                let until = std::time::Instant::now() + left + Duration::from_millis(20);
                while std::time::Instant::now() < until {
                    if super::stop::stop_requested() {
                        return out;
                    }
                    std::thread::sleep(Duration::from_millis(10));
                }
            }
            _ => break,
        }
    }
    out
}

/// One pass over `dir`: removes unfinished (zero-size or write-only)
/// `prefix*` files older than `grace`; returns them and, for the younger
/// ones, how long until they reach it.
fn remove_unfinished_in(
    dir: &Path,
    prefix: &str,
    grace: Duration,
) -> (Vec<PathBuf>, Vec<Duration>) {
    let (mut removed, mut young) = (Vec::new(), Vec::new());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return (removed, young);
    };
    let now = SystemTime::now();
    for e in entries.flatten() {
        if !e.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let Ok(meta) = e.metadata() else { continue };
        let finalized = meta.permissions().mode() & 0o400 != 0;
        if !meta.is_file() || (meta.len() != 0 && finalized) {
            continue;
        }
        if names_only_live_processes(&e.file_name().to_string_lossy(), prefix) {
            continue;
        }
        let age = meta
            .modified()
            .ok()
            .and_then(|m| now.duration_since(m).ok())
            .unwrap_or(Duration::ZERO);
        if age < grace {
            young.push(grace - age);
        } else if std::fs::remove_file(e.path()).is_ok() {
            removed.push(e.path());
        }
    }
    (removed, young)
}

/// Whether the object `name` carries port or node ids (`<prefix><kind
/// hash>_<id>[_<id>].<kind>`: a port's data segment, a listener's storage,
/// a connection between a sender and a receiver port) and every one of
/// them belongs to a process that exists. Such an object is left alone
/// whatever its age: its creator, one of them, may be alive and slow (a
/// reused pid errs toward keeping). An object with a dead port in its name
/// is garbage even if the other end lives: a connection is of use only
/// with both ends, and the dead end may be the creator that never finished
/// it (seen: a babblectl killed while it created its request connection
/// to babbled's server left it zero-size, which hangs every later open).
/// Objects of a service as a whole (its dynamic config) carry no pid and
/// are judged by age alone.
fn names_only_live_processes(name: &str, prefix: &str) -> bool {
    let stem = name
        .strip_prefix(prefix)
        .and_then(|r| r.split('.').next())
        .unwrap_or("");
    let pids: Vec<u32> = stem
        .split('_')
        .filter_map(|part| part.parse::<u128>().ok())
        .map(super::node_leftovers::pid_of)
        .filter(|&pid| pid != 0)
        .collect();
    !pids.is_empty()
        && pids
            .iter()
            .all(|&pid| super::node_leftovers::process_exists(pid))
}

/// How often [`spawn_janitor`] looks.
pub const JANITOR_EVERY: Duration = Duration::from_millis(250);

/// Starts a thread that, for the rest of the process's life (its orderly
/// stop included: dropping a node runs the dead-node clean-up too),
/// removes unfinished shared-memory objects
/// ([`remove_unfinished_shared_memory`], no waiting) every
/// [`JANITOR_EVERY`]. iceoryx2 0.10 waits without end for a
/// zero-size object that it opens (`MappingSizeIsZero` is retried past
/// its timeout), and it opens other processes' objects inside ordinary
/// calls: a publisher's `send`, a server's `receive`, a notifier's
/// `notify` (each connects to new peers first) and every node's creation
/// and drop (dead-node clean-up). A peer killed between creating such an
/// object and sizing it would hang the calling thread for good; the
/// removal makes iceoryx2's next retry see no object, so it creates a
/// fresh one or gives up, within [`UNFINISHED_GRACE`] + [`JANITOR_EVERY`].
/// The thread uses no IPC itself, so what it unblocks cannot block it.
/// Long-running programs (babbled, babble-sim serve) start one.
pub fn spawn_janitor() -> Option<std::thread::JoinHandle<()>> {
    let spawned = std::thread::Builder::new()
        .name("ipc-janitor".into())
        .spawn(|| {
            let config = Config::global_config();
            loop {
                log_unfinished(&remove_unfinished_shared_memory(config, false));
                std::thread::sleep(JANITOR_EVERY);
            }
        });
    match spawned {
        Ok(h) => Some(h),
        Err(e) => {
            tracing::warn!("no IPC janitor thread ({e}); a peer killed while it created an IPC object can stall this process until its next start");
            None
        }
    }
}

/// iceoryx2's dead-node cleanup, after [`remove_unfinished_shared_memory`]
/// (without waiting), then the nodes it cannot remove
/// ([`super::node_leftovers`]); `None` when a young unfinished object is
/// left, which the cleanup could hang on: try again later.
pub fn cleanup_dead_nodes<S: Service>(node: &Node<S>) -> Option<CleanupState> {
    let u = remove_unfinished_shared_memory(node.config(), false);
    log_unfinished(&u);
    if u.young > 0 {
        return None;
    }
    let state = node.try_cleanup_dead_nodes();
    super::node_leftovers::remove_and_log(node);
    remove_unfinished_services_and_log(node);
    Some(state)
}

/// The service hashes that nodes which may be alive (alive, another
/// user's, or half-written; the caller's own included) hold tags for.
fn tagged_hashes<S: Service>(node: &Node<S>) -> Option<std::collections::HashSet<String>> {
    let g = &node.config().global;
    let nodes_dir = to_path(g.root_path()).join(to_path(&g.node.directory));
    let (prefix, suffix) = (g.prefix.to_string(), g.node.service_tag_suffix.to_string());
    let mut hashes = std::collections::HashSet::new();
    let listed = Node::<S>::list(node.config(), |state| {
        let id = match &state {
            NodeState::Alive(v) => v.id().value(),
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => id.value(),
            NodeState::Dead(_) => return CallbackProgression::Continue,
        };
        if let Ok(entries) = std::fs::read_dir(nodes_dir.join(id.to_string())) {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if let Some(h) = n
                    .strip_prefix(&prefix)
                    .and_then(|r| r.strip_suffix(&suffix))
                {
                    hashes.insert(h.to_string());
                }
            }
        }
        CallbackProgression::Continue
    });
    listed.ok().map(|_| hashes)
}

/// Age from which [`remove_unfinished_services_and_log`] takes an
/// unfinished static config: longer than [`UNFINISHED_GRACE`], since
/// [`repair`] already handles the service being opened at once.
pub const SERVICE_SWEEP_GRACE: Duration = Duration::from_secs(10);

/// Removes the static configs that creators killed before they finalized
/// them left (still writable, older than [`SERVICE_SWEEP_GRACE`]) of services
/// that no node which may be alive holds a tag for, on every prefix:
/// [`repair`] does this for the one service being opened, and a prefix
/// that nobody opens again would otherwise keep them for good (seen after
/// the fault test: 12 in `/tmp/iceoryx2/services`). The argument is
/// [`repair`]'s: a creator tags a service before it writes the file.
/// Logs one line.
pub fn remove_unfinished_services_and_log<S: Service>(node: &Node<S>) -> usize {
    let g = &node.config().global;
    let Some(tagged) = tagged_hashes(node) else {
        return 0;
    };
    let dir = to_path(g.root_path()).join(to_path(&g.service.directory));
    let removed = unfinished_services_in(
        &dir,
        &g.prefix.to_string(),
        &g.service.static_config_storage_suffix.to_string(),
        SERVICE_SWEEP_GRACE,
        &tagged,
    );
    if let Some(first) = removed.first() {
        tracing::warn!(
            files = removed.len(),
            first = %first.display(),
            "removed static configs of IPC services that killed processes left half-created"
        );
    }
    removed.len()
}

fn unfinished_services_in(
    dir: &Path,
    prefix: &str,
    suffix: &str,
    grace: Duration,
    tagged: &std::collections::HashSet<String>,
) -> Vec<PathBuf> {
    super::node_leftovers::remove_old_files_in(dir, prefix, suffix, grace, &|hash, meta| {
        meta.is_file() && meta.permissions().mode() & 0o200 != 0 && !tagged.contains(hash)
    })
}

/// Logs what [`remove_unfinished_shared_memory`] removed.
pub fn log_unfinished(u: &Unfinished) {
    for p in &u.removed {
        tracing::warn!(
            file = %p.display(),
            "removed an unfinished IPC shared-memory object that a killed process left (a zero-size one hangs iceoryx2)"
        );
    }
}

/// What [`repair`] found and did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Repair {
    /// No static config for the service (nothing to repair: a retry
    /// creates it).
    Nothing,
    /// An unfinalized static config nobody is creating was removed.
    RemovedUnfinished(PathBuf),
    /// A finalized service whose creator died before it was complete was
    /// removed (static config, resources, dynamic config).
    RemovedOrphan(PathBuf),
    /// Live (or unknown-state) nodes hold a tag for the service: left alone.
    InUse {
        static_config: PathBuf,
        nodes: Vec<u128>,
    },
}

fn to_path(p: &impl core::fmt::Display) -> PathBuf {
    PathBuf::from(p.to_string())
}

/// The file iceoryx2 keeps a service's static config in.
pub fn static_config_path<S: Service>(
    config: &Config,
    name: &ServiceName,
    pattern: MessagingPattern,
) -> PathBuf {
    let hash = ServiceHash::new::<S::ServiceNameHasher>(name, pattern);
    let g = &config.global;
    to_path(g.root_path())
        .join(to_path(&g.service.directory))
        .join(format!(
            "{}{}{}",
            g.prefix,
            hash.as_str(),
            g.service.static_config_storage_suffix
        ))
}

/// Removes dead nodes' resources, then the service `name` if it is left
/// half-created and no node that may be alive holds a tag for it.
pub fn repair<S: Service>(
    node: &Node<S>,
    name: &ServiceName,
    pattern: MessagingPattern,
) -> Result<Repair, String> {
    let _ = cleanup_dead_nodes(node);
    let config = node.config();
    let file = static_config_path::<S>(config, name, pattern);
    let meta = match std::fs::metadata(&file) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Repair::Nothing),
        Err(e) => return Err(format!("cannot inspect {}: {e}", file.display())),
    };
    let users = taggers::<S>(node, name, pattern)?;
    if !users.is_empty() {
        return Ok(Repair::InUse {
            static_config: file,
            nodes: users,
        });
    }
    if meta.permissions().mode() & 0o200 != 0 {
        // Still writable: the creator died before it finalized the file;
        // nothing else of the service exists yet.
        match std::fs::remove_file(&file) {
            Ok(()) => Ok(Repair::RemovedUnfinished(file)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Repair::Nothing),
            Err(e) => Err(format!("cannot remove {}: {e}", file.display())),
        }
    } else {
        // SAFETY: no node that may be alive has a tag for the service, so
        // no process uses it (see the module doc).
        match unsafe { node.force_remove_service(name, pattern) } {
            Ok(_) => Ok(Repair::RemovedOrphan(file)),
            Err(e) => Err(format!(
                "cannot remove the half-created service '{}': {e:?}",
                name.as_str()
            )),
        }
    }
}

/// Nodes other than `node` that are alive, or whose state cannot be told
/// (another user's, half-written), and hold a tag for the service.
fn taggers<S: Service>(
    node: &Node<S>,
    name: &ServiceName,
    pattern: MessagingPattern,
) -> Result<Vec<u128>, String> {
    let config = node.config();
    let g = &config.global;
    let hash = ServiceHash::new::<S::ServiceNameHasher>(name, pattern);
    let tag = format!("{}{}{}", g.prefix, hash.as_str(), g.node.service_tag_suffix);
    let nodes_dir = to_path(g.root_path()).join(to_path(&g.node.directory));
    let own = node.id().value();
    let mut ids = Vec::new();
    Node::<S>::list(config, |state| {
        let id = match &state {
            NodeState::Alive(v) => v.id().value(),
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => id.value(),
            // Dead nodes were cleaned up above; one that could not be is
            // no user either.
            NodeState::Dead(_) => return CallbackProgression::Continue,
        };
        if id != own && nodes_dir.join(id.to_string()).join(&tag).exists() {
            ids.push(id);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| format!("cannot list the IPC nodes: {e:?}"))?;
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services;

    fn prefix(what: &str) -> String {
        format!("babble-unit-repair-{what}-{}", std::process::id())
    }

    /// What a creator killed between writing and finalizing its static
    /// config leaves: the file, still mode 0600.
    fn unfinished_static_config(node: &Node<ipc::Service>, n: &ServiceName) -> PathBuf {
        let f = static_config_path::<ipc::Service>(node.config(), n, MessagingPattern::Event);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(&f, b"service_hash = \"half\"\n").unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600)).unwrap();
        f
    }

    /// Only zero-size or write-only files with the prefix go, and only once
    /// older than the grace period; the young ones are reported with the
    /// time left.
    #[test]
    fn unfinished_objects_with_the_prefix_are_removed_once_old_enough() {
        let dir =
            std::env::temp_dir().join(format!("babble-unit-unfinished-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, bytes: &[u8]| {
            let p = dir.join(name);
            std::fs::write(&p, bytes).unwrap();
            p
        };
        let empty = write("iox2_a_1.dynamic", b"");
        let sized = write("iox2_b_2.dynamic", b"data");
        let other = write("other_c_3.dynamic", b"");
        let unfinalized = write("iox2_d_4.event_mgmt", b"data");
        std::fs::set_permissions(&unfinalized, std::fs::Permissions::from_mode(0o200)).unwrap();
        // A listener storage of this (live) process, and a connection
        // between two of its ports: kept whatever their age. A connection
        // with one dead end (pid 4,000,001 does not exist) goes.
        let own_id = (u128::from(std::process::id()) << 64) | 12345;
        let dead_id = (4_000_001u128 << 64) | 12345;
        let live = write(&format!("iox2_h_{own_id}.event_mgmt"), b"");
        let live_conn = write(&format!("iox2_h_{own_id}_{own_id}.connection"), b"");
        let half_dead_conn = write(&format!("iox2_h_{dead_id}_{own_id}.connection"), b"");
        let (removed, young) = remove_unfinished_in(&dir, "iox2_", Duration::from_secs(3600));
        assert!(removed.is_empty());
        assert_eq!(young.len(), 3);
        assert!(young[0] > Duration::from_secs(3590) && young[0] <= Duration::from_secs(3600));
        assert!(empty.exists() && unfinalized.exists());
        let (mut removed, young) = remove_unfinished_in(&dir, "iox2_", Duration::ZERO);
        removed.sort();
        let mut expected = vec![empty.clone(), unfinalized.clone(), half_dead_conn.clone()];
        expected.sort();
        assert_eq!(removed, expected);
        assert!(young.is_empty());
        assert!(!empty.exists() && !unfinalized.exists() && sized.exists() && other.exists());
        assert!(live.exists() && live_conn.exists() && !half_dead_conn.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unfinished_service_of_a_dead_creator_is_removed_and_created_anew() {
        let p = prefix("dead");
        let node = services::node::<ipc::Service>("repair-test").unwrap();
        let n = services::event_name(&p, "x").unwrap();
        let f = unfinished_static_config(&node, &n);
        // The bug this module repairs: iceoryx2 alone cannot open or create it.
        let plain = node.service_builder(&n).event().open_or_create();
        assert!(
            plain
                .as_ref()
                .err()
                .is_some_and(|e| format!("{e:?}").contains("HangsInCreation")),
            "setup does not reproduce the half-created service: {:?}",
            plain.err()
        );
        let ev = services::event(&node, &p, "x").expect("repaired and created");
        let meta = std::fs::metadata(&f).expect("the new service's static config");
        assert_eq!(
            meta.permissions().mode() & 0o777,
            0o400,
            "finalized by the new creator"
        );
        drop(ev);
        assert!(!f.exists(), "the new service is removed with its last user");
    }

    #[test]
    fn a_service_that_a_live_node_holds_is_left_alone() {
        let p = prefix("live");
        let node = services::node::<ipc::Service>("repair-test").unwrap();
        let other = services::node::<ipc::Service>("repair-other").unwrap();
        let n = services::event_name(&p, "x").unwrap();
        let f = unfinished_static_config(&node, &n);
        // The other node's tag: as if it were creating the service now.
        let g = &node.config().global;
        let hash = ServiceHash::new::<<ipc::Service as Service>::ServiceNameHasher>(
            &n,
            MessagingPattern::Event,
        );
        let tag = to_path(g.root_path())
            .join(to_path(&g.node.directory))
            .join(other.id().value().to_string())
            .join(format!(
                "{}{}{}",
                g.prefix,
                hash.as_str(),
                g.node.service_tag_suffix
            ));
        std::fs::write(&tag, b"").unwrap();
        assert_eq!(
            repair(&node, &n, MessagingPattern::Event).unwrap(),
            Repair::InUse {
                static_config: f.clone(),
                nodes: vec![other.id().value()]
            }
        );
        let e = services::event(&node, &p, "x").expect_err("refused");
        assert!(
            e.contains("may be alive hold it") && e.contains(&f.display().to_string()),
            "{e}"
        );
        assert!(f.exists(), "a live node's service is not touched");
        std::fs::remove_file(&tag).unwrap();
        std::fs::remove_file(&f).unwrap();
    }

    /// Only a writable (unfinished), old static config of an untagged
    /// service goes; a finalized one, a tagged one and a young one stay.
    #[test]
    fn unfinished_static_configs_of_untagged_services_are_removed() {
        let dir = std::env::temp_dir().join(format!("babble-unit-services-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = |h: &str, mode: u32| {
            let p = dir.join(format!("iox2_{h}.service"));
            std::fs::write(&p, b"x").unwrap();
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
            p
        };
        let (orphan, finalized, tagged) = (f("aa", 0o600), f("bb", 0o400), f("cc", 0o600));
        let tags: std::collections::HashSet<String> = ["cc".to_string()].into();
        assert!(unfinished_services_in(
            &dir,
            "iox2_",
            ".service",
            Duration::from_secs(3600),
            &tags
        )
        .is_empty());
        let removed = unfinished_services_in(&dir, "iox2_", ".service", Duration::ZERO, &tags);
        assert_eq!(removed, vec![orphan.clone()]);
        assert!(!orphan.exists() && finalized.exists() && tagged.exists());
        std::fs::set_permissions(&finalized, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nothing_to_repair_when_no_static_config_exists() {
        let p = prefix("none");
        let node = services::node::<ipc::Service>("repair-test").unwrap();
        let n = services::event_name(&p, "x").unwrap();
        assert_eq!(
            repair(&node, &n, MessagingPattern::Event).unwrap(),
            Repair::Nothing
        );
    }
}
