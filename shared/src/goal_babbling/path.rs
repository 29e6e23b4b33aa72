//! Linear paths of intermediate targets between goals (SPEC §3.2, Alg. 1 l. 6–7).

/// Number of intermediate targets for a path of length `dist` (metres):
/// fixed `steps` when `step_len` is `None` (planar experiments, N = 5), else
/// N = ceil(dist / step_len), at least 1 (Baxter; SPEC §3.2 choice).
pub fn steps_for(dist: f64, steps: usize, step_len: Option<f64>) -> usize {
    match step_len {
        Some(s) if s > 0.0 && dist.is_finite() => ((dist / s).ceil() as usize).max(1),
        _ => steps.max(1),
    }
}

/// x*ₖ = g_prev + (k/N)(g_next − g_prev), k = 1..N, written into `out`.
pub fn target(g_prev: &[f64], g_next: &[f64], k: usize, n_steps: usize, out: &mut [f64]) {
    let f = k as f64 / n_steps as f64;
    for ((o, a), b) in out.iter_mut().zip(g_prev).zip(g_next) {
        *o = a + f * (b - a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn five_targets_end_on_the_goal() {
        let mut t = [0.0; 2];
        target(&[0.0, 1.0], &[1.0, 0.0], 1, 5, &mut t);
        assert_eq!(t, [0.2, 0.8]);
        target(&[0.0, 1.0], &[1.0, 0.0], 5, 5, &mut t);
        assert_eq!(t, [1.0, 0.0]);
    }

    #[test]
    fn step_count_by_length() {
        assert_eq!(steps_for(0.25, 5, None), 5);
        assert_eq!(steps_for(0.25, 5, Some(0.1)), 3);
        assert_eq!(steps_for(0.0, 5, Some(0.1)), 1);
    }
}
