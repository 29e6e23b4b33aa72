//! Service names and QoS, defined once for every process.
//!
//! Every data service `P/NAME` has a companion event service `P/NAME/event`
//! that senders notify after sending, so receivers wait on events instead of
//! polling (2 cores).

use iceoryx2::prelude::*;

/// Service-name suffixes under the prefix.
pub const COMMAND: &str = "command";
pub const STATE: &str = "state";
pub const DEMO: &str = "demo";
pub const DEMO_OBSERVED: &str = "demo_observed";
pub const IK: &str = "ik";
pub const FK: &str = "fk";
pub const CONTROL: &str = "control";
pub const STATUS: &str = "status";

pub fn name(prefix: &str, service: &str) -> Result<ServiceName, String> {
    let s = format!("{prefix}/{service}");
    ServiceName::new(&s).map_err(|e| format!("invalid service name '{s}': {e:?}"))
}

pub fn event_name(prefix: &str, service: &str) -> Result<ServiceName, String> {
    name(prefix, &format!("{service}/event"))
}

/// Queue depths. Pub-sub services never block a sender (safe overflow drops
/// the oldest sample); request-response clients get at most this many
/// requests in flight.
pub const STATE_BUFFER: usize = 16;
pub const COMMAND_BUFFER: usize = 16;
pub const STATUS_BUFFER: usize = 4;
pub const MAX_CLIENTS: usize = 32;
pub const MAX_ACTIVE_REQUESTS: usize = 8;
pub const MAX_SUBSCRIBERS: usize = 16;
pub const MAX_NODES: usize = 64;
pub const MAX_PUBLISHERS: usize = 2;
pub const MAX_SERVERS: usize = 1;
pub const RESPONSE_BUFFER: usize = 2;
/// Notifiers per event service: every client plus the daemon's own.
pub const MAX_NOTIFIERS: usize = MAX_CLIENTS + 4;

use super::repair::{self, Repair};
pub use super::stop::{give_up_when, stop_requested, STOPPED};
use core::fmt::Debug;
use iceoryx2::service::port_factory::{
    event as ev, publish_subscribe as ps, request_response as rr,
};

/// Error text for an operator: names the service and the usual causes.
fn open_error(name: &ServiceName, e: impl Debug) -> String {
    format!(
        "cannot open IPC service '{}': {e:?} (another babble version running, or processes of different Unix users? iceoryx2 connects only processes of the same user)",
        name.as_str()
    )
}

/// Open-or-create errors that mean "left half-created": a creator died
/// before it finished (see [`super::repair`]).
pub trait HalfCreated {
    fn half_created(&self) -> bool;
}

impl HalfCreated
    for iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError
{
    fn half_created(&self) -> bool {
        use iceoryx2::service::builder::publish_subscribe::{
            PublishSubscribeCreateError as C, PublishSubscribeOpenError as O,
        };
        matches!(
            self,
            Self::PublishSubscribeOpenError(O::HangsInCreation)
                | Self::PublishSubscribeCreateError(
                    C::HangsInCreation | C::IsBeingCreatedByAnotherInstance
                )
                | Self::SystemInFlux
        )
    }
}

impl HalfCreated
    for iceoryx2::service::builder::request_response::RequestResponseOpenOrCreateError
{
    fn half_created(&self) -> bool {
        use iceoryx2::service::builder::request_response::{
            RequestResponseCreateError as C, RequestResponseOpenError as O,
        };
        matches!(
            self,
            Self::RequestResponseOpenError(O::HangsInCreation)
                | Self::RequestResponseCreateError(
                    C::HangsInCreation | C::IsBeingCreatedByAnotherInstance
                )
                | Self::SystemInFlux
        )
    }
}

impl HalfCreated for iceoryx2::service::builder::event::EventOpenOrCreateError {
    fn half_created(&self) -> bool {
        use iceoryx2::service::builder::event::{EventCreateError as C, EventOpenError as O};
        matches!(
            self,
            Self::EventOpenError(O::HangsInCreation)
                | Self::EventCreateError(C::IsBeingCreatedByAnotherInstance)
                | Self::SystemInFlux
        )
    }
}

/// Repairs before giving up on a half-created service.
const REPAIRS: usize = 3;

