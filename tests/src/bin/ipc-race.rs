//! The two sides of tests/tests/ipc_cleanup_race.rs, as separate processes
//! (the removers judge by pid, so the sides must have their own).
//!
//! - `ipc-race create PREFIX SECONDS`: for SECONDS (longer, up to 6 ×, until
//!   it has done `MIN_ITERATIONS`), over and over, creates a
//!   node, babble's three kinds of service (publish-subscribe,
//!   request-response, event) on PREFIX with babble's QoS and a port of
//!   every kind, and passes one message through each; also does so through
//!   a set made at the start and kept. Any failure is printed and ends it
//!   with status 1. Prints `iterations N`.
//! - `ipc-race clean PREFIX SECONDS SEED`: for SECONDS (longer, up to 6 ×,
//!   until it has done `MIN_PASSES` and `MIN_KILLS`), keeps starting
//!   `ipc-race create PREFIX` children and killing them with SIGKILL at
//!   random moments (so there is always something half-created to remove),
//!   and in between runs every remover babble has: the node creation's
//!   clean-up, `repair::cleanup_dead_nodes`, `repair::repair` of each of
//!   PREFIX's services and `node_leftovers::remove_and_log`. Prints
//!   `passes N kills K removed R`.

use babble_protocol::{node_leftovers, repair, services};
use babble_tests::Rng;
use iceoryx2::prelude::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The fresh sets' services (babble allows one server per service, so the
/// kept set has its own, under `kept/`).
const SERVICES: [&str; 3] = ["race/topic", "race/call", "race/ring"];

/// The sending ports of one set of services.
struct Senders {
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, u64, ()>,
    client: iceoryx2::port::client::Client<ipc::Service, u64, (), u64, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
}

