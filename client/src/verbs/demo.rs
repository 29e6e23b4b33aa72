//! `demo X…`: a demonstrated goal and the daemon's verdict (§4.2).

use crate::checks::count;
use crate::conn::Conn;
use crate::output::{mm, print};
use crate::Failure;
use babble_protocol::{verdict, Status};
use serde_json::{json, Value};

pub fn run(c: &mut Conn, st: &Status, x: &[f64], j: bool) -> Result<(), Failure> {
    count("position", x, st.dim, "task coordinates")?;
    let v = c.demo(x)?;
    let kind = match v.verdict {
        verdict::KNOWN => "known",
        verdict::NOVEL => "novel",
        verdict::REJECTED => "rejected",
        verdict::PENDING => "pending",
        _ => "unknown",
    };
    let doc = json!({"verdict": kind, "error_m": if v.error_m.is_finite() { json!(v.error_m) } else { Value::Null }, "nd": v.nd, "nnd": v.nnd, "reason": v.reason.as_string()});
    if v.verdict == verdict::REJECTED {
        if j {
            print(j, &doc, "");
        }
        return Err(Failure::Rejected(v.reason.as_string()));
    }
    let text = match v.verdict {
        verdict::NOVEL => format!(
            "novel: error {}, ND {:.2}, NND {:.2} — {}",
            mm(v.error_m),
            v.nd,
            v.nnd,
            v.reason.as_string()
        ),
        _ => format!("{kind}: error {} — {}", mm(v.error_m), v.reason.as_string()),
    };
    print(j, &doc, &text);
    Ok(())
}
