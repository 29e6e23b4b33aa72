//! IK and FK answers from the model snapshot.

use super::answers::{feedback_reason, kin_answer, observed_reason, outside_note};
use super::model::{Model, Scratches};
use babble::discovery::forward_check::Checked;
use babble_protocol::validate::Valid;
use babble_protocol::{answer, solver, KinematicsAnswer, Text};

/// IK (answer in rad, clamped to the joint limits). LLM: Ĝ(x*) of the
/// requested branch (default the active one), one evaluation, no predicted
/// position (NaN). OARBF: the feedback loop from the request's posture, or
/// else the requested branch's home posture, or else the robot's current
/// posture; the answer carries the net's predicted position, its iterations
/// and convergence, and the branch whose home is nearest to it. Tracked
/// (`track` > 0): the target moves from the start posture's position (the
/// branch's x_home, the robot's observed position, or for a given posture
/// the net's own FK of it) to x* in that many steps.
pub(super) fn ik(model: &Model, v: Valid, s: &mut Scratches) -> KinematicsAnswer {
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
            if babble::discovery::anchors::anchored_into(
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
                    babble::goal_babbling::learner::clamp_to_limits(
                        &mut s.q[..m],
                        &model.joint_limits,
                    );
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
                a.reason = Text::new(&feedback_reason(o.iterations as u32, o.residual));
            }
        }
    }
    babble::goal_babbling::learner::clamp_to_limits(&mut s.q[..m], &model.joint_limits);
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
pub(super) fn fk(model: &Model, v: Valid, s: &mut Scratches) -> KinematicsAnswer {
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
