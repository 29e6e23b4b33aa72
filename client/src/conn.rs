//! The connection to one babbled instance (its service prefix) over iceoryx2:
//! request-response clients, the status subscriber and the event pair that
//! wakes the daemon's query thread (nothing busy-polls).

use crate::Failure;
use babble_protocol::services::{self, ANSWER, CONTROL, DEMO, FK, IK, QUERY, STATUS};
use babble_protocol::*;
use iceoryx2::port::client::Client as IoxClient;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::time::{Duration, Instant};

/// How long a request polls for its answer before it blocks on the answer
/// event: most IK/FK answers come within this, and polling saves the
/// futex wake-up of this process (the daemon's query thread still blocks;
/// only the caller's own core spins, at most this long per request).
pub const ANSWER_POLL: Duration = Duration::from_micros(30);

type Rr<Req, Resp> = IoxClient<ipc::Service, Req, (), Resp, ()>;

pub struct Conn {
    pub prefix: String,
    _node: Node<ipc::Service>,
    ik: Rr<IkRequest, KinematicsAnswer>,
    fk: Rr<FkRequest, KinematicsAnswer>,
    demo: Rr<Position, DemoVerdict>,
    control: Rr<ControlRequest, ControlAnswer>,
    status: Subscriber<ipc::Service, Status, ()>,
    query: Notifier<ipc::Service>,
    answers: Listener<ipc::Service>,
    /// How long a request polls for its answer before blocking.
    pub answer_poll: Duration,
}

fn io(prefix: &str, what: &str, e: impl Debug) -> Failure {
    Failure::NoDaemon(format!(
        "cannot open babble service '{what}' under prefix '{prefix}': {e:?}"
    ))
}

impl Conn {
    pub fn open(prefix: &str) -> Result<Conn, Failure> {
        let node =
            services::node::<ipc::Service>("babblectl").map_err(|e| io(prefix, "node", e))?;
        macro_rules! rr {
            ($req:ty, $resp:ty, $name:expr) => {
                services::reqresp::<_, $req, $resp>(&node, prefix, $name)
                    .map_err(|e| io(prefix, $name, e))?
                    .client_builder()
                    .create()
                    .map_err(|e| io(prefix, $name, e))?
            };
        }
        let c = Conn {
            prefix: prefix.to_string(),
            ik: rr!(IkRequest, KinematicsAnswer, IK),
            fk: rr!(FkRequest, KinematicsAnswer, FK),
            demo: rr!(Position, DemoVerdict, DEMO),
            control: rr!(ControlRequest, ControlAnswer, CONTROL),
            status: services::pubsub::<_, Status>(&node, prefix, STATUS, services::STATUS_BUFFER)
                .map_err(|e| io(prefix, STATUS, e))?
                .subscriber_builder()
                .create()
                .map_err(|e| io(prefix, STATUS, e))?,
            query: services::event(&node, prefix, QUERY)
                .map_err(|e| io(prefix, QUERY, e))?
                .notifier_builder()
                .create()
                .map_err(|e| io(prefix, QUERY, e))?,
            answers: services::event(&node, prefix, ANSWER)
                .map_err(|e| io(prefix, ANSWER, e))?
                .listener_builder()
                .create()
                .map_err(|e| io(prefix, ANSWER, e))?,
            _node: node,
            answer_poll: ANSWER_POLL,
        };
        Ok(c)
    }

    fn no_daemon(&self) -> Failure {
        Failure::NoDaemon(format!(
            "no babbled answers on prefix '{p}'. Start one, e.g. `babbled --scenario sim/scenarios/planar10.toml --state-dir DIR --sim --prefix {p}`, \
             or pick its prefix with --prefix. iceoryx2 connects only processes of the same Unix user \
             (not even root reaches another user's daemon): for the systemd service run `sudo -u babble babblectl …`.",
            p = self.prefix
        ))
    }

