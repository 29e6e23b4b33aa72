//! Helpers shared by the IK comparison examples (baxter_ik_vs_k,
//! planar_ik_vs_k).

use std::time::Instant;

pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

pub fn rmse(e: &[f64]) -> f64 {
    (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
}

/// Sorted copy's value at fraction `p` (0 = min, 0.5 = median, 1 = max).
pub fn pct(v: &[f64], p: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * p).round() as usize]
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
