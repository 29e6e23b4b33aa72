use super::simd::exp_nonpositive;
use super::*;

fn net() -> Oarbf {
    Oarbf::new(&[[-1.0, 1.0]], &[[-2.0, 2.0]], &[0.5], &[1.0], 5.0, 0.5).unwrap()
}

#[test]
fn first_unit_reproduces_home_and_beta_q_follows_eq_5_2() {
    let n = net();
    assert_eq!(n.units(), 1);
    assert_eq!(n.beta_q(), 5.0);
    let wide = Oarbf::new(
        &[[-1.0, 1.0]; 2],
        &[[-1.0, 1.0]; 10],
        &[0.0; 2],
        &[0.0; 10],
        5.0,
        0.1,
    )
    .unwrap();
    assert!((wide.beta_q() - 1.0).abs() < 1e-15, "n/m·βx = 2/10·5");
    // An explicit βq replaces Eq. 5.2's; nonsense is refused.
    let mut sharp = wide.clone();
    sharp.set_beta_q(3.0).unwrap();
    assert_eq!((sharp.beta_q(), sharp.beta_x), (3.0, 5.0));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(sharp.set_beta_q(bad).is_err(), "{bad}");
    }
    assert_eq!(sharp.beta_q(), 3.0);
    // One unit: h = 1, ẑ = its column = z_home for any input.
    let mut q = Query::new(QueryParams::default(), 2, 4);
    let (mut qo, mut xo) = ([0.0], [0.0]);
    let o = q.ik(&n, &[0.5], &[-1.0], &mut qo, &mut xo).unwrap();
    assert!((qo[0] - 1.0).abs() < 1e-12 && (xo[0] - 0.5).abs() < 1e-12);
    assert!(o.converged);
}

/// Eq. 5.1 by hand: two units at z = (0, 0) and (1, 0) (normalised), input
/// z = (0.5, 0): equal distances → h = (½, ½).
#[test]
fn activations_by_hand() {
    let mut n = Oarbf::new(&[[-1.0, 1.0]], &[[-1.0, 1.0]], &[0.0], &[0.0], 2.0, 0.1).unwrap();
    n.add_unit(&[1.0], &[0.0]).unwrap();
    let mut h = Vec::new();
    n.activations(&[0.5, 0.0], &mut h, 0..0, &[]);
    assert!((h[0] - 0.5).abs() < 1e-15 && (h[1] - 0.5).abs() < 1e-15);
    // z = (0, 0.5): a₀ = exp(−βq·0.25), a₁ = exp(−βx·1 − βq·0.25) → h₀ = 1/(1+e⁻²).
    n.activations(&[0.0, 0.5], &mut h, 0..0, &[]);
    assert!((h[0] - 1.0 / (1.0 + (-2.0f64).exp())).abs() < 1e-15);
    assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-15);
}

/// The dispatched path (AVX-512 or AVX2) and the portable path compute
/// the same bits (the claim that lets the dispatch be invisible): a net
/// of 37 units (so the vector loops' remainders run too), IK, FK and
/// FK-search queries and a training step, compared bit for bit.
#[test]
fn avx2_and_portable_paths_agree_bit_for_bit() {
    let net = random_net(3, 7.0, 7);
    let run = |portable: bool| {
        set_portable_only(portable);
        let mut n = net.clone();
        n.train(&[0.3, -0.4], &[0.5, 0.1, -1.0], 1.0).unwrap();
        let mut qy = Query::new(QueryParams::default(), 5, 64);
        let (mut qo, mut xo) = ([0.0; 3], [0.0; 2]);
        let o = qy
            .ik(&n, &[0.2, 0.3], &[0.1, 0.1, 0.1], &mut qo, &mut xo)
            .unwrap();
        let (mut xf, mut qf) = ([0.0; 2], [0.0; 3]);
        qy.fk(&n, &[0.4, -0.3, 0.2], &[0.0, 0.0], &mut xf, &mut qf)
            .unwrap();
        let (mut xs, mut qs) = ([0.0; 2], [0.0; 3]);
        qy.fk_search(&n, &[0.4, -0.3, 0.2], &mut xs, &mut qs)
            .unwrap();
        set_portable_only(false);
        let bits: Vec<u64> = qo
            .iter()
            .chain(&xo)
            .chain(&xf)
            .chain(&qf)
            .chain(&xs)
            .chain(&qs)
            .map(|v| v.to_bits())
            .collect();
        (bits, o.iterations, n)
    };
    let (a, b) = (run(false), run(true));
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    assert!(a.2 == b.2, "training differs");
}