/// `open()` (an `open_or_create`); if the service is left half-created by a
/// killed process, removes it when nobody uses it ([`super::repair`]) and
/// tries again.
fn open_or_repair<S: Service, F, E: Debug + HalfCreated>(
    node: &Node<S>,
    n: &ServiceName,
    pattern: MessagingPattern,
    mut open: impl FnMut() -> Result<F, E>,
) -> Result<F, String> {
    let mut last = match open() {
        Ok(f) => return Ok(f),
        Err(e) if e.half_created() => e,
        Err(e) => return Err(open_error(n, e)),
    };
    for _ in 0..REPAIRS {
        if stop_requested() {
            return Err(STOPPED.into());
        }
        match repair::repair(node, n, pattern).map_err(|r| format!("{}; {r}", open_error(n, &last)))? {
            Repair::InUse { static_config, nodes } => {
                return Err(format!(
                    "cannot open IPC service '{}': {last:?}: it is half-created and IPC node(s) {nodes:?} that may be alive hold it; stop the other process on this prefix (or use another --prefix); if none runs, remove {}",
                    n.as_str(),
                    static_config.display()
                ))
            }
            Repair::RemovedUnfinished(p) | Repair::RemovedOrphan(p) => tracing::warn!(
                service = n.as_str(),
                file = %p.display(),
                "removed an IPC service that a killed process had left half-created"
            ),
            Repair::Nothing => {}
        }
        match open() {
            Ok(f) => return Ok(f),
            Err(e) if e.half_created() => last = e,
            Err(e) => return Err(open_error(n, e)),
        }
    }
    Err(format!(
        "{} (still half-created after {REPAIRS} repairs; if no process uses this prefix, remove {})",
        open_error(n, last),
        repair::static_config_path::<S>(node.config(), n, pattern).display()
    ))
}

/// A publish-subscribe service with babble's QoS.
pub fn pubsub<S: Service, T: Debug + ZeroCopySend + 'static>(
    node: &Node<S>,
    prefix: &str,
    service: &str,
    buffer: usize,
) -> Result<ps::PortFactory<S, T, ()>, String> {
    let n = name(prefix, service)?;
    open_or_repair(node, &n, MessagingPattern::PublishSubscribe, || {
        node.service_builder(&n)
            .publish_subscribe::<T>()
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .subscriber_max_buffer_size(buffer)
            .history_size(0)
            .enable_safe_overflow(true)
            .max_nodes(MAX_NODES)
            .open_or_create()
    })
}

/// A request-response service with babble's QoS.
pub fn reqresp<
    S: Service,
    Req: Debug + ZeroCopySend + 'static,
    Resp: Debug + ZeroCopySend + 'static,
>(
    node: &Node<S>,
    prefix: &str,
    service: &str,
) -> Result<rr::PortFactory<S, Req, (), Resp, ()>, String> {
    let n = name(prefix, service)?;
    open_or_repair(node, &n, MessagingPattern::RequestResponse, || {
        node.service_builder(&n)
            .request_response::<Req, Resp>()
            .max_servers(MAX_SERVERS)
            .max_clients(MAX_CLIENTS)
            .max_active_requests_per_client(MAX_ACTIVE_REQUESTS)
            .max_response_buffer_size(RESPONSE_BUFFER)
            .enable_safe_overflow_for_requests(true)
            .enable_safe_overflow_for_responses(true)
            .max_nodes(MAX_NODES)
            .open_or_create()
    })
}

/// The event companion of a data service.
pub fn event<S: Service>(
    node: &Node<S>,
    prefix: &str,
    service: &str,
) -> Result<ev::PortFactory<S>, String> {
    let n = event_name(prefix, service)?;
    open_or_repair(node, &n, MessagingPattern::Event, || {
        node.service_builder(&n)
            .event()
            .max_notifiers(MAX_NOTIFIERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .open_or_create()
    })
}

/// A node of babble: iceoryx2's own signal handling off (the programs handle
/// SIGINT/SIGTERM themselves).
pub fn node<S: Service>(name: &str) -> Result<Node<S>, String> {
    let n = NodeName::new(name).map_err(|e| format!("invalid node name '{name}': {e:?}"))?;
    // The creation's dead-node cleanup would hang on these (see there).
    repair::log_unfinished(&repair::remove_unfinished_shared_memory(
        Config::global_config(),
        true,
    ));
    if stop_requested() {
        return Err(STOPPED.into());
    }
    let node = NodeBuilder::new()
        .name(&n)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| format!("cannot create IPC node '{name}': {e:?} (iceoryx2 connects only processes of the same Unix user)"))?;
    // After the creation's own dead-node cleanup: what it cannot remove.
    super::node_leftovers::remove_and_log(&node);
    repair::remove_unfinished_services_and_log(&node);
    Ok(node)
}

/// Event-only services: clients notify QUERY after sending any request; the
/// daemon notifies ANSWER after any response (clients wait on it).
pub const QUERY: &str = "query";
pub const ANSWER: &str = "answer";