    /// The newest status, waiting up to `timeout` for one (the daemon
    /// publishes at ≥ 2 Hz).
    pub fn status(&self, timeout: Duration) -> Result<Status, Failure> {
        let deadline = Instant::now() + timeout;
        let mut last = None;
        loop {
            while let Some(s) = self
                .status
                .receive()
                .map_err(|e| io(&self.prefix, STATUS, e))?
            {
                last = Some(*s);
            }
            if let Some(s) = last {
                return Ok(s);
            }
            if Instant::now() > deadline {
                return Err(self.no_daemon());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The next status published after now.
    pub fn next_status(&self, timeout: Duration) -> Result<Status, Failure> {
        while self
            .status
            .receive()
            .map_err(|e| io(&self.prefix, STATUS, e))?
            .is_some()
        {}
        self.status(timeout)
    }

    fn ask<Req: Debug + Copy + ZeroCopySend, Resp: Debug + Copy + ZeroCopySend>(
        &self,
        client: &Rr<Req, Resp>,
        req: Req,
        timeout: Duration,
    ) -> Result<Resp, Failure> {
        let deadline = Instant::now() + timeout;
        let pending = client
            .send_copy(req)
            .map_err(|e| io(&self.prefix, "request", e))?;
        let _ = self.query.notify();
        let mut last_notify = Instant::now();
        let poll_until = last_notify + self.answer_poll;
        loop {
            if let Some(r) = pending
                .receive()
                .map_err(|e| io(&self.prefix, "answer", e))?
            {
                return Ok(*r);
            }
            if Instant::now() < poll_until {
                std::hint::spin_loop();
                continue;
            }
            if Instant::now() > deadline {
                return Err(self.no_daemon());
            }
            // The daemon connects to a new client on its next receive();
            // re-notify so that a request sent before that is picked up.
            if last_notify.elapsed() > Duration::from_millis(100) {
                let _ = self.query.notify();
                last_notify = Instant::now();
            }
            let _ = self.answers.timed_wait(|_| {}, Duration::from_millis(2));
        }
    }

    pub fn ik(&self, req: IkRequest) -> Result<KinematicsAnswer, Failure> {
        self.ask(&self.ik, req, Duration::from_secs(5))
    }

    pub fn fk(&self, q: &[f64]) -> Result<KinematicsAnswer, Failure> {
        let mut r = FkRequest {
            version: PROTOCOL_VERSION,
            joints: q.len() as u32,
            q: [0.0; MAX_JOINTS],
        };
        r.q[..q.len()].copy_from_slice(q);
        self.ask(&self.fk, r, Duration::from_secs(5))
    }

    pub fn demo(&self, x: &[f64]) -> Result<DemoVerdict, Failure> {
        self.ask(&self.demo, Position::new(x), Duration::from_secs(30))
    }

    pub fn control(
        &self,
        op: u32,
        index: u32,
        values: &[f64],
        name: &str,
    ) -> Result<ControlAnswer, Failure> {
        let mut r = ControlRequest {
            version: PROTOCOL_VERSION,
            op,
            count: values.len() as u32,
            index,
            values: [0.0; MAX_JOINTS],
            name: Text::new(name),
        };
        r.values[..values.len()].copy_from_slice(values);
        self.ask(&self.control, r, Duration::from_secs(10))
    }

    /// The solution branches: (name, home posture in rad), by index.
    pub fn branches(&self) -> Result<Vec<(String, Vec<f64>)>, Failure> {
        let mut out = Vec::new();
        loop {
            let a = self.control(op::BRANCH_INFO, out.len() as u32, &[], "")?;
            if a.status != answer::OK {
                return if out.is_empty() {
                    Err(Failure::Rejected(a.reason.as_string()))
                } else {
                    Ok(out)
                };
            }
            let n = (a.count as usize).min(MAX_JOINTS);
            out.push((a.reason.as_string(), a.values[..n].to_vec()));
        }
    }

    /// A paged listing (LIST_GOALS, CURVE, GOAL_INFO): `stride` values per
    /// entry; pages until the total in the answer's reason ("N …") is read.
    pub fn paged(&self, op: u32, stride: usize) -> Result<Vec<Vec<f64>>, Failure> {
        let mut out = Vec::new();
        loop {
            let a = self.control(op, out.len() as u32, &[], "")?;
            if a.status != answer::OK {
                return Err(Failure::Rejected(a.reason.as_string()));
            }
            let total: usize = a
                .reason
                .as_string()
                .split_whitespace()
                .next()
                .and_then(|t| t.parse().ok())
                .ok_or_else(|| {
                    Failure::Rejected(format!("unexpected answer '{}'", a.reason.as_string()))
                })?;
            let got = a.count as usize / stride;
            out.extend(a.values[..got * stride].chunks(stride).map(|c| c.to_vec()));
            if out.len() >= total || got == 0 {
                return Ok(out);
            }
        }
    }
}
