//! `home set Q1,… [--name]` and `home list`: solution branches (§5.2).

use crate::checks::count;
use crate::cli::HomeCmd;
use crate::conn::Conn;
use crate::output::{control_done, print};
use crate::Failure;
use babble_protocol::{op, Status};
use serde_json::json;

pub fn run(c: &mut Conn, st: &Status, cmd: HomeCmd, j: bool) -> Result<(), Failure> {
    match cmd {
        HomeCmd::Set { q, name } => {
            count("posture", &q.0, st.joints, "joints")?;
            let a = c.control(op::SET_HOME, 0, &q.0, name.as_deref().unwrap_or(""))?;
            control_done(j, a)
        }
        HomeCmd::List => {
            let all = c.branches()?;
            let text = all
                .iter()
                .enumerate()
                .map(|(i, (n, q))| {
                    let mark = if i as u32 == st.branch { "*" } else { " " };
                    format!("{mark}{i:>3}  {n:<20} {q:?}")
                })
                .collect::<Vec<_>>()
                .join("\n");
            let doc = json!({
                "active": st.branch,
                "branches": all.iter().enumerate().map(|(i, (n, q))| json!({"index": i, "name": n, "home": q})).collect::<Vec<_>>(),
            });
            print(j, &doc, &text);
            Ok(())
        }
    }
}
