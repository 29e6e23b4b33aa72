//! Online Associative RBF network (thesis §5.1–5.2, Eq. 5.1–5.5) with the
//! parameter-sharing technique: the net has no clustering of its own; a unit
//! is added exactly when an LLM inserts a prototype.
//!
//! The net is autoassociative over z = [x, q], each coordinate normalised to
//! [−1, 1] from the task bounds (metres) and joint limits (radians). Queries
//! run the output-feedback loop of Fig. 5.1.2 and allocate nothing once a
//! [`Query`] has been sized for the net.

use serde::{Deserialize, Serialize};
use std::ops::Range;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum OarbfError {
    #[error("{what} has {got} values, expected {expected}")]
    Dimension {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("{what} is not finite: {values:?}")]
    NonFinite {
        what: &'static str,
        values: Vec<f64>,
    },
    #[error("invalid OARBF setup: {0}")]
    Setup(String),
}

/// Query settings of the feedback loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QueryParams {
    /// E_th: stop when the driven half is reproduced within this distance
    /// (metres for IK, radians for FK), or when the fed-back half moves by
    /// less than `fixed_point_tol` (normalised units, [−1, 1] over a
    /// joint's range) between iterations. Most IK queries end at the fixed
    /// point (the net's own x̂ of a learned posture rarely reproduces x*
    /// within 1 mm); the loop contracts about 10× per iteration there, so
    /// 10⁻⁴ leaves the answer ~10⁻⁵ of a range from the exact fixed point:
    /// on the 309-unit benchmark net (`sim/examples/oarbf_query.rs`) IK
    /// RMSE 7.334 mm against 7.329 mm at 10⁻⁶ with the seeded start and
    /// retargeting (8.443 / 8.451 mm without retargeting, 4.346 / 4.348 mm
    /// from q_prev itself), 6.6 instead of 9.9 iterations.
    pub e_th: f64,
    pub fixed_point_tol: f64,
    pub max_iterations: usize,
    /// IK start (the choice the previous state makes, §5.1): the loop
    /// starts from the learned posture nearest q_prev among the units
    /// whose task part reaches x* within `seed_window` of the best
    /// (−βx‖x* − cx‖² ≥ best − seed_window), instead of from q_prev
    /// itself. 0 starts from q_prev. Table 5.3.1: consistency 90–94 % →
    /// 100 % in all 10 runs (windows 3–12 alike), README "IK start".
    #[serde(default = "default_seed_window")]
    pub seed_window: f64,
    /// IK: when the loop ends with the net's own x̂ more than
    /// `retarget_above` (metres) from x*, up to this many more loops from
    /// the posture reached, each driven with the previous drive + (x* − x̂),
    /// keeping the answer whose x̂ is nearest x*. 0: off (§5.1's loop).
    #[serde(default = "default_retarget_rounds")]
    pub retarget_rounds: usize,
    #[serde(default = "default_retarget_above")]
    pub retarget_above: f64,
}

fn default_retarget_rounds() -> usize {
    1
}

fn default_retarget_above() -> f64 {
    0.005
}

fn default_seed_window() -> f64 {
    3.0
}

impl Default for QueryParams {
    fn default() -> Self {
        QueryParams {
            e_th: 1e-3,
            fixed_point_tol: 1e-4,
            max_iterations: 200,
            seed_window: default_seed_window(),
            retarget_rounds: default_retarget_rounds(),
            retarget_above: default_retarget_above(),
        }
    }
}

/// One query's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QueryOutcome {
    pub iterations: usize,
    pub converged: bool,
    /// ‖driven − its reconstruction‖ at the end (metres or radians).
    pub residual: f64,
}

/// Activations below e^−CUTOFF of the largest are exactly zero.
const CUTOFF: f64 = 30.0;

/// Most compass-search evaluations of an FK search ([`Query::fk_search`]).
pub const FK_SEARCH_EVALS: usize = 200;

/// Units per block in the loops over the units (one AVX-512 or two AVX2
/// vectors of f64).
const LANES: usize = 8;

