//! Helpers shared by the IK comparison examples (baxter_ik_vs_k,
//! planar_ik_vs_k).

use std::time::Instant;

pub use babble::support::stats::{distance as dist, rmse};

/// Quantile `p` of `v` (0 = min, 0.5 = median, 1 = max; type 7).
pub fn pct(v: &[f64], p: f64) -> f64 {
    babble::support::stats::quantile(v, p).expect("values to summarise")
}

/// Passes over the goals per repeat.
const PASSES: usize = 20;

/// Time per query (µs): `pass` makes `queries` queries; median of 5
/// repeats of 20 passes each.
pub fn us_per_query(queries: usize, mut pass: impl FnMut()) -> f64 {
    let reps: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..PASSES {
                pass();
            }
            t.elapsed().as_secs_f64() * 1e6 / (PASSES * queries) as f64
        })
        .collect();
    pct(&reps, 0.5)
}
