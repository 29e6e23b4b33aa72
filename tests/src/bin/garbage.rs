//! Sends arbitrary bit patterns as every message type babbled receives
//! (state and demo_observed samples, ik/fk/demo/control requests), half of
//! them with a valid protocol version so validation has to look further.
//! For tests/tests/process/garbage.rs. Usage: garbage PREFIX SECONDS SEED
//! Prints how many messages of each kind it sent.

use babble_protocol::services::{self, CONTROL, DEMO, DEMO_OBSERVED, FK, IK, QUERY, STATE};
use babble_protocol::*;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545F4914F6CDD1D)
    }
}

/// A value of plain-old-data type `T` from random bytes.
fn garbage<T: Copy>(rng: &mut Rng) -> T {
    let mut bytes = vec![0u8; std::mem::size_of::<T>()];
    for b in bytes.iter_mut() {
        *b = rng.next() as u8;
    }
    if rng.next().is_multiple_of(2) {
        // every message starts with its u32 version
        bytes[..4].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    }
    // SAFETY: babble's messages are integers, floats and byte arrays only,
    // for which every bit pattern is a valid value.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr() as *const T) }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let prefix = a.get(1).expect("usage: garbage PREFIX SECONDS SEED");
    let secs: f64 = a.get(2).map_or(5.0, |s| s.parse().unwrap());
    let mut rng = Rng(a.get(3).map_or(1, |s| s.parse().unwrap()) | 1);
    let node = services::node::<ipc::Service>("babble-garbage").unwrap();
    let state = services::pubsub::<_, RobotState>(&node, prefix, STATE, services::STATE_BUFFER)
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap();
    let state_ev = services::event(&node, prefix, STATE)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let observed =
        services::pubsub::<_, Position>(&node, prefix, DEMO_OBSERVED, services::STATE_BUFFER)
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
    let observed_ev = services::event(&node, prefix, DEMO_OBSERVED)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let ik = services::reqresp::<_, IkRequest, KinematicsAnswer>(&node, prefix, IK)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    let fk = services::reqresp::<_, FkRequest, KinematicsAnswer>(&node, prefix, FK)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    let demo = services::reqresp::<_, Position, DemoVerdict>(&node, prefix, DEMO)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    let control = services::reqresp::<_, ControlRequest, ControlAnswer>(&node, prefix, CONTROL)
        .unwrap()
        .client_builder()
        .create()
        .unwrap();
    let query = services::event(&node, prefix, QUERY)
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let mut sent = [0u64; 6];
    let mut failed = 0u64;
    let end = Instant::now() + Duration::from_secs_f64(secs);
    while Instant::now() < end {
        let k = (rng.next() % 6) as usize;
        let ok = match k {
            0 => {
                state.send_copy(garbage::<RobotState>(&mut rng)).is_ok()
                    && state_ev.notify().is_ok()
            }
            1 => {
                observed.send_copy(garbage::<Position>(&mut rng)).is_ok()
                    && observed_ev.notify().is_ok()
            }
            // Requests: the pending answer is dropped at once (a client
            // that goes away mid-request is part of the garbage).
            2 => ik.send_copy(garbage::<IkRequest>(&mut rng)).is_ok(),
            3 => fk.send_copy(garbage::<FkRequest>(&mut rng)).is_ok(),
            4 => demo.send_copy(garbage::<Position>(&mut rng)).is_ok(),
            _ => control
                .send_copy(garbage::<ControlRequest>(&mut rng))
                .is_ok(),
        };
        if ok {
            sent[k] += 1;
        } else {
            failed += 1;
        }
        let _ = query.notify();
        std::thread::sleep(Duration::from_micros(200));
    }
    println!(
        "state {} demo_observed {} ik {} fk {} demo {} control {} failed {failed}",
        sent[0], sent[1], sent[2], sent[3], sent[4], sent[5]
    );
}
