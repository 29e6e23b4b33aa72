//! The loops over the units: Eq. 5.1's activations and the output layer,
//! compiled for AVX-512, AVX2 and portable SSE2 and dispatched at run time.
//! Every variant performs the same operations in the same order, so all
//! give the same bits.

use super::{Oarbf, CUTOFF};
use std::ops::Range;

/// Units per block in the loops over the units (one AVX-512 or two AVX2
/// vectors of f64).
pub(super) const LANES: usize = 8;

pub(super) static PORTABLE_ONLY: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// For benchmarks: `true` makes every net use the portable (SSE2) code
/// even where AVX2 or AVX-512 is available, to measure them side by side.
pub fn set_portable_only(on: bool) {
    PORTABLE_ONLY.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// The instruction sets the loops over the units are compiled for; the
/// same operations in the same order in each, so bit-identical results.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Isa {
    Portable,
    Avx2,
    Avx512,
}

#[inline]
pub(super) fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        static BEST: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        if PORTABLE_ONLY.load(std::sync::atomic::Ordering::Relaxed) {
            return Isa::Portable;
        }
        *BEST.get_or_init(|| {
            if std::is_x86_feature_detected!("avx512f") {
                Isa::Avx512
            } else if std::is_x86_feature_detected!("avx2") {
                Isa::Avx2
            } else {
                Isa::Portable
            }
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    Isa::Portable
}

/// Which code the loops over the units run (for benchmark reports).
pub fn isa_name() -> &'static str {
    match isa() {
        Isa::Portable => "portable (SSE2)",
        Isa::Avx2 => "AVX2",
        Isa::Avx512 => "AVX-512",
    }
}

/// e^r for −708 < r ≤ 0 with a relative error below 10⁻¹⁵ (tested against
/// `f64::exp`): r = k·ln 2 + f with |f| ≤ ln 2 / 2, 2^k written into the
/// exponent bits, e^f by its Taylor polynomial of degree 13 (remainder
/// < 10⁻¹⁷). Branch-free, so the loop over the units vectorises; the
/// activations are 3–5× cheaper than with `f64::exp`, which dominated a
/// query (one exponential per unit and iteration).
#[inline(always)]
pub(super) fn exp_nonpositive(r: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // 1.5·2⁵²: adding it rounds to an integer held in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let t = r * std::f64::consts::LOG2_E + SHIFT;
    let kf = t - SHIFT;
    let k = t.to_bits() as i64 - SHIFT.to_bits() as i64;
    let f = (r - kf * LN2_HI) - kf * LN2_LO;
    let mut p = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * f + c;
    }
    f64::from_bits(((k + 1023) as u64) << 52) * p
}

