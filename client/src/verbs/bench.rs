//! `bench ik [--n N] [--poll-us U]`: IK round trips over IPC, timed here.

use crate::conn::Conn;
use crate::output::{kin_ok, print};
use crate::Failure;
use babble::support::stats::quantile_sorted;
use babble_protocol::{op, solver, IkRequest, Status, MAX_DIM, MAX_JOINTS, PROTOCOL_VERSION};
use serde_json::json;
use std::time::{Duration, Instant};

pub fn ik(c: &mut Conn, st: &Status, n: usize, poll_us: u64, j: bool) -> Result<(), Failure> {
    if n == 0 {
        return Err(Failure::Usage("--n must be >= 1".into()));
    }
    if poll_us > 10_000 {
        return Err(Failure::Usage("--poll-us must be <= 10000".into()));
    }
    c.answer_poll = Duration::from_micros(poll_us);
    let goals = c.paged(op::LIST_GOALS, st.dim as usize)?;
    let mut lat = Vec::with_capacity(n);
    let start = Instant::now();
    for k in 0..n {
        let g = &goals[k % goals.len()];
        let mut r = IkRequest {
            version: PROTOCOL_VERSION,
            dim: g.len() as u32,
            x: [0.0; MAX_DIM],
            joints_from: 0,
            solver: solver::DEFAULT,
            q_from: [0.0; MAX_JOINTS],
            branch: u32::MAX,
            track_steps: 0,
        };
        r.x[..g.len()].copy_from_slice(g);
        let t = Instant::now();
        let a = c.ik(r)?;
        lat.push(t.elapsed().as_secs_f64() * 1e6);
        kin_ok(&a)?;
    }
    let wall = start.elapsed().as_secs_f64();
    lat.sort_by(f64::total_cmp);
    let (p50, p99, max) = (
        quantile_sorted(&lat, 0.5),
        quantile_sorted(&lat, 0.99),
        lat[lat.len() - 1],
    );
    print(
        j,
        &json!({"n": n, "poll_us": poll_us, "p50_us": p50, "p99_us": p99, "max_us": max, "queries_per_s": n as f64 / wall, "prototypes": st.prototypes}),
        &format!("{n} IK round trips ({} prototypes, poll {poll_us} µs): p50 {p50:.1} µs, p99 {p99:.1} µs, max {max:.1} µs, {:.0} queries/s", st.prototypes, n as f64 / wall),
    );
    Ok(())
}
