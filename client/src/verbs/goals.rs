//! `goals list | info | add X… | remove INDEX`.

use crate::checks::count;
use crate::cli::GoalsCmd;
use crate::conn::Conn;
use crate::output::{control_done, print};
use crate::Failure;
use babble_protocol::{goal_flag, op, Status};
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
        GoalsCmd::Info => {
            let dim = st.dim as usize;
            let info = c.paged(op::GOAL_INFO, dim + 3)?;
            let num = |v: f64| v.is_finite().then_some(v);
            let rows: Vec<_> = info
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let f = r[dim] as u32;
                    json!({
                        "index": i,
                        "x": &r[..dim],
                        "train": f & goal_flag::TRAIN != 0,
                        "demo": f & goal_flag::DEMO != 0,
                        "novel": f & goal_flag::NOVEL != 0,
                        "auxiliary": f & goal_flag::AUXILIARY != 0,
                        "unreached": f & goal_flag::UNREACHED != 0,
                        "score": num(r[dim + 1]),
                        "error_m": num(r[dim + 2]),
                    })
                })
                .collect();
            let unreached = info
                .iter()
                .filter(|r| r[dim] as u32 & goal_flag::UNREACHED != 0)
                .count();
            let mut text = format!(
                "{:>5}  {:<28} {:<10} {:>8} {:>11}\n",
                "goal", "position [m]", "role", "score", "error [mm]"
            );
            for (i, r) in info.iter().enumerate() {
                let f = r[dim] as u32;
                let role = [
                    (goal_flag::NOVEL, "novel"),
                    (goal_flag::AUXILIARY, "auxiliary"),
                    (goal_flag::DEMO, "demo"),
                    (goal_flag::TRAIN, "training"),
                ]
                .iter()
                .find(|(b, _)| f & b != 0)
                .map_or("-", |(_, n)| n);
                let pos: Vec<String> = r[..dim].iter().map(|v| format!("{v:.3}")).collect();
                text += &format!(
                    "{i:>5}  {:<28} {role:<10} {:>8.3} {:>11.2}{}\n",
                    pos.join(", "),
                    r[dim + 1],
                    r[dim + 2] * 1e3,
                    if f & goal_flag::UNREACHED != 0 {
                        "  unreached"
                    } else {
                        ""
                    }
                );
            }
            text += &format!("{} goals, {unreached} unreached", info.len());
            print(j, &json!({"goals": rows, "unreached": unreached}), &text);
            Ok(())
        }
        GoalsCmd::Add { x } => {
            count("position", &x, st.dim, "task coordinates")?;
            control_done(j, c.control(op::ADD_GOAL, 0, &x, "")?)
        }
        GoalsCmd::Remove { index } => control_done(j, c.control(op::REMOVE_GOAL, index, &[], "")?),
    }
}
