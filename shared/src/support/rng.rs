//! Deterministic, serializable random numbers.
//!
//! xoshiro256** (Blackman & Vigna) seeded through SplitMix64, with Box–Muller
//! normals. Hand-written rather than taken from `rand` because the learner's
//! whole state, RNG included, must round-trip through serde bit-identically and
//! stay stable across dependency upgrades (a checkpoint written today must
//! replay identically next year).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rng {
    s: [u64; 4],
    /// Second Box–Muller output kept for the next call.
    spare: Option<f64>,
}

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    pub fn seed(seed: u64) -> Self {
        let mut sm = seed;
        let s = [
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
            splitmix64(&mut sm),
        ];
        Rng { s, spare: None }
    }

    /// Derives an independent stream for a sub-task (e.g. one experiment run).
    pub fn derive(seed: u64, stream: &[u64]) -> Self {
        let mut h = seed ^ 0x5851_F42D_4C95_7F2D;
        for &k in stream {
            let mut sm = h ^ k.wrapping_mul(0x2545_F491_4F6C_DD1D);
            h = splitmix64(&mut sm);
        }
        Rng::seed(h)
    }

    pub fn next_u64(&mut self) -> u64 {
        let result = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform integer in 0..n (n > 0), unbiased (Lemire's method).
    pub fn below(&mut self, n: usize) -> usize {
        assert!(n > 0, "Rng::below(0)");
        let n = n as u64;
        loop {
            let m = (self.next_u64() as u128) * (n as u128);
            let low = m as u64;
            if low >= n.wrapping_neg() % n {
                return (m >> 64) as usize;
            }
        }
    }

    /// Standard normal N(0, 1) by the Box–Muller transform.
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// Index drawn with probability proportional to `weights` (all ≥ 0, sum > 0).
    pub fn weighted(&mut self, weights: &[f64]) -> usize {
        let total: f64 = weights.iter().sum();
        let mut u = self.uniform() * total;
        for (i, &w) in weights.iter().enumerate() {
            if u < w {
                return i;
            }
            u -= w;
        }
        // Rounding left u just above the last bucket: the last positive weight.
        weights.iter().rposition(|&w| w > 0.0).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_streams_differ() {
        let mut a = Rng::seed(7);
        let mut b = Rng::seed(7);
        let mut c = Rng::derive(7, &[1]);
        let va: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let vc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
    }

    /// The generator's published reference outputs: xoshiro256** from the
    /// state [1, 2, 3, 4] (Blackman & Vigna's reference code) and
    /// SplitMix64's first output from state 0. They pin the promise that
    /// streams do not change: a checkpoint replays only if they hold.
    #[test]
    fn reference_vectors_of_the_published_generators() {
        let mut r = Rng {
            s: [1, 2, 3, 4],
            spare: None,
        };
        let got: Vec<u64> = (0..10).map(|_| r.next_u64()).collect();
        assert_eq!(
            got,
            [
                11520,
                0,
                1509978240,
                1215971899390074240,
                1216172134540287360,
                607988272756665600,
                16172922978634559625,
                8476171486693032832,
                10595114339597558777,
                2904607092377533576
            ]
        );
        let mut state = 0u64;
        assert_eq!(splitmix64(&mut state), 0xe220_a839_7b1d_cdaf);
    }

    /// babble's own derivations on top of them (seeding, sub-streams,
    /// uniforms, normals, bounded integers), pinned bit for bit.
    #[test]
    fn streams_are_pinned() {
        let mut a = Rng::seed(1);
        let mut d = Rng::derive(1, &[2, 3]);
        let got = [
            a.next_u64(),
            a.uniform().to_bits(),
            a.normal().to_bits(),
            a.normal().to_bits(),
            a.below(1000) as u64,
            d.next_u64(),
        ];
        assert_eq!(got, PINNED_STREAMS, "{got:#x?}");
    }

    const PINNED_STREAMS: [u64; 6] = [
        0xb3f2_af6d_0fc7_10c5,
        0x3fe0_a76a_b2c8_e6c9,
        0xbff0_37e6_9664_d113,
        0x3fea_618a_72b3_8c74,
        0x2b9,
        0x4452_35eb_4920_8248,
    ];

    #[test]
    fn normal_moments() {
        let mut r = Rng::seed(1);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }

    #[test]
    fn below_is_in_range_and_roughly_uniform() {
        let mut r = Rng::seed(3);
        let mut counts = [0usize; 5];
        for _ in 0..50_000 {
            counts[r.below(5)] += 1;
        }
        for c in counts {
            assert!((c as f64 - 10_000.0).abs() < 400.0, "{counts:?}");
        }
    }

    #[test]
    fn weighted_skips_zero_weights() {
        let mut r = Rng::seed(4);
        for _ in 0..10_000 {
            let i = r.weighted(&[0.0, 1.0, 0.0, 3.0, 0.0]);
            assert!(i == 1 || i == 3);
        }
    }
}