/// An IK query computes the driven x half's part of every exponent
/// once and goes on from it in each iteration: the activations are
/// the same bits as computed from scratch (37 units: the blocks'
/// remainders run too), on the dispatched and the portable code.
#[test]
fn activations_from_the_prefix_are_the_same_bits() {
    let net = random_net(5, 9.0, 11);
    let z = net.normalised(&[0.3, -0.2], &[0.5, -1.0, 0.2, 1.5, -0.7]);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut all = Vec::new();
    for portable in [false, true] {
        set_portable_only(portable);
        let (mut full, mut part, mut pre) = (Vec::new(), Vec::new(), Vec::new());
        net.activations(&z, &mut full, 0..0, &[]);
        net.partial_sums(&z, 0..2, &mut pre);
        net.activations(&z, &mut part, 2..7, &pre);
        set_portable_only(false);
        assert_eq!(bits(&full), bits(&part), "portable: {portable}");
        assert!((full.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(full.iter().filter(|&&h| h > 1e-6).count() > 3, "{full:?}");
        all.push(bits(&full));
    }
    assert_eq!(all[0], all[1]);
}

/// A net over 2 task and `joints` joint coordinates with 36 units at
/// seeded random samples, each trained once (37 units with the first:
/// the vector loops' remainders run too).
fn random_net(joints: usize, beta_x: f64, seed: u64) -> Oarbf {
    let mut net = Oarbf::new(
        &[[-1.0, 1.0]; 2],
        &vec![[-2.0, 2.0]; joints],
        &[0.1, 0.2],
        &vec![0.0; joints],
        beta_x,
        0.3,
    )
    .unwrap();
    let mut rng = crate::support::rng::Rng::seed(seed);
    let mut u = |s: f64| s * (2.0 * rng.uniform() - 1.0);
    for _ in 0..36 {
        let x = [u(1.0), u(1.0)];
        let q: Vec<f64> = (0..joints).map(|_| u(2.0)).collect();
        net.add_unit(&x, &q).unwrap();
        net.train(&x, &q, 0.7).unwrap();
    }
    net
}

#[test]
fn fast_exponential_matches_the_standard_one() {
    let mut worst = 0.0f64;
    for k in 0..=310_000 {
        let r = -(k as f64) * 1e-4;
        let (a, b) = (exp_nonpositive(r), r.exp());
        worst = worst.max(((a - b) / b).abs());
    }
    assert!(worst < 1e-15, "relative error {worst:e}");
    assert_eq!(exp_nonpositive(0.0), 1.0);
    assert_eq!(exp_nonpositive(-0.0), 1.0);
}

/// Parameter sharing: the new unit copies its nearest unit's column, so
/// the output at the old unit's centre hardly changes.
#[test]
fn added_unit_copies_nearest_column() {
    let mut n = net();
    n.add_unit(&[-0.5], &[-1.0]).unwrap();
    assert_eq!(n.units(), 2);
    assert_eq!((n.out[0][1], n.out[1][1]), (n.out[0][0], n.out[1][0]));
    assert!(n.add_unit(&[0.0, 1.0], &[0.0]).is_err());
    assert!(n.add_unit(&[f64::NAN], &[0.0]).is_err());
}

/// Eq. 5.5: a gradient step reduces the weighted error on its sample; a
/// zero weight changes nothing.
#[test]
fn training_descends_and_learns_a_line() {
    // x = q/2 on [−1, 1] × [−2, 2]: normalised x_n = q_n.
    let mut n = Oarbf::new(&[[-1.0, 1.0]], &[[-2.0, 2.0]], &[0.0], &[0.0], 5.0, 0.5).unwrap();
    for k in -4..=4 {
        let q = k as f64 * 0.45;
        n.add_unit(&[q / 2.0], &[q]).unwrap();
    }
    let before = n.clone();
    n.train(&[0.3], &[0.6], 0.0).unwrap();
    assert_eq!(n, before);
    for _ in 0..300 {
        for k in -20..=20 {
            let q = k as f64 * 0.09;
            n.train(&[q / 2.0], &[q], 1.0).unwrap();
        }
    }
    let mut query = Query::new(
        QueryParams {
            e_th: 1e-4,
            ..Default::default()
        },
        2,
        16,
    );
    let (mut qo, mut xo) = ([0.0], [0.0]);
    for target in [-0.6, -0.2, 0.1, 0.55] {
        let o = query.ik(&n, &[target], &[0.0], &mut qo, &mut xo).unwrap();
        assert!(
            (qo[0] - 2.0 * target).abs() < 0.05,
            "IK({target}) = {} ({o:?})",
            qo[0]
        );
        let o = query
            .fk(&n, &[2.0 * target], &[0.0], &mut xo, &mut qo)
            .unwrap();
        assert!((xo[0] - target).abs() < 0.03, "FK = {} ({o:?})", xo[0]);
    }
    assert!(n.train(&[0.0], &[f64::INFINITY], 1.0).is_err());
    assert!(n.train(&[0.0], &[0.0], f64::NAN).is_err());
}

/// Two solutions for the same x (x = |q|): the feedback loop answers the
/// one on the side of the previous posture.
/// FK on one learned line q = 2x − 1 with the x kernel the sharper
/// one (βx = 20, βq = 2): the plain loop from a far x_prev stays near
/// it; the search for the state that reproduces q* finds x = (q*+1)/2.
#[test]
fn fk_search_finds_the_state_the_plain_loop_misses() {
    let mut n = Oarbf::new(&[[0.0, 1.0]], &[[-1.0, 1.0]], &[0.5], &[0.0], 20.0, 0.5).unwrap();
    n.set_beta_q(2.0).unwrap();
    for k in 0..=10 {
        let x = k as f64 * 0.1;
        n.add_unit(&[x], &[2.0 * x - 1.0]).unwrap();
    }
    for _ in 0..300 {
        for k in 0..=50 {
            let x = k as f64 * 0.02;
            n.train(&[x], &[2.0 * x - 1.0], 1.0).unwrap();
        }
    }
    let mut query = Query::new(QueryParams::default(), 2, 32);
    let (mut xo, mut qo) = ([0.0], [0.0]);
    for q_star in [-0.6, 0.2, 0.6] {
        let want = (q_star + 1.0) / 2.0;
        query.fk(&n, &[q_star], &[0.05], &mut xo, &mut qo).unwrap();
        let plain = (xo[0] - want).abs();
        let o = query.fk_search(&n, &[q_star], &mut xo, &mut qo).unwrap();
        let search = (xo[0] - want).abs();
        assert!(
            search < 0.02,
            "q* {q_star}: x {} (want {want}), {o:?}",
            xo[0]
        );
        assert!((qo[0] - q_star).abs() < 0.05, "q̂ {} for q* {q_star}", qo[0]);
        assert!(o.iterations > n.units(), "{o:?}");
        if q_star > 0.0 {
            assert!(
                plain > 5.0 * search,
                "plain loop {plain} vs search {search}"
            );
        }
    }
    assert!(query.fk_search(&n, &[f64::NAN], &mut xo, &mut qo).is_err());
    assert!(query.fk_search(&n, &[0.1, 0.2], &mut xo, &mut qo).is_err());
}

/// The IK start near another branch's dense units: branch A (q = x)
/// has a unit every 0.1, branch B (q = −x) one every 0.01 around x =
/// 0.9. From q_prev = 0.3 (branch A) the seeded query starts at A's
/// learned posture near x* and stays in A.
#[test]
fn seeded_ik_starts_in_the_branch_nearest_the_previous_posture() {
    let mut n = Oarbf::new(&[[0.0, 1.0]], &[[-1.0, 1.0]], &[0.0], &[0.0], 20.0, 0.5).unwrap();
    n.set_beta_q(2.0).unwrap();
    for k in 1..=10 {
        let x = k as f64 * 0.1;
        n.add_unit(&[x], &[x]).unwrap();
    }
    for k in 80..=100 {
        let x = k as f64 * 0.01;
        n.add_unit(&[x], &[-x]).unwrap();
    }
    for _ in 0..200 {
        for k in 0..=20 {
            let x = k as f64 * 0.05;
            n.train(&[x], &[x], 1.0).unwrap();
        }
        for k in 80..=100 {
            let x = k as f64 * 0.01;
            n.train(&[x], &[-x], 1.0).unwrap();
        }
    }
    let mut query = Query::new(QueryParams::default(), 2, 64);
    let (mut qo, mut xo) = ([0.0], [0.0]);
    for target in [0.85, 0.9, 0.95] {
        query.ik(&n, &[target], &[0.3], &mut qo, &mut xo).unwrap();
        assert!((qo[0] - target).abs() < 0.1, "A at {target}: {}", qo[0]);
        query.ik(&n, &[target], &[-0.8], &mut qo, &mut xo).unwrap();
        assert!((qo[0] + target).abs() < 0.1, "B at {target}: {}", qo[0]);
    }
}

/// Retargeting: on a coarse net (units every 0.25 on q = 2x − 1, broad
/// kernels) the loop's fixed points miss x*; one more loop driven with
/// x* + (x* − x̂) brings the net's own x̂ nearer (never farther: the
/// better answer is kept) and the true error down. Above the threshold
/// nothing changes, to the bit.
#[test]
fn retargeting_brings_the_answer_nearer_the_goal() {
    let mut n = Oarbf::new(&[[0.0, 1.0]], &[[-1.0, 1.0]], &[0.0], &[-1.0], 3.0, 0.5).unwrap();
    for k in 1..=4 {
        let x = k as f64 * 0.25;
        n.add_unit(&[x], &[2.0 * x - 1.0]).unwrap();
    }
    for _ in 0..300 {
        for k in 0..=20 {
            let x = k as f64 * 0.05;
            n.train(&[x], &[2.0 * x - 1.0], 1.0).unwrap();
        }
    }
    let off = QueryParams {
        retarget_rounds: 0,
        ..QueryParams::default()
    };
    let on = QueryParams {
        retarget_rounds: 1,
        retarget_above: 1e-4,
        ..QueryParams::default()
    };
    let never = QueryParams {
        retarget_rounds: 1,
        retarget_above: 10.0,
        ..QueryParams::default()
    };
    let (mut a, mut b, mut c) = (
        Query::new(off, 2, 8),
        Query::new(on, 2, 8),
        Query::new(never, 2, 8),
    );
    let (mut qa, mut xa, mut qb, mut xb, mut qc, mut xc) =
        ([0.0], [0.0], [0.0], [0.0], [0.0], [0.0]);
    let (mut err_off, mut err_on, mut worst_miss_off) = (0.0f64, 0.0f64, 0.0f64);
    for k in 1..20 {
        let x = k as f64 * 0.05;
        let oa = a.ik(&n, &[x], &[0.0], &mut qa, &mut xa).unwrap();
        let ob = b.ik(&n, &[x], &[0.0], &mut qb, &mut xb).unwrap();
        c.ik(&n, &[x], &[0.0], &mut qc, &mut xc).unwrap();
        assert_eq!(
            (qa, xa),
            (qc, xc),
            "a threshold above every miss changed x = {x}"
        );
        let (miss_a, miss_b) = ((xa[0] - x).abs(), (xb[0] - x).abs());
        assert!(
            miss_b <= miss_a + 1e-12,
            "x = {x}: miss {miss_b} > {miss_a}"
        );
        assert!(
            (ob.residual - miss_b).abs() < 1e-9,
            "x = {x}: {ob:?} vs {miss_b}"
        );
        if miss_a > 1e-4 {
            assert!(ob.iterations > oa.iterations, "x = {x}: no second loop");
        }
        worst_miss_off = worst_miss_off.max(miss_a);
        // True error: the map is x = (q + 1)/2.
        err_off += ((qa[0] + 1.0) / 2.0 - x).powi(2);
        err_on += ((qb[0] + 1.0) / 2.0 - x).powi(2);
    }
    assert!(
        worst_miss_off > 0.01,
        "the loop reached every goal: {worst_miss_off}"
    );
    assert!(
        err_on < 0.5 * err_off,
        "true error {err_on} vs {err_off} without"
    );
}

#[test]
fn feedback_loop_keeps_the_branch_of_the_previous_posture() {
    let mut n = Oarbf::new(&[[0.0, 1.0]], &[[-1.0, 1.0]], &[0.5], &[0.5], 5.0, 0.5).unwrap();
    for k in 1..=10 {
        let q = k as f64 * 0.1;
        n.add_unit(&[q], &[q]).unwrap();
        n.add_unit(&[q], &[-q]).unwrap();
    }
    for _ in 0..400 {
        for k in 1..=40 {
            let q = k as f64 * 0.025;
            n.train(&[q], &[q], 1.0).unwrap();
            n.train(&[q], &[-q], 1.0).unwrap();
        }
    }
    let mut query = Query::new(QueryParams::default(), 2, 32);
    let (mut qo, mut xo) = ([0.0], [0.0]);
    for target in [0.3, 0.5, 0.8] {
        query.ik(&n, &[target], &[0.6], &mut qo, &mut xo).unwrap();
        assert!((qo[0] - target).abs() < 0.08, "up: {}", qo[0]);
        query.ik(&n, &[target], &[-0.6], &mut qo, &mut xo).unwrap();
        assert!((qo[0] + target).abs() < 0.08, "down: {}", qo[0]);
        // Tracked from x = 0.6 (where q = ±0.6): the same branches,
        // with every step's iterations counted.
        let o = query
            .ik_tracked(&n, &[0.6], &[target], &[-0.6], 5, &mut qo, &mut xo)
            .unwrap();
        assert!((qo[0] + target).abs() < 0.08, "tracked down: {}", qo[0]);
        assert!(o.iterations >= 5, "{o:?}");
        query
            .ik_tracked(&n, &[0.6], &[target], &[0.6], 5, &mut qo, &mut xo)
            .unwrap();
        assert!((qo[0] - target).abs() < 0.08, "tracked up: {}", qo[0]);
    }
    assert!(query
        .ik_tracked(&n, &[0.6, 0.1], &[0.3], &[0.6], 5, &mut qo, &mut xo)
        .is_err());
}

/// One pass at z = [x, q] (§5.1's convergence criteria, no feedback): a
/// pair of a learned branch is reproduced; the same x with a posture no
/// branch has there (between the two) is not. Wrong sizes and non-finite
/// input are refused.
#[test]
fn reconstruction_tells_a_learned_pair_from_another_branch() {
    // Two branches over x in [0.8, 1]: q = x and q = −x.
    let mut n = Oarbf::new(&[[0.0, 1.0]], &[[-1.0, 1.0]], &[0.8], &[0.8], 20.0, 0.5).unwrap();
    for k in 80..=100 {
        let x = k as f64 * 0.01;
        n.add_unit(&[x], &[x]).unwrap();
        n.add_unit(&[x], &[-x]).unwrap();
    }
    for _ in 0..200 {
        for k in 80..=100 {
            let x = k as f64 * 0.01;
            n.train(&[x], &[x], 1.0).unwrap();
            n.train(&[x], &[-x], 1.0).unwrap();
        }
    }
    let mut query = Query::new(QueryParams::default(), 2, 64);
    for x in [0.85, 0.9, 0.95] {
        let (ex, eq) = query.reconstruction(&n, &[x], &[x]).unwrap();
        assert!(
            ex < 0.01 && eq < 0.02,
            "learned pair at {x}: {ex} m, {eq} rad"
        );
        let (_, eq_mid) = query.reconstruction(&n, &[x], &[0.0]).unwrap();
        assert!(
            eq_mid > 10.0 * eq,
            "a posture between the branches at {x}: {eq_mid} rad"
        );
    }
    assert!(query.reconstruction(&n, &[0.9, 0.1], &[0.9]).is_err());
    assert!(query.reconstruction(&n, &[f64::NAN], &[0.9]).is_err());
}
