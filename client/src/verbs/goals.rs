//! `goals list | add X… | remove INDEX`.

use crate::checks::count;
use crate::cli::GoalsCmd;
use crate::conn::Conn;
use crate::output::{control_done, print};
use crate::Failure;
use babble_protocol::{op, Status};
use serde_json::json;

pub fn run(c: &mut Conn, st: &Status, cmd: GoalsCmd, j: bool) -> Result<(), Failure> {
    match cmd {
        GoalsCmd::List => {
            let goals = c.paged(op::LIST_GOALS, st.dim as usize)?;
            let text = goals
                .iter()
                .enumerate()
                .map(|(i, g)| format!("{i:>4}  {g:?}"))
                .collect::<Vec<_>>()
                .join("\n");
            print(j, &json!({"goals": goals}), &text);
            Ok(())
        }
        GoalsCmd::Add { x } => {
            count("position", &x, st.dim, "task coordinates")?;
            control_done(j, c.control(op::ADD_GOAL, 0, &x, "")?)
        }
        GoalsCmd::Remove { index } => control_done(j, c.control(op::REMOVE_GOAL, index, &[], "")?),
    }
}
