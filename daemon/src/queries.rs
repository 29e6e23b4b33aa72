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

use crate::learner::Learner;
use anyhow::{anyhow, Result};
use arc_swap::ArcSwap;
use babble::anchors::Anchors;
use babble::branches::BranchChooser;
use babble::forward_check::{Checked, ForwardCheck};
use babble::llm::{Llm, Scratch};
use babble::oarbf::{Oarbf, Query, QueryParams};
use babble_protocol::services::{self, ANSWER, CONTROL, DEMO, FK, IK, QUERY};
use babble_protocol::validate::{validate, Control, Limits, Valid};
use babble_protocol::{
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

/// One solution branch as queries see it.
pub struct BranchModel {
    /// Home posture (rad) and where the robot observed it (m).
    pub q_home: Vec<f64>,
    pub x_home: Vec<f64>,
    pub llm: Llm,
    /// (samples, epoch) of the branch's learner when copied: a branch whose
    /// pair is unchanged is shared with the next snapshot, not copied.
    pub version: [u64; 2],
}

/// What queries are answered from; replaced wholesale by the loop.
pub struct Model {
    pub branches: Vec<Arc<BranchModel>>,
    /// The exploring branch.
    pub active: usize,
    pub net: Option<Arc<Oarbf>>,
    /// With branch discovery: which branch answers a target by default.
    pub chooser: Option<Arc<BranchChooser>>,
    /// With branch discovery: the observed samples LLM answers are
    /// anchored on (`babble::anchors`), copied once per epoch, and the
    /// learner's epoch when copied.
    /// With the anchors' index for the forward check of the default
    /// answer (`babble::forward_check`).
    pub anchors: Option<(u64, Arc<Anchors>, Arc<ForwardCheck>)>,
    pub query: QueryParams,
    pub joint_limits: Vec<[f64; 2]>,
    /// The robot's latest measured posture (rad) and observed position
    /// (m); empty before the first state.
    pub q_now: Vec<f64>,
    pub x_now: Vec<f64>,
}

impl Model {
    /// A snapshot of the learner. Branches that did not change since
    /// `prev` (all but the active one and the one active in `prev`) are
    /// shared with it, not copied.
    pub fn of(
        learner: &Learner,
        prev: Option<&Model>,
        query: QueryParams,
        joint_limits: &[[f64; 2]],
        q_now: &[f64],
        x_now: &[f64],
    ) -> Model {
        let fresh = |q: &[f64], x: &[f64], llm: &Llm| {
            Arc::new(BranchModel {
                q_home: q.to_vec(),
                x_home: x.to_vec(),
                llm: llm.clone(),
                version: [0, 0],
            })
        };
        let mut chooser = None;
        let mut anchors = None;
        let (branches, active, net) = match learner {
            Learner::Single(gb) => (vec![fresh(&[], &[], gb.llm())], 0, None),
            // A branch is copied when it learned since `prev` (several may
            // have explored between two snapshots, or returned to a snapshot).
            Learner::Branching(b) => {
                chooser = Some(Arc::new(b.chooser()));
                anchors = match prev.and_then(|p| p.anchors.as_ref()) {
                    Some((e, a, c)) if *e == b.epoch() => Some((*e, a.clone(), c.clone())),
                    _ => Some((
                        b.epoch(),
                        Arc::new(b.anchors().clone()),
                        Arc::new(b.forward_check()),
                    )),
                };
                let branches = (0..b.branch_count())
                    .map(|k| {
                        let gb = b.branch(k);
                        let version = [gb.samples(), gb.epoch()];
                        match prev.and_then(|p| p.branches.get(k)) {
                            Some(m) if m.version == version && m.llm.len() == gb.llm().len() => {
                                m.clone()
                            }
                            _ => {
                                let (q, x) = b.home(k);
                                Arc::new(BranchModel {
                                    q_home: q.to_vec(),
                                    x_home: x.to_vec(),
                                    llm: gb.llm().clone(),
                                    version,
                                })
                            }
                        }
                    })
                    .collect();
                (branches, b.active(), b.net().map(|n| Arc::new(n.clone())))
            }
            Learner::Assoc(a) => {
                let keep = prev.filter(|p| p.branches.len() == a.branches().len());
                let branches = a
                    .branches()
                    .iter()
                    .enumerate()
                    .map(|(k, b)| match keep {
                        Some(p) if k != a.active() && k != p.active => p.branches[k].clone(),
                        _ => fresh(&b.q_home, &b.x_home, b.gb.llm()),
                    })
                    .collect();
                (branches, a.active(), Some(Arc::new(a.net().clone())))
            }
        };
        Model {
            branches,
            active,
            net,
            chooser,
            anchors,
            query,
            joint_limits: joint_limits.to_vec(),
            q_now: q_now.to_vec(),
            x_now: x_now.to_vec(),
        }
    }

    /// The branch whose home posture is nearest to `q`, each joint scaled
    /// by its range (the branch an answer lies in).
    fn nearest_branch(&self, q: &[f64]) -> usize {
        let d = |h: &[f64]| -> f64 {
            h.iter()
                .zip(q)
                .zip(&self.joint_limits)
                .map(|((a, b), [lo, hi])| ((a - b) / (hi - lo)).powi(2))
                .sum()
        };
        (0..self.branches.len())
            .min_by(|&a, &b| d(&self.branches[a].q_home).total_cmp(&d(&self.branches[b].q_home)))
            .unwrap_or(0)
    }

    /// Whether `x` (m) lies more than 2r from every branch's prototypes.
    fn outside_learned(&self, x: &[f64]) -> Option<f64> {
        let d = self
            .branches
            .iter()
            .filter_map(|b| b.llm.nearest_distance(x).ok())
            .fold(f64::INFINITY, f64::min);
        let r = self.branches[self.active].llm.radius();
        (d > 2.0 * r).then_some(d)
    }
}

/// Scratch space of the query thread: nothing is allocated per query
/// (the OARBF buffers grow only when the net outgrows them).
pub struct Scratches {
    llm: Scratch,
    net: Query,
    q: Vec<f64>,
    x: Vec<f64>,
    start: Vec<f64>,
    x_from: Vec<f64>,
}

impl Scratches {
    pub fn new(joints: usize, dim: usize) -> Self {
        Scratches {
            llm: Scratch::default(),
            net: Query::new(QueryParams::default(), joints + dim, 1024),
            q: vec![0.0; joints],
            x: vec![0.0; dim],
            start: vec![0.0; joints.max(dim)],
            x_from: vec![0.0; dim],
        }
    }
}

pub type SharedModel = Arc<ArcSwap<Model>>;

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

/// The reason of a default IK answer the forward check replaced: both
/// distances (m, printed in mm), in one [`Text`] whole.
fn observed_reason(distance_m: f64, branch: usize, predicted_m: f64) -> Text {
    Text::new(&format!(
        "the observed posture nearest the target ({:.1} mm away): branch {branch}'s answer was predicted to land {:.1} mm away",
        distance_m * 1e3,
        predicted_m * 1e3
    ))
}

fn outside_note(model: &Model, a: &mut KinematicsAnswer, x: &[f64]) {
    if let Some(d) = model.outside_learned(x) {
        a.outside_learned = 1;
        a.reason = Text::new(&format!(
            "target is {:.0} mm from the nearest learned prototype: the answer is an extrapolation",
            d * 1e3
        ));
    }
}

/// IK (answer in rad, clamped to the joint limits). LLM: Ĝ(x*) of the
/// requested branch (default the active one), one evaluation, no predicted
/// position (NaN). OARBF: the feedback loop from the request's posture, or
/// else the requested branch's home posture, or else the robot's current
/// posture; the answer carries the net's predicted position, its iterations
/// and convergence, and the branch whose home is nearest to it. Tracked
/// (`track` > 0): the target moves from the start posture's position (the
/// branch's x_home, the robot's observed position, or for a given posture
/// the net's own FK of it) to x* in that many steps.
fn ik(model: &Model, v: Valid, s: &mut Scratches) -> KinematicsAnswer {
    let Valid::Ik {
        x,
        from,
        solver: want,
        branch,
        track,
    } = v
    else {
        unreachable!()
    };
    let x = x.as_slice();
    let nb = model.branches.len();
    if let Some(b) = branch.filter(|&b| b as usize >= nb) {
        return kin_answer(
            answer::REJECTED,
            &format!("no branch {b}: there are {nb} (babblectl home list)"),
        );
    }
    let use_net = match (want, &model.net) {
        (solver::OARBF, None) => {
            return kin_answer(
                answer::UNAVAILABLE,
                "no OARBF: this scenario has no [oarbf] section; use --solver llm",
            )
        }
        (solver::LLM, _) => None,
        // With branches found by the learner, the default is the LLM of
        // the branch that reaches x best (docs/design-choices.md).
        (solver::DEFAULT, _) if model.chooser.is_some() => None,
        (_, net) => net.as_deref(),
    };
    if track > 0 && use_net.is_none() {
        return kin_answer(
            answer::REJECTED,
            "tracking applies to the OARBF's feedback loop, not to the LLM",
        );
    }
    let m = model.joint_limits.len();
    let mut a = kin_answer(answer::OK, "");
    a.joints = m as u32;
    a.dim = x.len() as u32;
    match use_net {
        None => {
            let b = branch.map_or_else(
                || {
                    model.chooser.as_ref().map_or(model.active, |c| {
                        c.branch_for(x, model.anchors.as_ref().map(|(_, a, _)| &**a))
                    })
                },
                |b| b as usize,
            );
            // Anchored on the branch's sample observed nearest to x.
            if babble::anchors::anchored_into(
                &model.branches[b].llm,
                model.anchors.as_ref().map(|(_, a, _)| &**a),
                b as u16,
                x,
                &mut s.q[..m],
                &mut s.start[..m],
                &mut s.llm,
            )
            .is_err()
            {
                return kin_answer(answer::REJECTED, "target has the wrong dimension");
            }
            a.branch = b as u32;
            if let Some((_, anchors, check)) = &model.anchors {
                // The default answer is checked against the observed
                // samples; a branch asked for by name is answered as is.
                if branch.is_none() {
                    babble::babbling::clamp_to_limits(&mut s.q[..m], &model.joint_limits);
                    if let Checked::Observed {
                        branch: ob,
                        distance_m,
                        predicted_m,
                    } = check.check(anchors, x, &mut s.q[..m])
                    {
                        a.branch = ob as u32;
                        a.reason = observed_reason(distance_m, b, predicted_m);
                    }
                }
            }
            a.iterations = 1;
            a.converged = 1;
            a.solver = solver::LLM;
        }
        Some(net) => {
            let n = x.len();
            let home = |b: usize| {
                (
                    &model.branches[b].q_home[..],
                    Some(&model.branches[b].x_home[..]),
                )
            };
            let (start, x_start): (&[f64], Option<&[f64]>) = match (from, branch) {
                (Some(q), _) => {
                    s.start[..m].copy_from_slice(q.as_slice());
                    (&s.start[..m], None)
                }
                (None, Some(b)) => home(b as usize),
                (None, None) if model.q_now.len() == m => (
                    &model.q_now,
                    (model.x_now.len() == n).then_some(&model.x_now[..]),
                ),
                (None, None) => home(model.active),
            };
            s.net.params = model.query;
            let r = if track == 0 {
                s.net.ik(net, x, start, &mut s.q[..m], &mut s.x[..n])
            } else {
                let from_x = match x_start {
                    Some(p) => {
                        s.x_from[..n].copy_from_slice(p);
                        Ok(())
                    }
                    // The net's own FK of the given posture.
                    None => s
                        .net
                        .fk_search(net, start, &mut s.x_from[..n], &mut s.q[..m])
                        .map(|_| ()),
                };
                from_x.and_then(|_| {
                    s.net.ik_tracked(
                        net,
                        &s.x_from[..n],
                        x,
                        start,
                        track as usize,
                        &mut s.q[..m],
                        &mut s.x[..n],
                    )
                })
            };
            let o = match r {
                Ok(o) => o,
                Err(e) => return kin_answer(answer::REJECTED, &e.to_string()),
            };
            a.x[..n].copy_from_slice(&s.x[..n]);
            a.iterations = o.iterations as u32;
            a.converged = o.converged as u32;
            a.solver = solver::OARBF;
            if !o.converged {
                a.reason = Text::new(&format!(
                    "feedback loop stopped after {} iterations, {:.1} mm from the target (not converged)",
                    o.iterations,
                    o.residual * 1e3
                ));
            }
        }
    }
    babble::babbling::clamp_to_limits(&mut s.q[..m], &model.joint_limits);
    a.q[..m].copy_from_slice(&s.q[..m]);
    if a.solver == solver::OARBF {
        a.branch = model.nearest_branch(&s.q[..m]) as u32;
    }
    if a.reason.as_string().is_empty() {
        outside_note(model, &mut a, x);
    }
    a
}

/// FK through the OARBF by the feedback loop's convergence criterion
/// (`Query::fk_search`: the task state in which the net reproduces q*
/// best, and the net's output there; planar10-oarbf 15–22 mm where the
/// plain loop from the most similar learned posture's position gave
/// 110–220 mm). The answer: the position (m), the net's own
/// reconstruction of the posture, evaluations, convergence (E^q ≤ E_th).
fn fk(model: &Model, v: Valid, s: &mut Scratches) -> KinematicsAnswer {
    let Valid::Fk(q) = v else { unreachable!() };
    let Some(net) = model.net.as_deref() else {
        return kin_answer(
            answer::UNAVAILABLE,
            "FK needs the OARBF: this scenario has no [oarbf] section (the LLM learns only the inverse)",
        );
    };
    let (n, m) = (net.input_dim(), net.joints());
    let q = q.as_slice();
    s.net.params = model.query;
    let r = s.net.fk_search(net, q, &mut s.x[..n], &mut s.q[..m]);
    let o = match r {
        Ok(o) => o,
        Err(e) => return kin_answer(answer::REJECTED, &e.to_string()),
    };
    let mut a = kin_answer(answer::OK, "");
    a.joints = m as u32;
    a.dim = n as u32;
    a.q[..m].copy_from_slice(&s.q[..m]);
    a.x[..n].copy_from_slice(&s.x[..n]);
    a.iterations = o.iterations as u32;
    a.converged = o.converged as u32;
    a.solver = solver::OARBF;
    a.branch = model.nearest_branch(q) as u32;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Reasons travel in a 120-byte `Text`: the forward check's keeps both
    /// distances even for the largest branch index and metres-long
    /// distances, and the goal-set refusal is whole.
    #[test]
    fn reasons_fit_whole() {
        assert!(crate::session::FIXED_GOALS.len() <= babble_protocol::TEXT_LEN);
        let t = observed_reason(9.99994, u16::MAX as usize, 9.99994).as_string();
        assert!(
            t.ends_with("branch 65535's answer was predicted to land 9999.9 mm away"),
            "{t}"
        );
        assert!(
            t.starts_with("the observed posture nearest the target (9999.9 mm away)"),
            "{t}"
        );
    }
}