impl Oarbf {
    /// Eq. 5.1: hᵢ = aᵢ / Σⱼ aⱼ with aᵢ = exp(−βx‖x − cxᵢ‖² − βq‖q − cqᵢ‖²),
    /// computed relative to the largest aᵢ (no underflow far from all units).
    /// Units below e⁻³⁰ of the largest get hᵢ = 0 exactly (relative error
    /// ≤ H·e⁻³⁰ ≈ 10⁻¹¹ at 300 units) and are skipped by the output and the
    /// gradient step.
    ///
    /// `pre`, if not empty, holds every unit's partial sum over the
    /// coordinates outside `rest` (from [`Self::partial_sums`]; an IK
    /// query's driven x half stays the same in every iteration), and only
    /// the coordinates in `rest` are added to it. With `pre` over 0..s and
    /// `rest` = s..n+m the sums are taken in the same order as from
    /// scratch, so the result is the same bits.
    pub(super) fn activations(&self, z: &[f64], h: &mut Vec<f64>, rest: Range<usize>, pre: &[f64]) {
        match isa() {
            // SAFETY: the CPU has these features (checked by isa()).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.activations_avx512(z, h, rest, pre) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.activations_avx2(z, h, rest, pre) },
            _ => self.activations_body(z, h, rest, pre),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn activations_avx2(
        &self,
        z: &[f64],
        h: &mut Vec<f64>,
        rest: Range<usize>,
        pre: &[f64],
    ) {
        self.activations_body(z, h, rest, pre)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f")]
    unsafe fn activations_avx512(
        &self,
        z: &[f64],
        h: &mut Vec<f64>,
        rest: Range<usize>,
        pre: &[f64],
    ) {
        self.activations_body(z, h, rest, pre)
    }

    /// The IK start ([`QueryParams::seed_window`]): among the units whose
    /// task-space exponent `pre` (−βx‖x* − cx‖², from [`Self::partial_sums`])
    /// is within `window` of the best, the one whose posture is nearest to
    /// the posture in z's joint half (normalised); its posture replaces it.
    /// A unit is a posture the robot learned near x*, so the loop starts
    /// inside one branch — the one nearest the previous posture — instead
    /// of from an average of the branches' units weighted by q_prev (which
    /// near another branch's home, where its units are dense, lands in that
    /// branch). Unchanged if no unit qualifies (non-finite input).
    pub(super) fn seed_posture(&self, z: &mut [f64], pre: &[f64], window: f64) {
        let n = self.n;
        let best = pre.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        let (mut pick, mut nearest) = (None, f64::INFINITY);
        for (i, &p) in pre.iter().enumerate() {
            if p >= best - window {
                let mut dq = 0.0;
                for (k, zk) in z.iter().enumerate().skip(n) {
                    let e = self.centres[k][i] - zk;
                    dq += e * e;
                }
                if dq < nearest {
                    (pick, nearest) = (Some(i), dq);
                }
            }
        }
        if let Some(i) = pick {
            for (k, zk) in z.iter_mut().enumerate().skip(n) {
                *zk = self.centres[k][i];
            }
        }
    }

    /// Every unit's partial sum −Σ_{k ∈ coords} β_k (c_k − z_k)² of the
    /// exponent, in coordinate order (the order [`Self::activations`]
    /// adds them).
    pub(super) fn partial_sums(&self, z: &[f64], coords: Range<usize>, pre: &mut Vec<f64>) {
        pre.clear();
        pre.resize(self.units(), 0.0);
        for k in coords {
            let w = if k < self.n { self.beta_x } else { self.beta_q };
            let zk = z[k];
            for (s, c) in pre.iter_mut().zip(&self.centres[k]) {
                let t = c - zk;
                *s -= w * t * t;
            }
        }
    }

    /// One straight pass over the units per coordinate (the exponents),
    /// then the exponentials with the largest exponent and the sum each
    /// kept in `LANES` partial results: no loop carries a dependency
    /// through every unit, so none waits on an addition's latency per unit.
    #[inline(always)]
    pub(super) fn activations_body(
        &self,
        z: &[f64],
        h: &mut Vec<f64>,
        rest: Range<usize>,
        pre: &[f64],
    ) {
        let units = self.units();
        h.clear();
        let (start, d) = if pre.is_empty() {
            h.resize(units, 0.0);
            (0, self.n + self.m)
        } else {
            debug_assert_eq!(pre.len(), units);
            h.extend_from_slice(pre);
            (rest.start, rest.end)
        };
        let beta = |k: usize| if k < self.n { self.beta_x } else { self.beta_q };
        // Four or two coordinates per pass (fewer loads and stores of h),
        // each unit's sum still taken in coordinate order.
        let mut k = start;
        while k + 3 < d {
            let (w0, w1, w2, w3) = (beta(k), beta(k + 1), beta(k + 2), beta(k + 3));
            let (z0, z1, z2, z3) = (z[k], z[k + 1], z[k + 2], z[k + 3]);
            let c = &self.centres;
            for ((((s, c0), c1), c2), c3) in h
                .iter_mut()
                .zip(&c[k])
                .zip(&c[k + 1])
                .zip(&c[k + 2])
                .zip(&c[k + 3])
            {
                let (t0, t1, t2, t3) = (c0 - z0, c1 - z1, c2 - z2, c3 - z3);
                *s = (((*s - w0 * t0 * t0) - w1 * t1 * t1) - w2 * t2 * t2) - w3 * t3 * t3;
            }
            k += 4;
        }
        while k + 1 < d {
            let (w0, w1, z0, z1) = (beta(k), beta(k + 1), z[k], z[k + 1]);
            for ((s, c0), c1) in h.iter_mut().zip(&self.centres[k]).zip(&self.centres[k + 1]) {
                let t0 = c0 - z0;
                let t1 = c1 - z1;
                *s = (*s - w0 * t0 * t0) - w1 * t1 * t1;
            }
            k += 2;
        }
        if k < d {
            let (w0, z0) = (beta(k), z[k]);
            for (s, c0) in h.iter_mut().zip(&self.centres[k]) {
                let t0 = c0 - z0;
                *s -= w0 * t0 * t0;
            }
        }
        let mut best = [f64::NEG_INFINITY; LANES];
        let blocks = h.chunks_exact(LANES);
        for v in blocks.remainder() {
            best[0] = if *v > best[0] { *v } else { best[0] };
        }
        for b in blocks {
            for l in 0..LANES {
                best[l] = if b[l] > best[l] { b[l] } else { best[l] };
            }
        }
        let best = best
            .iter()
            .fold(f64::NEG_INFINITY, |a, &b| if b > a { b } else { a });
        let mut sum = [0.0f64; LANES];
        let mut blocks = h.chunks_exact_mut(LANES);
        for b in &mut blocks {
            for l in 0..LANES {
                let r = b[l] - best;
                let e = exp_nonpositive(r.max(-CUTOFF - 1.0));
                b[l] = if r < -CUTOFF { 0.0 } else { e };
                sum[l] += b[l];
            }
        }
        let mut total = sum.iter().sum::<f64>();
        for v in blocks.into_remainder() {
            let r = *v - best;
            let e = exp_nonpositive(r.max(-CUTOFF - 1.0));
            *v = if r < -CUTOFF { 0.0 } else { e };
            total += *v;
        }
        let inv = 1.0 / total;
        for v in h.iter_mut() {
            *v *= inv;
        }
    }

    /// Eq. 5.3: ẑ = W h.
    pub(super) fn output(&self, h: &[f64], zhat: &mut [f64]) {
        match isa() {
            // SAFETY: the CPU has these features (checked by isa()).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.output_avx512(h, zhat) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { self.output_avx2(h, zhat) },
            _ => self.output_body(h, zhat),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn output_avx2(&self, h: &[f64], zhat: &mut [f64]) {
        self.output_body(h, zhat)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f")]
    unsafe fn output_avx512(&self, h: &[f64], zhat: &mut [f64]) {
        self.output_body(h, zhat)
    }

    /// Each row as `LANES` partial sums over blocks of units (the rows'
    /// chains are independent, so they overlap in the CPU).
    #[inline(always)]
    pub(super) fn output_body(&self, h: &[f64], zhat: &mut [f64]) {
        const W: usize = 2 * LANES;
        let units = h.len();
        let full = units / W * W;
        for (zk, row) in zhat.iter_mut().zip(&self.out) {
            let mut acc = [0.0f64; W];
            for (hb, wb) in h[..full].chunks_exact(W).zip(row[..full].chunks_exact(W)) {
                for l in 0..W {
                    acc[l] += wb[l] * hb[l];
                }
            }
            let mut s = acc.iter().sum::<f64>();
            for j in full..units {
                s += row[j] * h[j];
            }
            *zk = s;
        }
    }
}
