use super::*;
use proptest::prelude::*;

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn starts_constant_at_home() {
    let l = Llm::new(&[0.5, 0.2], &[0.1, -0.2, 0.3], 0.1, 0.1).unwrap();
    assert_eq!(l.predict(&[0.9, -3.0]).unwrap(), vec![0.1, -0.2, 0.3]);
    assert_eq!(l.len(), 1);
}

/// Hand-computed: two prototypes at x=0 and x=r (1-D), offsets 0 and 1,
/// slopes 0. At x = r/2 both responsibilities are ½ → Ĝ = 0.5. At x = 0:
/// b₂ = e⁻¹/(1+e⁻¹) → Ĝ = 1/(1+e).
#[test]
fn two_prototype_blend_hand_computed() {
    let r = 0.1;
    let mut l = Llm::new(&[0.0], &[0.0], r, 0.1).unwrap();
    l.d.protos.push(r);
    l.d.offsets.push(1.0);
    l.d.slopes.push(0.0);
    l.d.edges.push(vec![]);
    l.rebuild_index();
    assert!((l.predict(&[r / 2.0]).unwrap()[0] - 0.5).abs() < 1e-15);
    let e = std::f64::consts::E;
    assert!((l.predict(&[0.0]).unwrap()[0] - 1.0 / (1.0 + e)).abs() < 1e-15);
}

/// Hand-computed gradient step: one prototype, W = 0, o = 0, x on the
/// prototype (χ = 0): Ĝ = 0, e = q; o += η w e = 0.1·0.5·2 = 0.1.
#[test]
fn gradient_step_hand_computed() {
    let mut l = Llm::new(&[0.0, 0.0], &[0.0], 0.1, 0.1).unwrap();
    let out = l.train(&[0.0, 0.0], &[2.0], 0.5).unwrap();
    assert_eq!(out.inserted, None);
    assert!((l.offset(0)[0] - 0.1).abs() < 1e-15);
    // Off-centre sample within r: χ = (0.5, 0), b = 1, Ĝ = 0.1, e = 0.9:
    // o += 0.1·1·0.9 = 0.09, W₀₀ += 0.09·0.5 = 0.045.
    l.train(&[0.05, 0.0], &[1.0], 1.0).unwrap();
    assert!((l.offset(0)[0] - 0.19).abs() < 1e-15);
    assert!((l.slope(0)[0] - 0.045).abs() < 1e-15);
    assert_eq!(l.slope(0)[1], 0.0);
}

#[test]
fn zero_weight_changes_nothing_and_bad_input_is_an_error() {
    let mut l = Llm::new(&[0.0, 0.0], &[0.0], 0.1, 0.1).unwrap();
    let before = l.clone();
    l.train(&[5.0, 0.0], &[1.0], 0.0).unwrap();
    assert_eq!(l, before);
    assert!(matches!(
        l.train(&[f64::NAN, 0.0], &[1.0], 1.0),
        Err(LlmError::NonFinite { .. })
    ));
    assert!(matches!(
        l.train(&[0.0], &[1.0], 1.0),
        Err(LlmError::Dimension { .. })
    ));
    assert!(matches!(
        l.train(&[0.0, 0.0], &[1.0, 2.0], 1.0),
        Err(LlmError::Dimension { .. })
    ));
    assert!(matches!(
        l.train(&[0.0, 0.0], &[1.0], f64::INFINITY),
        Err(LlmError::NonFinite { .. })
    ));
    assert!(l.predict(&[0.0, f64::INFINITY]).is_err());
    assert!(Llm::new(&[0.0], &[0.0], 0.0, 0.1).is_err());
    assert_eq!(l, before);
}

#[test]
fn radius_rule_and_itm_edges() {
    let mut l = Llm::new(&[0.0, 0.0], &[0.0], 0.1, 0.1).unwrap();
    assert_eq!(l.train(&[0.09, 0.0], &[0.0], 1.0).unwrap().inserted, None);
    assert_eq!(l.train(&[0.1, 0.0], &[0.0], 1.0).unwrap().inserted, Some(1));
    assert_eq!(l.neighbours(1), &[0]);
    assert_eq!(l.train(&[0.2, 0.0], &[0.0], 1.0).unwrap().inserted, Some(2));
    // A sample between 0 and 1 connects them (already), between 1 and 2 too.
    l.train(&[0.05, 0.001], &[0.0], 1.0).unwrap();
    assert!(l.neighbours(0).contains(&1));
    assert_eq!(l.edge_count(), 2);
}