static PORTABLE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// For benchmarks: `true` makes every net use the portable (SSE2) code
/// even where AVX2 or AVX-512 is available, to measure them side by side.
pub fn set_portable_only(on: bool) {
    PORTABLE_ONLY.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// The instruction sets the loops over the units are compiled for; the
/// same operations in the same order in each, so bit-identical results.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Isa {
    Portable,
    Avx2,
    Avx512,
}

#[inline]
fn isa() -> Isa {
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
fn exp_nonpositive(r: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_2e-1;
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

/// Eq. 5.2: βq = (n/m)·βx for n task and m joint coordinates.
pub fn eq_5_2_beta_q(n: usize, m: usize, beta_x: f64) -> f64 {
    n as f64 / m as f64 * beta_x
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Oarbf {
    n: usize,
    m: usize,
    beta_x: f64,
    beta_q: f64,
    eta: f64,
    /// Per coordinate of z: low and high bound (metres, then radians).
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Unit centres, normalised, coordinate-major: `centres[k][i]` is
    /// coordinate k of unit i (so that every step over the units is a
    /// straight loop the compiler vectorises).
    centres: Vec<Vec<f64>>,
    /// Output weights W, normalised, coordinate-major like the centres:
    /// `out[k][i]` is row k of unit i's output column.
    out: Vec<Vec<f64>>,
    #[serde(skip)]
    h: Vec<f64>,
    #[serde(skip)]
    z: Vec<f64>,
    #[serde(skip)]
    zhat: Vec<f64>,
}

impl Oarbf {
    /// `task_bounds` (m) and `joint_limits` (rad) give the normalisation;
    /// the first unit sits at (x_home, q_home) with its output column equal
    /// to its centre (§5.1). βq = (n/m)·βx (Eq. 5.2).
    pub fn new(
        task_bounds: &[[f64; 2]],
        joint_limits: &[[f64; 2]],
        x_home: &[f64],
        q_home: &[f64],
        beta_x: f64,
        eta: f64,
    ) -> Result<Self, OarbfError> {
        let (n, m) = (task_bounds.len(), joint_limits.len());
        if n == 0 || m == 0 {
            return Err(OarbfError::Setup(
                "task and joint spaces must not be empty".into(),
            ));
        }
        for [l, h] in task_bounds.iter().chain(joint_limits) {
            if !(l.is_finite() && h.is_finite() && l < h) {
                return Err(OarbfError::Setup(format!(
                    "bound [{l}, {h}]: need finite low < high"
                )));
            }
        }
        if !(beta_x > 0.0 && beta_x.is_finite() && eta > 0.0 && eta.is_finite()) {
            return Err(OarbfError::Setup(format!(
                "beta_x = {beta_x}, eta = {eta}: both must be finite numbers > 0"
            )));
        }
        let mut net = Oarbf {
            n,
            m,
            beta_x,
            beta_q: eq_5_2_beta_q(n, m, beta_x),
            eta,
            lo: task_bounds
                .iter()
                .chain(joint_limits)
                .map(|b| b[0])
                .collect(),
            hi: task_bounds
                .iter()
                .chain(joint_limits)
                .map(|b| b[1])
                .collect(),
            centres: vec![Vec::new(); n + m],
            out: vec![Vec::new(); n + m],
            h: Vec::new(),
            z: vec![0.0; n + m],
            zhat: vec![0.0; n + m],
        };
        net.check(x_home, q_home)?;
        let mut z = vec![0.0; n + m];
        net.normalise(x_home, q_home, &mut z);
        net.push_unit(&z, &z);
        Ok(net)
    }

    fn push_unit(&mut self, centre: &[f64], col: &[f64]) {
        for (k, (c, w)) in centre.iter().zip(col).enumerate() {
            self.centres[k].push(*c);
            self.out[k].push(*w);
        }
    }

    pub fn units(&self) -> usize {
        self.centres[0].len()
    }
    pub fn input_dim(&self) -> usize {
        self.n
    }
    pub fn joints(&self) -> usize {
        self.m
    }
    pub fn beta_x(&self) -> f64 {
        self.beta_x
    }
    pub fn beta_q(&self) -> f64 {
        self.beta_q
    }

    /// Overrides Eq. 5.2's βq = (n/m)·βx with an explicit joint-space
    /// spread (normalised units). The thesis tuned βx and βq by pattern
    /// search to favour IK over FK (§5.3); a larger βq lets the joint half
    /// select units more sharply (better branch separation and FK, coarser
    /// IK). Call it before training: the output weights are learned for one
    /// kernel.
    pub fn set_beta_q(&mut self, beta_q: f64) -> Result<(), OarbfError> {
        if !(beta_q > 0.0 && beta_q.is_finite()) {
            return Err(OarbfError::Setup(format!(
                "beta_q = {beta_q}: must be a finite number > 0"
            )));
        }
        self.beta_q = beta_q;
        Ok(())
    }

    fn check(&self, x: &[f64], q: &[f64]) -> Result<(), OarbfError> {
        if x.len() != self.n {
            return Err(OarbfError::Dimension {
                what: "x",
                got: x.len(),
                expected: self.n,
            });
        }
        if q.len() != self.m {
            return Err(OarbfError::Dimension {
                what: "q",
                got: q.len(),
                expected: self.m,
            });
        }
        if x.iter().chain(q).any(|v| !v.is_finite()) {
            return Err(OarbfError::NonFinite {
                what: "sample",
                values: x.iter().chain(q).copied().collect(),
            });
        }
        Ok(())
    }

    fn normalise(&self, x: &[f64], q: &[f64], z: &mut [f64]) {
        for (k, v) in x.iter().chain(q).enumerate() {
            z[k] = 2.0 * (v - self.lo[k]) / (self.hi[k] - self.lo[k]) - 1.0;
        }
    }

    fn denormalise(&self, k: usize, u: f64) -> f64 {
        self.lo[k] + (u + 1.0) * 0.5 * (self.hi[k] - self.lo[k])
    }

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
    fn activations(&self, z: &[f64], h: &mut Vec<f64>, rest: Range<usize>, pre: &[f64]) {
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
    fn seed_posture(&self, z: &mut [f64], pre: &[f64], window: f64) {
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
    fn partial_sums(&self, z: &[f64], coords: Range<usize>, pre: &mut Vec<f64>) {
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
    fn activations_body(&self, z: &[f64], h: &mut Vec<f64>, rest: Range<usize>, pre: &[f64]) {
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
    fn output(&self, h: &[f64], zhat: &mut [f64]) {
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
    fn output_body(&self, h: &[f64], zhat: &mut [f64]) {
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

    /// z = [x, q] normalised to [−1, 1] (for the offline baseline).
    pub fn normalised(&self, x: &[f64], q: &[f64]) -> Vec<f64> {
        let mut z = vec![0.0; self.n + self.m];
        self.normalise(x, q, &mut z);
        z
    }

    /// Eq. 5.1 activations for a normalised z (for the offline baseline).
    pub fn activations_of(&self, z: &[f64], h: &mut Vec<f64>) {
        self.activations(z, h, 0..0, &[])
    }

    /// Replaces all units: normalised centres and output columns, `n + m`
    /// values per unit (for the offline baseline's batch fit).
    pub fn set_units(&mut self, centres: &[f64], out: &[f64]) -> Result<(), OarbfError> {
        let d = self.n + self.m;
        if centres.is_empty() || centres.len() % d != 0 || out.len() != centres.len() {
            return Err(OarbfError::Setup(format!(
                "{} centre and {} output values for units of {d}",
                centres.len(),
                out.len()
            )));
        }
        if centres.iter().chain(out).any(|v| !v.is_finite()) {
            return Err(OarbfError::Setup("non-finite unit parameters".into()));
        }
        for row in self.centres.iter_mut().chain(self.out.iter_mut()) {
            row.clear();
        }
        for (c, w) in centres.chunks_exact(d).zip(out.chunks_exact(d)) {
            self.push_unit(c, w);
        }
        Ok(())
    }

    /// Parameter sharing (§5.2): a unit centred at the sample an LLM just
    /// inserted a prototype for; its output column copies that of the
    /// nearest unit (in normalised z).
    pub fn add_unit(&mut self, x: &[f64], q: &[f64]) -> Result<(), OarbfError> {
        self.check(x, q)?;
        let d = self.n + self.m;
        let mut z = std::mem::take(&mut self.z);
        z.resize(d, 0.0);
        self.normalise(x, q, &mut z);
        // Squared distances to every unit, in the activation buffer.
        let mut dist = std::mem::take(&mut self.h);
        dist.clear();
        dist.resize(self.units(), 0.0);
        for (row, zk) in self.centres.iter().zip(&z) {
            for (s, c) in dist.iter_mut().zip(row) {
                *s += (c - zk) * (c - zk);
            }
        }
        let nearest = (0..dist.len())
            .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))
            .expect("the net has at least its first unit");
        self.h = dist;
        for k in 0..d {
            let w = self.out[k][nearest];
            self.centres[k].push(z[k]);
            self.out[k].push(w);
        }
        self.z = z;
        Ok(())
    }

    /// Eq. 5.4–5.5: one gradient step on E = ½·w·‖z − ẑ‖² for the sample
    /// (x, q) with Goal-Babbling weight `w` (the ½ only rescales η, as for
    /// the LLM).
    pub fn train(&mut self, x: &[f64], q: &[f64], w: f64) -> Result<(), OarbfError> {
        self.check(x, q)?;
        if !(w.is_finite() && w >= 0.0) {
            return Err(OarbfError::NonFinite {
                what: "weight",
                values: vec![w],
            });
        }
        if w == 0.0 {
            return Ok(());
        }
        let d = self.n + self.m;
        let (mut z, mut zhat, mut h) = (
            std::mem::take(&mut self.z),
            std::mem::take(&mut self.zhat),
            std::mem::take(&mut self.h),
        );
        z.resize(d, 0.0);
        zhat.resize(d, 0.0);
        self.normalise(x, q, &mut z);
        self.activations(&z, &mut h, 0..0, &[]);
        self.output(&h, &mut zhat);
        let g = self.eta * w;
        for (k, row) in self.out.iter_mut().enumerate() {
            let e = g * (z[k] - zhat[k]);
            for (o, &hi) in row.iter_mut().zip(&h) {
                *o += e * hi;
            }
        }
        (self.z, self.zhat, self.h) = (z, zhat, h);
        Ok(())
    }
}

/// Reusable buffers for feedback-loop queries; sized for a net, so that a
/// query allocates nothing (until the net outgrows `capacity` units).
#[derive(Debug, Clone)]
pub struct Query {
    pub params: QueryParams,
    h: Vec<f64>,
    z: Vec<f64>,
    zhat: Vec<f64>,
    /// IK: every unit's partial exponent over the driven x half, which no
    /// iteration changes (computed once per query).
    pre: Vec<f64>,
    /// Tracked IK: the moving target and the previous answer.
    target: Vec<f64>,
    prev: Vec<f64>,
    /// IK retargeting: the goal x* (normalised) and the best answer so far
    /// (z, then ẑ).
    goal: Vec<f64>,
    best: Vec<f64>,
}

impl Query {
    /// Buffers for up to `capacity` units of a net with `dim` = n + m.
    pub fn new(params: QueryParams, dim: usize, capacity: usize) -> Self {
        Query {
            params,
            h: Vec::with_capacity(capacity),
            pre: Vec::with_capacity(capacity),
            z: vec![0.0; dim],
            zhat: vec![0.0; dim],
            target: vec![0.0; dim],
            prev: vec![0.0; dim],
            goal: vec![0.0; dim],
            best: vec![0.0; 2 * dim],
        }
    }

    /// Tracked IK, as a controller following a path uses the net: the
    /// target moves from `x_from` (m, where the arm is at `q_prev`) to
    /// `x_target` in `steps` straight-line steps, each query starting from
    /// the previous answer. Answers stay in the branch of `q_prev` where a
    /// direct query may jump (Table 5.3.1: tracked 100 %, direct 90–94 %).
    /// The outcome is the last step's, with the iterations of all steps.
    #[allow(clippy::too_many_arguments)]
    pub fn ik_tracked(
        &mut self,
        net: &Oarbf,
        x_from: &[f64],
        x_target: &[f64],
        q_prev: &[f64],
        steps: usize,
        q_out: &mut [f64],
        x_out: &mut [f64],
    ) -> Result<QueryOutcome, OarbfError> {
        let (n, m) = (net.n, net.m);
        if x_from.len() != n || x_target.len() != n || q_prev.len() != m {
            return Err(OarbfError::Dimension {
                what: "tracked IK input",
                got: x_from.len() + x_target.len() + q_prev.len(),
                expected: 2 * n + m,
            });
        }
        let (mut target, mut prev) = (
            std::mem::take(&mut self.target),
            std::mem::take(&mut self.prev),
        );
        target.resize(n, 0.0);
        prev.resize(m, 0.0);
        prev.copy_from_slice(q_prev);
        let steps = steps.max(1);
        let mut total = 0;
        let mut r = Ok(QueryOutcome {
            iterations: 0,
            converged: false,
            residual: f64::INFINITY,
        });
        for k in 1..=steps {
            let t = k as f64 / steps as f64;
            for ((v, a), b) in target.iter_mut().zip(x_from).zip(x_target) {
                *v = a + t * (b - a);
            }
            r = self.ik(net, &target, &prev, q_out, x_out);
            match &r {
                Ok(o) => total += o.iterations,
                Err(_) => break,
            }
            prev.copy_from_slice(q_out);
        }
        (self.target, self.prev) = (target, prev);
        r.map(|o| QueryOutcome {
            iterations: total,
            ..o
        })
    }

    /// IK through the feedback loop (Fig. 5.1.2a): drive with x* (metres),
    /// start from q_prev (radians), feed q̂ back until x̂ reproduces x*
    /// within E_th or q̂ reaches a fixed point. Writes q̂ to `q_out` and the
    /// net's own x̂ to `x_out`.
    pub fn ik(
        &mut self,
        net: &Oarbf,
        x_target: &[f64],
        q_prev: &[f64],
        q_out: &mut [f64],
        x_out: &mut [f64],
    ) -> Result<QueryOutcome, OarbfError> {
        self.run(net, true, x_target, q_prev, q_out, x_out)
    }

    /// FK through the feedback loop (Fig. 5.1.2b): drive with q* (radians),
    /// start from x_prev (metres), feed x̂ back. Writes x̂ to `x_out` and the
    /// net's own q̂ to `q_out`.
    pub fn fk(
        &mut self,
        net: &Oarbf,
        q_target: &[f64],
        x_prev: &[f64],
        x_out: &mut [f64],
        q_out: &mut [f64],
    ) -> Result<QueryOutcome, OarbfError> {
        self.run(net, false, q_target, x_prev, q_out, x_out)
    }

    /// FK by the loop's own convergence criterion instead of its iteration
    /// (§5.1: an FK query has converged when the net reproduces the driven
    /// posture, E^q = ‖q* − q̂‖ ≤ E_th): the net is driven by q*, and its
    /// task state x is the one that minimises E^q(x) = ‖q* − [W h(x,
    /// q*)]_q‖ (radians), found first over the units' task centres, then by
    /// a compass search around the best (steps halving from 0.02 to 10⁻⁴
    /// normalised units, at most [`FK_SEARCH_EVALS`] evaluations); the
    /// answer is the net's output x̂ in that state, with its own q̂. The
    /// plain loop ([`Self::fk`]) from an unrelated x_prev stays near it, as
    /// the x kernel is the sharper one when βx > βq: planar10-oarbf FK
    /// 380–630 mm from x_home, 15–22 mm this way (Table 5.3.1, 10 runs),
    /// 52–63 mm if the loop is then iterated from the state found (it
    /// drifts away from it; 2 runs).
    /// `iterations` counts the one-pass evaluations (units + search + 1);
    /// the q half's part of the exponents is computed once.
    pub fn fk_search(
        &mut self,
        net: &Oarbf,
        q_target: &[f64],
        x_out: &mut [f64],
        q_out: &mut [f64],
    ) -> Result<QueryOutcome, OarbfError> {
        let (n, m) = (net.n, net.m);
        let d = n + m;
        // Validates q* (and the buffers' sizes) like any query: the task
        // half is a placeholder, inside the bounds.
        self.prev.clear();
        self.prev.extend_from_slice(&net.lo[..n]);
        net.check(&self.prev, q_target)?;
        if q_out.len() != m || x_out.len() != n {
            return Err(OarbfError::Dimension {
                what: "output buffer",
                got: q_out.len() + x_out.len(),
                expected: d,
            });
        }
        self.z.resize(d, 0.0);
        self.zhat.resize(d, 0.0);
        net.normalise(&self.prev, q_target, &mut self.z);
        net.partial_sums(&self.z, n..d, &mut self.pre);
        // E^q² at the normalised task position held in z[..n].
        let eval = |qy: &mut Query| -> f64 {
            net.activations(&qy.z, &mut qy.h, 0..n, &qy.pre);
            net.output(&qy.h, &mut qy.zhat);
            let mut e2 = 0.0;
            for k in n..d {
                let e = net.denormalise(k, qy.zhat[k]) - net.denormalise(k, qy.z[k]);
                e2 += e * e;
            }
            e2
        };
        let (mut best_e, mut best_i) = (f64::INFINITY, 0);
        for i in 0..net.units() {
            for k in 0..n {
                self.z[k] = net.centres[k][i];
            }
            let e = eval(self);
            if e < best_e {
                (best_e, best_i) = (e, i);
            }
        }
        // target: the best normalised task position so far.
        self.target.clear();
        self.target.extend((0..n).map(|k| net.centres[k][best_i]));
        let (mut step, mut evals) = (0.02, 0);
        while step >= 1e-4 && evals < FK_SEARCH_EVALS {
            let mut improved = false;
            for k in 0..n {
                for sign in [1.0, -1.0] {
                    self.z[..n].copy_from_slice(&self.target);
                    self.z[k] = (self.z[k] + sign * step).clamp(-1.0, 1.0);
                    let e = eval(self);
                    evals += 1;
                    if e < best_e {
                        best_e = e;
                        self.target[k] = self.z[k];
                        improved = true;
                    }
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
        // The answer: the net's output in that state (x̂ and its own q̂).
        self.z[..n].copy_from_slice(&self.target);
        let e = eval(self).sqrt();
        for k in 0..n {
            x_out[k] = net.denormalise(k, self.zhat[k]);
        }
        for k in 0..m {
            q_out[k] = net.denormalise(n + k, self.zhat[n + k]);
        }
        Ok(QueryOutcome {
            iterations: net.units() + evals + 1,
            converged: e <= self.params.e_th,
            residual: e,
        })
    }

    fn run(
        &mut self,
        net: &Oarbf,
        inverse: bool,
        driven: &[f64],
        start: &[f64],
        q_out: &mut [f64],
        x_out: &mut [f64],
    ) -> Result<QueryOutcome, OarbfError> {
        let (n, m) = (net.n, net.m);
        let d = n + m;
        let (x0, q0) = if inverse {
            (driven, start)
        } else {
            (start, driven)
        };
        net.check(x0, q0)?;
        if q_out.len() != m || x_out.len() != n {
            return Err(OarbfError::Dimension {
                what: "output buffer",
                got: q_out.len() + x_out.len(),
                expected: d,
            });
        }
        self.z.resize(d, 0.0);
        self.zhat.resize(d, 0.0);
        net.normalise(x0, q0, &mut self.z);
        // The driven half occupies [dr.0, dr.1) of z, the fed-back half the rest.
        let dr = if inverse { (0, n) } else { (n, d) };
        let mut outcome = QueryOutcome {
            iterations: 0,
            converged: false,
            residual: f64::INFINITY,
        };
        let rest = if inverse {
            net.partial_sums(&self.z, 0..n, &mut self.pre);
            if self.params.seed_window > 0.0 {
                net.seed_posture(&mut self.z, &self.pre, self.params.seed_window);
            }
            n..d
        } else {
            self.pre.clear();
            0..d
        };
        outcome = self.iterate(net, dr, rest.clone(), outcome);
        if inverse && self.params.retarget_rounds > 0 {
            outcome = self.retarget(net, outcome);
        }
        // Results: the fed-back half as answer, the driven half's reconstruction.
        for k in 0..n {
            x_out[k] = net.denormalise(k, if inverse { self.zhat[k] } else { self.z[k] });
        }
        for k in 0..m {
            q_out[k] = net.denormalise(
                n + k,
                if inverse {
                    self.z[n + k]
                } else {
                    self.zhat[n + k]
                },
            );
        }
        Ok(outcome)
    }

    /// IK retargeting ([`QueryParams::retarget_rounds`]): while the net's
    /// own x̂ misses x* by more than `retarget_above`, drive the loop with
    /// x_drive + (x* − x̂) from the posture reached, and keep the answer
    /// whose x̂ is nearest x*. z holds the drive (normalised), ẑ the output.
    fn retarget(&mut self, net: &Oarbf, first: QueryOutcome) -> QueryOutcome {
        let (n, d) = (net.n, net.n + net.m);
        let miss = |net: &Oarbf, zhat: &[f64], goal: &[f64]| -> f64 {
            (0..n)
                .map(|k| {
                    let e = net.denormalise(k, zhat[k]) - net.denormalise(k, goal[k]);
                    e * e
                })
                .sum::<f64>()
                .sqrt()
        };
        self.goal.resize(d, 0.0);
        self.best.resize(2 * d, 0.0);
        self.goal[..n].copy_from_slice(&self.z[..n]);
        let mut best_miss = miss(net, &self.zhat, &self.goal);
        let mut best_outcome = QueryOutcome {
            residual: best_miss,
            ..first
        };
        self.best[..d].copy_from_slice(&self.z);
        self.best[d..2 * d].copy_from_slice(&self.zhat);
        let mut iterations = first.iterations;
        for _ in 0..self.params.retarget_rounds {
            if best_miss <= self.params.retarget_above {
                break;
            }
            for k in 0..n {
                self.z[k] += self.goal[k] - self.zhat[k];
            }
            net.partial_sums(&self.z, 0..n, &mut self.pre);
            let o = self.iterate(net, (0, n), n..d, first);
            iterations += o.iterations;
            let m = miss(net, &self.zhat, &self.goal);
            if m < best_miss {
                best_miss = m;
                best_outcome = QueryOutcome { residual: m, ..o };
                self.best[..d].copy_from_slice(&self.z);
                self.best[d..2 * d].copy_from_slice(&self.zhat);
            }
        }
        self.z.copy_from_slice(&self.best[..d]);
        self.zhat.copy_from_slice(&self.best[d..2 * d]);
        self.z[..n].copy_from_slice(&self.goal[..n]);
        QueryOutcome {
            iterations,
            ..best_outcome
        }
    }

    /// The feedback loop proper: iterate from z until the driven half
    /// `dr` is reproduced within E_th or the fed-back half stops moving.
    fn iterate(
        &mut self,
        net: &Oarbf,
        dr: (usize, usize),
        rest: Range<usize>,
        mut outcome: QueryOutcome,
    ) -> QueryOutcome {
        let d = net.n + net.m;
        for it in 1..=self.params.max_iterations {
            net.activations(&self.z, &mut self.h, rest.clone(), &self.pre);
            net.output(&self.h, &mut self.zhat);
            // Residual of the driven half, in metres or radians.
            let mut r2 = 0.0;
            for k in dr.0..dr.1 {
                let e = net.denormalise(k, self.zhat[k]) - net.denormalise(k, self.z[k]);
                r2 += e * e;
            }
            let mut moved = 0.0f64;
            for k in (0..d).filter(|k| !(dr.0..dr.1).contains(k)) {
                moved = moved.max((self.zhat[k] - self.z[k]).abs());
                self.z[k] = self.zhat[k];
            }
            outcome = QueryOutcome {
                iterations: it,
                converged: false,
                residual: r2.sqrt(),
            };
            if outcome.residual <= self.params.e_th || moved < self.params.fixed_point_tol {
                outcome.converged = true;
                break;
            }
        }
        outcome
    }
}

#[cfg(test)]
mod tests {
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
        let mut rng = crate::rng::Rng::seed(seed);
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
}
