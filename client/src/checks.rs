//! Usage checks made before anything is sent: a refused request never
//! reaches the daemon (exit code 2).

use crate::cli::{Cmd, GoalsCmd, HomeCmd, Solver};
use crate::{plot, Failure};

pub fn finite(what: &str, v: &[f64]) -> Result<(), Failure> {
    if let Some(b) = v.iter().find(|x| !x.is_finite()) {
        return Err(Failure::Usage(format!(
            "{what}: {b} is not a finite number"
        )));
    }
    Ok(())
}

pub fn count(what: &str, v: &[f64], expected: u32, unit: &str) -> Result<(), Failure> {
    if v.len() != expected as usize {
        return Err(Failure::Usage(format!(
            "{what}: {} values given, the robot has {expected} {unit}",
            v.len()
        )));
    }
    Ok(())
}

/// A branch name the daemon accepts (checked before anything is sent).
pub fn branch_name(n: &str) -> Result<(), Failure> {
    if n.is_empty()
        || n.len() > babble_protocol::validate::MAX_NAME
        || !n
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b))
    {
        return Err(Failure::Usage(format!(
            "--name {n:?}: 1 to {} ASCII letters, digits, '-', '_' or '.'",
            babble_protocol::validate::MAX_NAME
        )));
    }
    Ok(())
}

/// The checks of `cmd` that need no daemon (counts are checked against the
/// daemon's dimensions later, by each verb).
pub fn before_connecting(cmd: &Cmd) -> Result<(), Failure> {
    match cmd {
        Cmd::Demo { x }
        | Cmd::Ik { x, .. }
        | Cmd::Goals {
            cmd: GoalsCmd::Add { x },
        } => finite("position", x)?,
        Cmd::Fk { q } => finite("posture", q)?,
        Cmd::Home {
            cmd: HomeCmd::Set { q, name },
        } => {
            finite("posture", &q.0)?;
            if let Some(n) = name {
                branch_name(n)?;
            }
        }
        Cmd::Plot { out, .. } if plot::Format::of(out).is_none() => {
            return Err(Failure::Usage(format!(
                "--out {}: babblectl writes SVG or PNG; name the file *.svg or *.png",
                out.display()
            )));
        }
        _ => {}
    }
    if let Cmd::Ik { from: Some(q), .. } = cmd {
        finite("--from", q)?;
    }
    if let Cmd::Ik {
        track, solver: s, ..
    } = cmd
    {
        if *track > babble_protocol::validate::MAX_TRACK_STEPS {
            return Err(Failure::Usage(format!(
                "--track {track}: at most {}",
                babble_protocol::validate::MAX_TRACK_STEPS
            )));
        }
        if *track > 0 && matches!(s, Some(Solver::Llm)) {
            return Err(Failure::Usage(
                "--track applies to the OARBF's feedback loop, not to --solver llm".into(),
            ));
        }
    }
    Ok(())
}
