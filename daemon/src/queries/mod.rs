//! The query thread: serves IK/FK from the model snapshot the loop publishes
//! (lock-free pointer swap, so queries never touch the loop's state), and
//! forwards demo and control requests to the loop over bounded channels.
//!
//! Solvers: the LLM of a branch (a direct inverse: one evaluation, one
//! solution branch, no forward model) and, with an OARBF, the net through
//! its output-feedback loop (Fig. 5.1.2): IK from a previous posture, FK
//! from a starting position. The default: with branches the learner found
//! itself, the LLM of the branch that reaches the target best (anchored
//! and checked against the observed samples), whether or not they feed an
//! OARBF; else the OARBF when there is one, else the active branch's LLM.

mod answers;
mod kinematics;
mod model;

use answers::kin_answer;
pub use answers::{control_answer, demo_verdict, save_failed_reason};
use kinematics::{fk, ik};
pub use model::{Model, Scratches, SharedModel};

use anyhow::{anyhow, Result};
use babble_protocol::services::{self, ANSWER, CONTROL, DEMO, FK, IK, QUERY};
use babble_protocol::validate::{validate, Control, Limits, Valid};
use babble_protocol::{
    answer, verdict, ControlAnswer, ControlRequest, DemoVerdict, FkRequest, IkRequest,
    KinematicsAnswer, Position, MAX_DIM,
};
use crossbeam::channel::{bounded, Receiver, Sender};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// A demonstration request waiting for its verdict.
type DemoRequest = ActiveRequest<ipc::Service, Position, (), DemoVerdict, ()>;

/// Requests the loop must handle (it owns the learner). Sent by value
/// through a channel; boxing the larger variant would allocate per request.
#[allow(clippy::large_enum_variant)]
pub enum ToLoop {
    Control(Control, Sender<ControlAnswer>),
    Demo {
        id: u64,
        goal: Vec<f64>,
    },
    /// An observed demonstration refused by validation (for status/logs).
    DemoRefused {
        reason: String,
    },
}

pub struct Channels {
    pub to_loop: Sender<ToLoop>,
    pub verdicts: Receiver<(u64, DemoVerdict)>,
}

