//! Test helper: creates and removes babbled's own services (the query
//! request-response services, the status publisher, the wake-up events) on
//! PREFIX, over and over, until killed. A kill -9 at a random moment leaves
//! one of them half-created far more often than a kill of babbled does
//! (whose start-up spends only a few milliseconds creating services), so
//! the durability test can make that state on purpose.

use babble::protocol::messages::*;
use babble::protocol::services::{self, *};
use iceoryx2::prelude::*;

fn main() -> Result<(), String> {
    // Dies with the test that spawned it, even if that test panics.
    // SAFETY: prctl with integer arguments only.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
    let prefix = std::env::args()
        .nth(1)
        .ok_or("usage: create-services-forever PREFIX")?;
    let node = services::node::<ipc::Service>("create-services-forever")?;
    loop {
        drop(services::reqresp::<_, IkRequest, KinematicsAnswer>(
            &node, &prefix, IK,
        )?);
        drop(services::reqresp::<_, FkRequest, KinematicsAnswer>(
            &node, &prefix, FK,
        )?);
        drop(services::reqresp::<_, Position, DemoVerdict>(
            &node, &prefix, DEMO,
        )?);
        drop(services::reqresp::<_, ControlRequest, ControlAnswer>(
            &node, &prefix, CONTROL,
        )?);
        drop(services::pubsub::<_, Status>(
            &node,
            &prefix,
            STATUS,
            STATUS_BUFFER,
        )?);
        for ev in [QUERY, ANSWER, STATUS] {
            drop(services::event(&node, &prefix, ev)?);
        }
    }
}
