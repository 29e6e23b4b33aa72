//! `ik X… [--from Q] [--solver] [--branch] [--track N]` and `fk Q…`.

use crate::checks::count;
use crate::cli::Solver;
use crate::conn::Conn;
use crate::output::{kin_json, kin_ok, print, vector};
use crate::Failure;
use babble_protocol::{
    answer, solver, IkRequest, KinematicsAnswer, Status, MAX_DIM, MAX_JOINTS, PROTOCOL_VERSION,
};

/// The answer's JSON document; a refusal is an error carrying the reason
/// (printed as JSON first with `--json`).
fn answered(a: &KinematicsAnswer, j: bool) -> Result<serde_json::Value, Failure> {
    let doc = kin_json(a);
    if a.status != answer::OK && j {
        print(j, &doc, "");
    }
    kin_ok(a)?;
    Ok(doc)
}

/// The branch index `b` names: an index, or a name the daemon lists.
fn branch_index(c: &mut Conn, b: Option<String>) -> Result<u32, Failure> {
    let Some(b) = b else {
        return Ok(u32::MAX);
    };
    if let Ok(i) = b.parse::<u32>() {
        return Ok(i);
    }
    let all = c.branches()?;
    match all.iter().position(|(n, _)| *n == b) {
        Some(i) => Ok(i as u32),
        None => Err(Failure::Rejected(format!(
            "no branch named {b:?}; the daemon has {}",
            all.iter()
                .map(|(n, _)| format!("{n:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

#[allow(clippy::too_many_arguments)]
pub fn ik(
    c: &mut Conn,
    st: &Status,
    x: &[f64],
    from: Option<Vec<f64>>,
    s: Option<Solver>,
    branch: Option<String>,
    track: u32,
    j: bool,
) -> Result<(), Failure> {
    count("position", x, st.dim, "task coordinates")?;
    let branch = branch_index(c, branch)?;
    let mut r = IkRequest {
        version: PROTOCOL_VERSION,
        dim: x.len() as u32,
        x: [0.0; MAX_DIM],
        joints_from: 0,
        solver: match s {
            None => solver::DEFAULT,
            Some(Solver::Llm) => solver::LLM,
            Some(Solver::Oarbf) => solver::OARBF,
        },
        q_from: [0.0; MAX_JOINTS],
        branch,
        track_steps: track,
    };
    r.x[..x.len()].copy_from_slice(x);
    if let Some(q) = &from {
        count("--from", q, st.joints, "joints")?;
        r.joints_from = q.len() as u32;
        r.q_from[..q.len()].copy_from_slice(q);
    }
    let a = c.ik(r)?;
    let doc = answered(&a, j)?;
    print(
        j,
        &doc,
        &format!(
            "q = {} rad\npredicted x = {}\niterations {}, converged {}, solver {}, branch {}{}",
            vector(&a.q[..a.joints as usize]),
            predicted(&a.x[..a.dim as usize]),
            a.iterations,
            a.converged != 0,
            doc["solver"].as_str().unwrap(),
            a.branch,
            if a.outside_learned != 0 {
                "\nwarning: outside the learned region"
            } else {
                ""
            }
        ),
    );
    Ok(())
}

/// The solver's own prediction of where the answer goes (m); the LLM
/// predicts none.
fn predicted(x: &[f64]) -> String {
    if x.iter().all(|v| v.is_finite()) {
        format!("{} m", vector(x))
    } else {
        "none (this solver predicts no position)".into()
    }
}

pub fn fk(c: &mut Conn, st: &Status, q: &[f64], j: bool) -> Result<(), Failure> {
    count("posture", q, st.joints, "joints")?;
    let a = c.fk(q)?;
    let doc = answered(&a, j)?;
    print(
        j,
        &doc,
        &format!("x = {} m", vector(&a.x[..a.dim as usize])),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn no_nan_in_the_text() {
        assert_eq!(
            super::predicted(&[f64::NAN, f64::NAN]),
            "none (this solver predicts no position)"
        );
        assert_eq!(super::predicted(&[0.5, -0.25]), "[0.5, -0.25] m");
    }
}