/// The receiving ports of one set of services.
struct Receivers {
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, u64, ()>,
    server: iceoryx2::port::server::Server<ipc::Service, u64, (), u64, ()>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

fn err(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> String {
    move |e| format!("{what}: {e:?}")
}

type Factories = (
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, u64, ()>,
    iceoryx2::service::port_factory::request_response::PortFactory<ipc::Service, u64, (), u64, ()>,
    iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
);

/// babble's three kinds of service, `<under>race/…` on `prefix`.
fn open(node: &Node<ipc::Service>, prefix: &str, under: &str) -> Result<Factories, String> {
    let s = |i: usize| format!("{under}{}", SERVICES[i]);
    Ok((
        services::pubsub::<_, u64>(node, prefix, &s(0), 4)?,
        services::reqresp::<_, u64, u64>(node, prefix, &s(1))?,
        services::event(node, prefix, &s(2))?,
    ))
}

fn senders(f: &Factories) -> Result<Senders, String> {
    Ok(Senders {
        publisher: f
            .0
            .publisher_builder()
            .create()
            .map_err(|e| err("publisher")(&e))?,
        client: f
            .1
            .client_builder()
            .create()
            .map_err(|e| err("client")(&e))?,
        notifier: f
            .2
            .notifier_builder()
            .create()
            .map_err(|e| err("notifier")(&e))?,
    })
}

fn receivers(f: &Factories) -> Result<Receivers, String> {
    Ok(Receivers {
        subscriber: f
            .0
            .subscriber_builder()
            .create()
            .map_err(|e| err("subscriber")(&e))?,
        server: f
            .1
            .server_builder()
            .create()
            .map_err(|e| err("server")(&e))?,
        listener: f
            .2
            .listener_builder()
            .create()
            .map_err(|e| err("listener")(&e))?,
    })
}

/// One message from `s` to `r` through each kind of service; each must
/// arrive.
fn exchange(s: &Senders, r: &Receivers, v: u64) -> Result<(), String> {
    s.publisher.send_copy(v).map_err(|e| err("publish")(&e))?;
    match r.subscriber.receive() {
        Ok(Some(x)) if *x == v => {}
        other => return Err(format!("subscribe: expected {v}, got {other:?}")),
    }
    let pending = s.client.send_copy(v).map_err(|e| err("request")(&e))?;
    match r.server.receive() {
        Ok(Some(x)) if *x == v => x.send_copy(v + 1).map_err(|e| err("respond")(&e))?,
        other => return Err(format!("serve: expected {v}, got {other:?}")),
    }
    match pending.receive() {
        Ok(Some(x)) if *x == v + 1 => {}
        other => return Err(format!("response: expected {}, got {other:?}", v + 1)),
    }
    s.notifier.notify().map_err(|e| err("notify")(&e))?;
    match r.listener.try_wait(|_| {}) {
        Ok(n) if n > 0 => Ok(()),
        other => Err(format!("listen: no event, got {other:?}")),
    }
}

/// Each iteration: a fresh node and fresh services with ports of every
/// kind, one message through them; one from fresh senders on the kept
/// services to the kept receivers (new ports open the kept ones' files by
/// name); one through the kept ports.
/// The least work each side does (tests/tests/ipc_cleanup_race.rs asserts
/// it): past SECONDS a side goes on until it has done this much, for at
/// most 5 × SECONDS more, so that a slow machine still exercises the race
/// (at 40 s, a CI run on 2 cores did 843 cleaner passes in 120 s).
pub const MIN_ITERATIONS: u64 = 1000;
pub const MIN_PASSES: u64 = 1000;
pub const MIN_KILLS: u64 = 100;

/// Whether a side goes on: before `end`, or short of its minimum and
/// before `end` + 5 × `secs`.
fn going(end: Instant, secs: f64, short: bool) -> bool {
    let now = Instant::now();
    now < end || (short && now < end + Duration::from_secs_f64(5.0 * secs))
}

fn create(prefix: &str, secs: f64) -> Result<u64, String> {
    let node = services::node::<ipc::Service>("race-creator")?;
    let kept_services = open(&node, prefix, "kept/")?;
    let (kept_s, kept_r) = (senders(&kept_services)?, receivers(&kept_services)?);
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut n = 0u64;
    while going(end, secs, n < MIN_ITERATIONS) {
        let at = |what: &str| {
            let what = what.to_string();
            move |e: String| format!("iteration {n}, {what}: {e}")
        };
        let fresh_node = services::node::<ipc::Service>("race-creator")?;
        let fresh = open(&fresh_node, prefix, "").map_err(at("fresh services"))?;
        let (s, r) = (
            senders(&fresh).map_err(at("fresh ports"))?,
            receivers(&fresh).map_err(at("fresh ports"))?,
        );
        exchange(&s, &r, n).map_err(at("fresh set"))?;
        let to_kept = open(&fresh_node, prefix, "kept/").map_err(at("kept services"))?;
        let s = senders(&to_kept).map_err(at("new senders to the kept set"))?;
        exchange(&s, &kept_r, n).map_err(at("new senders to the kept set"))?;
        exchange(&kept_s, &kept_r, n).map_err(at("kept set"))?;
        n += 1;
    }
    Ok(n)
}

fn clean(prefix: &str, secs: f64, seed: u64) -> Result<(u64, u64, usize), String> {
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut rng = Rng(seed | 1);
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let (mut passes, mut kills, mut removed) = (0u64, 0u64, 0usize);
    let mut child: Option<(std::process::Child, Instant)> = None;
    while going(end, secs, passes < MIN_PASSES || kills < MIN_KILLS) {
        if child
            .as_ref()
            .is_none_or(|(_, kill_at)| Instant::now() >= *kill_at)
        {
            if let Some((mut c, _)) = child.take() {
                let _ = c.kill();
                let _ = c.wait();
                kills += 1;
            }
            let c = Command::new(&me)
                .args(["create", prefix, "60"])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .map_err(|e| e.to_string())?;
            child = Some((c, Instant::now() + Duration::from_millis(rng.below(40))));
        }
        removed += remove_all(prefix)?;
        passes += 1;
    }
    if let Some((mut c, _)) = child {
        let _ = c.kill();
        let _ = c.wait();
        kills += 1;
    }
    // The last child was killed after the last pass: clean up after it too,
    // so that the test leaves nothing behind.
    removed += remove_all(prefix)?;
    Ok((passes, kills, removed))
}

/// One pass of every remover over PREFIX's services; the count removed.
fn remove_all(prefix: &str) -> Result<usize, String> {
    let mut removed = 0;
    // The node creation runs iceoryx2's dead-node clean-up and
    // node_leftovers (services::node).
    let node = services::node::<ipc::Service>("race-cleaner")?;
    let u = repair::remove_unfinished_shared_memory(node.config(), false);
    removed += u.removed.len();
    let _ = repair::cleanup_dead_nodes(&node);
    // The fresh services and the kept set (`open`'s `under`).
    for under in ["", "kept/"] {
        for (s, pattern) in SERVICES.iter().zip([
            MessagingPattern::PublishSubscribe,
            MessagingPattern::RequestResponse,
            MessagingPattern::Event,
        ]) {
            // A data service and its companion event service (`NAME/event`;
            // an event service is only that).
            let s = format!("{under}{s}");
            let mut names = vec![(services::event_name(prefix, &s)?, MessagingPattern::Event)];
            if pattern != MessagingPattern::Event {
                names.push((services::name(prefix, &s)?, pattern));
            }
            for (n, pattern) in names {
                if let Ok(r) = repair::repair(&node, &n, pattern) {
                    removed += usize::from(!matches!(
                        r,
                        repair::Repair::Nothing | repair::Repair::InUse { .. }
                    ));
                }
            }
        }
    }
    removed += node_leftovers::remove_and_log(&node);
    Ok(removed)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let usage = "usage: ipc-race create PREFIX SECONDS | ipc-race clean PREFIX SECONDS SEED";
    let (Some(role), Some(prefix)) = (a.get(1), a.get(2)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let secs: f64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let r = match role.as_str() {
        "create" => create(prefix, secs).map(|n| println!("iterations {n}")),
        "clean" => {
            let seed = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
            clean(prefix, secs, seed).map(|(p, k, r)| println!("passes {p} kills {k} removed {r}"))
        }
        _ => Err(usage.to_string()),
    };
    if let Err(e) = r {
        eprintln!("ipc-race {role}: {e}");
        std::process::exit(1);
    }
}