pub fn channels() -> (Channels, Receiver<ToLoop>, Sender<(u64, DemoVerdict)>) {
    let (to_loop, from_queries) = bounded(64);
    let (verdict_tx, verdicts) = bounded(64);
    (Channels { to_loop, verdicts }, from_queries, verdict_tx)
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    prefix: String,
    joint_limits: Vec<[f64; 2]>,
    workspace: Vec<[f64; 2]>,
    model: SharedModel,
    ch: Channels,
    stop: Arc<AtomicBool>,
    ready: Sender<Result<(), String>>,
) -> Result<()> {
    let setup = || -> Result<_, String> {
        let node = services::node::<ipc::Service>("babbled-queries")?;
        let ik_srv = services::reqresp::<_, IkRequest, KinematicsAnswer>(&node, &prefix, IK)?
            .server_builder()
            .create()
            .map_err(|e| format!("ik server: {e:?}"))?;
        let fk_srv = services::reqresp::<_, FkRequest, KinematicsAnswer>(&node, &prefix, FK)?
            .server_builder()
            .create()
            .map_err(|e| format!("fk server: {e:?}"))?;
        let demo_srv = services::reqresp::<_, Position, DemoVerdict>(&node, &prefix, DEMO)?
            .server_builder()
            .create()
            .map_err(|e| format!("demo server: {e:?}"))?;
        let ctl_srv =
            services::reqresp::<_, ControlRequest, ControlAnswer>(&node, &prefix, CONTROL)?
                .server_builder()
                .create()
                .map_err(|e| format!("control server: {e:?}"))?;
        let observed = services::pubsub::<_, Position>(
            &node,
            &prefix,
            services::DEMO_OBSERVED,
            services::STATE_BUFFER,
        )?
        .subscriber_builder()
        .create()
        .map_err(|e| format!("demo_observed subscriber: {e:?}"))?;
        let wake = services::event(&node, &prefix, QUERY)?
            .listener_builder()
            .create()
            .map_err(|e| format!("query listener: {e:?}"))?;
        let answered = services::event(&node, &prefix, ANSWER)?
            .notifier_builder()
            .create()
            .map_err(|e| format!("answer notifier: {e:?}"))?;
        Ok((
            node, ik_srv, fk_srv, demo_srv, ctl_srv, observed, wake, answered,
        ))
    };
    let (_node, ik_srv, fk_srv, demo_srv, ctl_srv, observed, wake, answered) = match setup() {
        Ok(v) => {
            let _ = ready.send(Ok(()));
            v
        }
        Err(e) => {
            let _ = ready.send(Err(e.clone()));
            return Err(anyhow!(e));
        }
    };
    let limits = Limits {
        joints: joint_limits.len(),
        dim: workspace.len(),
        joint_limits: &joint_limits,
        workspace: &workspace,
    };
    let mut scratch = Scratches::new(joint_limits.len(), workspace.len());
    let mut waiting: Vec<(u64, DemoRequest)> = Vec::new();
    let mut next_id = 1u64;
    while !stop.load(Ordering::Relaxed) {
        match wake.timed_wait(|_| {}, Duration::from_millis(10)) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(anyhow!("waiting for queries: {e:?}")),
        }
        let mut sent = false;
        while let Some(req) = ik_srv.receive().map_err(|e| anyhow!("ik receive: {e:?}"))? {
            let a = match validate(&*req, &limits) {
                Ok(v) => ik(&model.load(), v, &mut scratch),
                Err(e) => kin_answer(answer::REJECTED, &e.to_string()),
            };
            req.send_copy(a).map_err(|e| anyhow!("ik answer: {e:?}"))?;
            sent = true;
        }
        while let Some(req) = fk_srv.receive().map_err(|e| anyhow!("fk receive: {e:?}"))? {
            let a = match validate(&*req, &limits) {
                Ok(v) => fk(&model.load(), v, &mut scratch),
                Err(e) => kin_answer(answer::REJECTED, &e.to_string()),
            };
            req.send_copy(a).map_err(|e| anyhow!("fk answer: {e:?}"))?;
            sent = true;
        }
        while let Some(req) = demo_srv
            .receive()
            .map_err(|e| anyhow!("demo receive: {e:?}"))?
        {
            match validate(&*req, &limits) {
                Ok(Valid::Goal(g)) => {
                    let id = next_id;
                    next_id += 1;
                    if ch
                        .to_loop
                        .try_send(ToLoop::Demo {
                            id,
                            goal: g.as_slice().to_vec(),
                        })
                        .is_ok()
                    {
                        waiting.push((id, req));
                    } else {
                        req.send_copy(demo_verdict(
                            verdict::REJECTED,
                            f64::NAN,
                            0.0,
                            0.0,
                            "busy: too many demonstrations waiting; try again",
                        ))
                        .map_err(|e| anyhow!("demo answer: {e:?}"))?;
                        sent = true;
                    }
                }
                Ok(_) => unreachable!("a position validates to a goal"),
                Err(e) => {
                    req.send_copy(demo_verdict(
                        verdict::REJECTED,
                        f64::NAN,
                        0.0,
                        0.0,
                        &e.to_string(),
                    ))
                    .map_err(|e| anyhow!("demo answer: {e:?}"))?;
                    sent = true;
                }
            }
        }
        while let Some(req) = ctl_srv
            .receive()
            .map_err(|e| anyhow!("control receive: {e:?}"))?
        {
            let a = match validate(&*req, &limits) {
                Ok(Valid::Control(c)) => {
                    let (tx, rx) = bounded(1);
                    if ch.to_loop.try_send(ToLoop::Control(c, tx)).is_err() {
                        control_answer(
                            answer::BUSY,
                            "busy: the control loop has too many requests queued",
                            &[],
                        )
                    } else {
                        rx.recv_timeout(Duration::from_secs(10))
                            .unwrap_or_else(|_| {
                                control_answer(
                                    answer::UNAVAILABLE,
                                    "the control loop did not answer within 10 s",
                                    &[],
                                )
                            })
                    }
                }
                Ok(_) => unreachable!("a control request validates to a control"),
                Err(e) => control_answer(answer::REJECTED, &e.to_string(), &[]),
            };
            req.send_copy(a)
                .map_err(|e| anyhow!("control answer: {e:?}"))?;
            sent = true;
        }
        // Goals the robot's perception saw a human reach: handled like demo
        // requests, the verdict goes to status and logs (nobody waits).
        while let Some(p) = observed
            .receive()
            .map_err(|e| anyhow!("demo_observed receive: {e:?}"))?
        {
            let msg = match validate(&*p, &limits) {
                Ok(Valid::Goal(g)) => {
                    let id = next_id;
                    next_id += 1;
                    ToLoop::Demo {
                        id,
                        goal: g.as_slice().to_vec(),
                    }
                }
                Ok(_) => unreachable!("a position validates to a goal"),
                Err(e) => ToLoop::DemoRefused {
                    reason: answers::demo_refused(&p.x[..(p.dim as usize).min(MAX_DIM)], &e),
                },
            };
            let _ = ch.to_loop.try_send(msg);
        }
        while let Ok((id, v)) = ch.verdicts.try_recv() {
            if let Some(pos) = waiting.iter().position(|(i, _)| *i == id) {
                let (_, req) = waiting.swap_remove(pos);
                req.send_copy(v)
                    .map_err(|e| anyhow!("demo answer: {e:?}"))?;
                sent = true;
            }
        }
        if sent {
            answered
                .notify()
                .map_err(|e| anyhow!("answer notify: {e:?}"))?;
        }
    }
    Ok(())
}