/// Trains a 2-D → 3-D map on a smooth function to get a non-trivial map.
fn trained(seed: u64, samples: usize) -> Llm {
    let mut rng = crate::support::rng::Rng::seed(seed);
    let mut l = Llm::new(&[0.0, 0.0], &[0.0, 0.0, 0.0], 0.1, 0.3).unwrap();
    for _ in 0..samples {
        let x = [rng.uniform() * 2.0 - 1.0, rng.uniform() * 2.0 - 1.0];
        let q = [x[0].sin(), x[1] * x[0], (x[1] * 2.0).cos()];
        l.train(&x, &q, 0.2 + rng.uniform()).unwrap();
    }
    l
}

#[test]
fn cutoff_matches_full_sum() {
    let l = trained(1, 20_000);
    assert!(l.len() > 100, "only {} prototypes", l.len());
    let mut rng = crate::support::rng::Rng::seed(9);
    let mut s = Scratch::default();
    let mut out = [0.0; 3];
    for _ in 0..2000 {
        // Inside, near the border and far outside the map.
        let sc = [1.0, 1.3, 4.0][rng.below(3)];
        let x = [
            (rng.uniform() * 2.0 - 1.0) * sc,
            (rng.uniform() * 2.0 - 1.0) * sc,
        ];
        l.predict_into(&x, &mut out, &mut s).unwrap();
        let full = l.predict_full(&x).unwrap();
        assert!(close(&out, &full, 1e-9), "{x:?}: {out:?} vs {full:?}");
    }
}

#[test]
fn scaled_slope_matches_finite_differences() {
    let l = trained(2, 3000);
    let x = [0.13, -0.27];
    let (_, j) = l.value_and_scaled_slope(&x).unwrap();
    let h = 1e-6;
    for k in 0..2 {
        let mut xp = x;
        let mut xm = x;
        xp[k] += h;
        xm[k] -= h;
        let gp = l.predict_full(&xp).unwrap();
        let gm = l.predict_full(&xm).unwrap();
        for a in 0..3 {
            let fd = l.radius() * (gp[a] - gm[a]) / (2.0 * h);
            assert!(
                (j[a * 2 + k] - fd).abs() < 1e-6,
                "a{a} k{k}: {} vs {fd}",
                j[a * 2 + k]
            );
        }
    }
}

#[test]
fn serde_round_trip_rebuilds_index() {
    let l = trained(3, 2000);
    let bytes = bincode::serde::encode_to_vec(&l, bincode::config::standard()).unwrap();
    let (back, _): (Llm, usize) =
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard()).unwrap();
    assert_eq!(back, l);
    let x = [0.3, 0.4];
    assert_eq!(back.predict(&x).unwrap(), l.predict(&x).unwrap());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Insertion keeps Ĝ(x_new) unchanged (to 1e-12) and its slope too, so
    /// Ĝ stays continuous nearby: the change there is second order.
    #[test]
    fn insertion_does_not_jump(seed in 0u64..1000, px in -1.5f64..1.5, py in -1.5f64..1.5) {
        let mut l = trained(seed, 300);
        let x = [px, py];
        // The value on the exact full sum (the cut-off is tested on its own).
        let before = l.predict_full(&x).unwrap();
        let (_, slope_before) = l.value_and_scaled_slope(&x).unwrap();
        let dir = [1e-3, -7e-4];
        let near = |f: f64| [px + f * dir[0], py + f * dir[1]];
        let before_near: Vec<_> = [1.0, 0.5].iter().map(|&f| l.predict_full(&near(f)).unwrap()).collect();
        // Train with weight far below anything that could move the map.
        let out = l.train(&x, &[0.0, 0.0, 0.0], 1e-200).unwrap();
        let after = l.predict_full(&x).unwrap();
        let (_, slope_after) = l.value_and_scaled_slope(&x).unwrap();
        if out.inserted.is_some() {
            // Exact in real arithmetic; in floats the blend rounds at the
            // 1e-16 relative level, so the bound is 1e-12 relative to |Ĝ|.
            let scale = before.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            prop_assert!(close(&before, &after, 1e-12 * scale), "{:?} vs {:?}", before, after);
            prop_assert!(close(&slope_before, &slope_after, 1e-9), "{:?} vs {:?}", slope_before, slope_after);
            // Second order nearby: halving the offset quarters the change
            // (a jump would not shrink, a kink would only halve; higher-order
            // terms lift the ratio above 0.25, hence 0.4).
            let change = |k: usize, f: f64| -> f64 {
                let a = l.predict_full(&near(f)).unwrap();
                a.iter().zip(&before_near[k]).map(|(u, v)| (u - v).abs()).fold(0.0, f64::max)
            };
            let (c1, c2) = (change(0, 1.0), change(1, 0.5));
            prop_assert!(c2 <= 0.4 * c1 + 1e-11, "change {} at δ, {} at δ/2", c1, c2);
        }
    }
}
