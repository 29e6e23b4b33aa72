//! Lock-free, allocation-free latency histogram (log-linear buckets, ~3%
//! resolution) shared between the control loop, which records, and the
//! status publisher, which reads percentiles.

use std::sync::atomic::{AtomicU64, Ordering};

const SUB: u32 = 5; // 32 sub-buckets per power of two
const BUCKETS: usize = 64 * 32;

pub struct Histogram {
    counts: Box<[AtomicU64]>,
    total: AtomicU64,
    max: AtomicU64,
}

fn index(v: u64) -> usize {
    if v < 32 {
        return v as usize;
    }
    let msb = 63 - v.leading_zeros();
    let shift = msb - SUB;
    (((msb - SUB + 1) << SUB) | ((v >> shift) as u32 & 31)) as usize
}

fn lower_bound(i: usize) -> u64 {
    if i < 32 {
        return i as u64;
    }
    let e = (i >> SUB) as u32 - 1;
    let sub = (i & 31) as u64;
    (32 + sub) << e
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: (0..BUCKETS).map(|_| AtomicU64::new(0)).collect(),
            total: AtomicU64::new(0),
            max: AtomicU64::new(0),
        }
    }
}

impl Histogram {
    /// Records one value (e.g. nanoseconds). Wait-free; no allocation.
    pub fn record(&self, v: u64) {
        self.counts[index(v).min(BUCKETS - 1)].fetch_add(1, Ordering::Relaxed);
        self.total.fetch_add(1, Ordering::Relaxed);
        self.max.fetch_max(v, Ordering::Relaxed);
    }

    pub fn count(&self) -> u64 {
        self.total.load(Ordering::Relaxed)
    }

    pub fn max(&self) -> u64 {
        self.max.load(Ordering::Relaxed)
    }

    /// The p-quantile (0..1), as the lower bound of its bucket; 0 if empty.
    pub fn quantile(&self, p: f64) -> u64 {
        let total = self.count();
        if total == 0 {
            return 0;
        }
        let rank = ((total as f64 * p).ceil() as u64).clamp(1, total);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c.load(Ordering::Relaxed);
            if seen >= rank {
                return lower_bound(i);
            }
        }
        self.max()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotone_and_tight() {
        let mut prev = 0;
        for v in [
            0u64,
            1,
            31,
            32,
            33,
            63,
            64,
            100,
            1000,
            12_345,
            1_000_000,
            9_999_999_999,
        ] {
            let i = index(v);
            assert!(i >= prev);
            prev = i;
            let lb = lower_bound(i);
            assert!(
                lb <= v && (v - lb) as f64 <= 0.04 * v as f64 + 1.0,
                "{v}: bucket {i} lower {lb}"
            );
        }
    }

    #[test]
    fn quantiles() {
        let h = Histogram::default();
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let p50 = h.quantile(0.5) as f64;
        let p99 = h.quantile(0.99) as f64;
        assert!((p50 - 500_000.0).abs() < 0.04 * 500_000.0, "{p50}");
        assert!((p99 - 990_000.0).abs() < 0.04 * 990_000.0, "{p99}");
        assert_eq!(h.max(), 1_000_000);
    }
}
