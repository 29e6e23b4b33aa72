//! Goal Babbling sample weights (Eq. 3.4).

/// wᵍᵇ = wᵈⁱʳ·wᵉᶠᶠ with
/// wᵈⁱʳ = ½(1 + cos∠(x*ₜ − x*ₜ₋₁, x⁺ₜ − x⁺ₜ₋₁)) and
/// wᵉᶠᶠ = ‖x⁺ₜ − x⁺ₜ₋₁‖ / ‖q⁺ₜ − q⁺ₜ₋₁‖ (metres per radian).
///
/// wᵉᶠᶠ is capped at `w_eff_max` when given.
///
/// Guards: zero intended motion, zero observed motion, zero joint motion and
/// any non-finite input give weight 0 — never NaN or infinity.
pub fn gb_weight(
    x_target: &[f64],
    x_target_prev: &[f64],
    x_obs: &[f64],
    x_obs_prev: &[f64],
    q: &[f64],
    q_prev: &[f64],
    w_eff_max: Option<f64>,
) -> f64 {
    let (mut dot, mut nt, mut no) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..x_target.len() {
        let dt = x_target[i] - x_target_prev[i];
        let dobs = x_obs[i] - x_obs_prev[i];
        dot += dt * dobs;
        nt += dt * dt;
        no += dobs * dobs;
    }
    let nq: f64 = q.iter().zip(q_prev).map(|(a, b)| (a - b) * (a - b)).sum();
    if !(nt > 0.0 && no > 0.0 && nq > 0.0)
        || !(dot.is_finite() && nt.is_finite() && no.is_finite() && nq.is_finite())
    {
        return 0.0;
    }
    let cos = (dot / (nt.sqrt() * no.sqrt())).clamp(-1.0, 1.0);
    let mut w_eff = no.sqrt() / nq.sqrt();
    if let Some(cap) = w_eff_max {
        w_eff = w_eff.min(cap);
    }
    let w = 0.5 * (1.0 + cos) * w_eff;
    if w.is_finite() {
        w
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed() {
        // Same direction, |Δx| = 0.1, |Δq| = 0.5 → w = 1·0.2.
        let w = gb_weight(
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[0.1, 0.0],
            &[0.0, 0.0],
            &[0.3, 0.4],
            &[0.0, 0.0],
            None,
        );
        assert!((w - 0.2).abs() < 1e-15);
        // Perpendicular: w_dir = ½.
        let w = gb_weight(
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[0.0, 0.1],
            &[0.0, 0.0],
            &[0.3, 0.4],
            &[0.0, 0.0],
            None,
        );
        assert!((w - 0.1).abs() < 1e-15);
        // Opposite: 0.
        let w = gb_weight(
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[-0.1, 0.0],
            &[0.0, 0.0],
            &[0.3, 0.4],
            &[0.0, 0.0],
            None,
        );
        assert!(w.abs() < 1e-15);
        // Capped efficiency: |Δx| = 1, |Δq| = 0.5 → w_eff = 2, capped to 1.
        let w = gb_weight(
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[1.0, 0.0],
            &[0.0, 0.0],
            &[0.3, 0.4],
            &[0.0, 0.0],
            Some(1.0),
        );
        assert!((w - 1.0).abs() < 1e-15);
    }

    #[test]
    fn guards_give_zero() {
        let z = [0.0, 0.0];
        let o = [1.0, 0.0];
        assert_eq!(
            gb_weight(&z, &z, &o, &z, &o, &z, None),
            0.0,
            "no intended motion"
        );
        assert_eq!(
            gb_weight(&o, &z, &z, &z, &o, &z, None),
            0.0,
            "no observed motion"
        );
        assert_eq!(
            gb_weight(&o, &z, &o, &z, &z, &z, None),
            0.0,
            "no joint motion"
        );
        let nan = [f64::NAN, 0.0];
        let inf = [f64::INFINITY, 0.0];
        assert_eq!(gb_weight(&o, &z, &nan, &z, &o, &z, None), 0.0);
        assert_eq!(gb_weight(&o, &z, &o, &z, &inf, &z, None), 0.0);
        assert_eq!(
            gb_weight(&[1e300, 0.0], &[-1e300, 0.0], &o, &z, &o, &z, None),
            0.0
        );
    }
}
