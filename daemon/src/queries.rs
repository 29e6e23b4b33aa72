//! The query thread: serves IK/FK from the model snapshot the loop publishes
//! (lock-free pointer swap, so queries never touch the loop's state), and
//! forwards demo and control requests to the loop over bounded channels.

use anyhow::{anyhow, Result};
use arc_swap::ArcSwap;
use babble::llm::{Llm, Scratch};
use babble::protocol::services::{self, ANSWER, CONTROL, DEMO, FK, IK, QUERY};
use babble::protocol::validate::{validate, Control, Limits, Valid};
use babble::protocol::{
    answer, solver, verdict, ControlAnswer, ControlRequest, DemoVerdict, FkRequest, IkRequest,
    KinematicsAnswer, Position, Text, MAX_DIM, MAX_JOINTS, PROTOCOL_VERSION,
};
use crossbeam::channel::{bounded, Receiver, Sender};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::port::listener::ListenerWaitError;
use iceoryx2::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// What queries are answered from; replaced wholesale by the loop.
pub struct Model {
    pub llm: Llm,
    pub joint_limits: Vec<[f64; 2]>,
}

pub type SharedModel = Arc<ArcSwap<Model>>;

/// Requests the loop must handle (it owns the learner).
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

pub fn control_answer(status: u32, reason: &str, values: &[f64]) -> ControlAnswer {
    let mut a = ControlAnswer {
        version: PROTOCOL_VERSION,
        status,
        count: values.len().min(MAX_JOINTS) as u32,
        _pad: 0,
        values: [0.0; MAX_JOINTS],
        reason: Text::new(reason),
    };
    a.values[..a.count as usize].copy_from_slice(&values[..a.count as usize]);
    a
}

fn kin_answer(status: u32, reason: &str) -> KinematicsAnswer {
    KinematicsAnswer {
        version: PROTOCOL_VERSION,
        status,
        joints: 0,
        dim: 0,
        q: [0.0; MAX_JOINTS],
        x: [f64::NAN; MAX_DIM],
        iterations: 0,
        converged: 0,
        solver: solver::LLM,
        branch: 0,
        outside_learned: 0,
        _pad: 0,
        reason: Text::new(reason),
    }
}

pub fn demo_verdict(kind: u32, error_m: f64, nd: f64, nnd: f64, reason: &str) -> DemoVerdict {
    DemoVerdict {
        version: PROTOCOL_VERSION,
        verdict: kind,
        error_m,
        nd,
        nnd,
        reason: Text::new(reason),
    }
}

/// IK by the LLM: Ĝ(x*) clamped to the joint limits. The LLM is a direct
/// inverse (one evaluation, no iteration, one branch) and has no forward
/// model, so the predicted position is NaN until the OARBF (issue #5).
fn ik(model: &Model, v: Valid, scratch: &mut Scratch, out: &mut [f64]) -> KinematicsAnswer {
    let Valid::Ik {
        x,
        solver: s,
        branch,
        ..
    } = v
    else {
        unreachable!()
    };
    if s == solver::OARBF {
        return kin_answer(
            answer::UNAVAILABLE,
            "the OARBF solver is not in this build yet (issue #5); use the LLM",
        );
    }
    if let Some(b) = branch.filter(|&b| b != 0) {
        return kin_answer(
            answer::REJECTED,
            &format!("no branch {b}: this daemon has one solution branch (0)"),
        );
    }
    let m = model.llm.output_dim();
    if model
        .llm
        .predict_into(x.as_slice(), &mut out[..m], scratch)
        .is_err()
    {
        return kin_answer(answer::REJECTED, "target has the wrong dimension");
    }
    babble::babbling::clamp_to_limits(&mut out[..m], &model.joint_limits);
    let mut a = kin_answer(answer::OK, "");
    a.joints = m as u32;
    a.q[..m].copy_from_slice(&out[..m]);
    a.dim = x.as_slice().len() as u32;
    a.iterations = 1;
    a.converged = 1;
    let d = model
        .llm
        .nearest_distance(x.as_slice())
        .unwrap_or(f64::INFINITY);
    if d > 2.0 * model.llm.radius() {
        a.outside_learned = 1;
        a.reason = Text::new(&format!(
            "target is {:.0} mm from the nearest learned prototype: the answer is an extrapolation",
            d * 1e3
        ));
    }
    a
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
    let mut scratch = Scratch::default();
    let mut out = vec![0.0; joint_limits.len()];
    let mut waiting: Vec<(
        u64,
        ActiveRequest<ipc::Service, Position, (), DemoVerdict, ()>,
    )> = Vec::new();
    let mut next_id = 1u64;
    while !stop.load(Ordering::Relaxed) {
        match wake.timed_wait(|_| {}, Duration::from_millis(10)) {
            Ok(_) | Err(ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(anyhow!("waiting for queries: {e:?}")),
        }
        let mut sent = false;
        while let Some(req) = ik_srv.receive().map_err(|e| anyhow!("ik receive: {e:?}"))? {
            let a = match validate(&*req, &limits) {
                Ok(v) => ik(&model.load(), v, &mut scratch, &mut out),
                Err(e) => kin_answer(answer::REJECTED, &e.to_string()),
            };
            req.send_copy(a).map_err(|e| anyhow!("ik answer: {e:?}"))?;
            sent = true;
        }
        while let Some(req) = fk_srv.receive().map_err(|e| anyhow!("fk receive: {e:?}"))? {
            let a = match validate(&*req, &limits) {
                Ok(_) => kin_answer(
                    answer::UNAVAILABLE,
                    "FK needs the OARBF network (issue #5): the LLM learns only the inverse",
                ),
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
                    reason: format!(
                        "observed demonstration {:?} rejected: {e}",
                        &p.x[..(p.dim as usize).min(MAX_DIM)]
                    ),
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
