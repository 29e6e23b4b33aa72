//! Observed samples as anchors for IK between the goals.
//!
//! An inverse estimate g_b of branch b is accurate on the goals it was
//! trained on and less so between them. The arm, though, has *observed*
//! many postures there: a sample (x_a, q_a) reached x_a exactly. For a
//! target x* near x_a the anchored answer is
//!
//! ```text
//! q* = q_a + g_b(x*) − g_b(x_a)
//! ```
//!
//! the observed posture moved by the learned map's change from x_a to x*.
//! It is exact at x* = x_a, and its error grows with the error of g_b's
//! slope (J_f·J_g − I)·(x* − x_a) instead of g_b's error itself. No
//! kinematic model is used.
//!
//! The store keeps, per task-space cell of side `cell_m` (m) and branch,
//! the most recent sample, so that anchors follow the current map. Memory
//! is bounded by `capacity` records, reserved up front: inserting does not
//! allocate in steady state.

use crate::stats::distance as dist;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Anchors {
    cell_m: f64,
    n: usize,
    m: usize,
    capacity: usize,
    /// Flat records of n + m + 1 values: x (m), q (rad), branch.
    records: Vec<f64>,
    /// (cell key, branch) → record index; rebuilt after loading.
    #[serde(skip)]
    index: HashMap<(u64, u16), usize>,
}

/// Cells searched on each side of the target's cell.
const RINGS: i64 = 2;

impl Anchors {
    /// A store for task dimension `n` (1 to 4), `m` joints, cells of
    /// `cell_m` metres, at most `capacity` records.
    pub fn new(n: usize, m: usize, cell_m: f64, capacity: usize) -> Self {
        assert!((1..=4).contains(&n), "task dimension {n}: 1 to 4 supported");
        assert!(cell_m > 0.0 && cell_m.is_finite(), "cell size {cell_m}");
        Anchors {
            cell_m,
            n,
            m,
            capacity,
            records: Vec::with_capacity(capacity * (n + m + 1)),
            index: HashMap::with_capacity(capacity),
        }
    }

    fn stride(&self) -> usize {
        self.n + self.m + 1
    }

    /// Records held.
    pub fn len(&self) -> usize {
        self.records.len() / self.stride()
    }
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    fn cell(&self, x: &[f64]) -> [i64; 4] {
        let mut c = [0i64; 4];
        for (ci, v) in c.iter_mut().zip(x) {
            *ci = (v / self.cell_m).floor().clamp(-32768.0, 32767.0) as i64;
        }
        c
    }

    fn key(c: &[i64; 4]) -> u64 {
        c.iter().enumerate().fold(0u64, |k, (i, v)| {
            k | ((((v + 32768).clamp(0, 0xFFFF)) as u64) << (16 * i))
        })
    }

    fn reindex(&mut self) {
        if self.index.len() == self.len() {
            return;
        }
        self.index.clear();
        self.index.reserve(self.capacity);
        let s = self.stride();
        for i in 0..self.len() {
            let r = &self.records[i * s..(i + 1) * s];
            let k = Self::key(&self.cell(&r[..self.n]));
            self.index.insert((k, r[s - 1] as u16), i);
        }
    }

    /// Every record: (x (m), q (rad), branch).
    pub fn iter(&self) -> impl Iterator<Item = (&[f64], &[f64], u16)> + '_ {
        let (n, s) = (self.n, self.stride());
        self.records
            .chunks_exact(s)
            .map(move |r| (&r[..n], &r[n..s - 1], r[s - 1] as u16))
    }

    /// Record `i` (< [`len`](Self::len)) as (x (m), q (rad), branch).
    pub fn record(&self, i: usize) -> (&[f64], &[f64], u16) {
        let (n, s) = (self.n, self.stride());
        let r = &self.records[i * s..(i + 1) * s];
        (&r[..n], &r[n..s - 1], r[s - 1] as u16)
    }

    /// Records that command `q` (rad) of `branch` was observed at `x` (m);
    /// it replaces the cell's earlier sample of that branch. Non-finite
    /// input and wrong dimensions are ignored; a record beyond `capacity`
    /// is not kept.
    pub fn insert(&mut self, x: &[f64], q: &[f64], branch: u16) {
        if x.len() != self.n || q.len() != self.m || x.iter().chain(q).any(|v| !v.is_finite()) {
            return;
        }
        self.reindex();
        let k = (Self::key(&self.cell(x)), branch);
        let (n, s) = (self.n, self.stride());
        match self.index.get(&k) {
            Some(&i) => {
                let r = &mut self.records[i * s..(i + 1) * s];
                r[..n].copy_from_slice(x);
                r[n..s - 1].copy_from_slice(q);
            }
            None if self.len() < self.capacity => {
                self.index.insert(k, self.len());
                self.records.extend_from_slice(x);
                self.records.extend_from_slice(q);
                self.records.push(branch as f64);
            }
            None => {}
        }
    }

    /// The sample of `branch` observed nearest to `target` (m) within
    /// two cells of it: (x_a, q_a, distance). None when there is none.
    pub fn nearest(&self, target: &[f64], branch: u16) -> Option<(&[f64], &[f64], f64)> {
        if target.len() != self.n {
            return None;
        }
        let c0 = self.cell(target);
        let s = self.stride();
        if self.index.len() != self.len() {
            // Loaded and not indexed yet: the same answer by a scan.
            let within = |r: &[f64]| {
                let c = self.cell(&r[..self.n]);
                r[s - 1] as u16 == branch && (0..self.n).all(|i| (c[i] - c0[i]).abs() <= RINGS)
            };
            return self
                .records
                .chunks_exact(s)
                .filter(|r| within(r))
                .map(|r| (r, dist(&r[..self.n], target)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(r, d)| (&r[..self.n], &r[self.n..s - 1], d));
        }
        let side = (2 * RINGS + 1) as usize;
        let mut best: Option<(usize, f64)> = None;
        for o in 0..side.pow(self.n as u32) {
            let mut c = c0;
            let mut rest = o;
            for ci in c.iter_mut().take(self.n) {
                *ci += (rest % side) as i64 - RINGS;
                rest /= side;
            }
            if let Some(&i) = self.index.get(&(Self::key(&c), branch)) {
                let d = dist(&self.records[i * s..i * s + self.n], target);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            }
        }
        best.map(|(i, d)| {
            let r = &self.records[i * s..(i + 1) * s];
            (&r[..self.n], &r[self.n..s - 1], d)
        })
    }
}

/// The anchored answer: `out` holds g_b(x*) and `g_xa` holds g_b(x_a),
/// both unclamped (rad); `out` becomes q_a + g_b(x*) − g_b(x_a). The
/// caller clamps it to the joint limits.
pub fn shift(out: &mut [f64], q_a: &[f64], g_xa: &[f64]) {
    for ((o, t), a) in out.iter_mut().zip(g_xa).zip(q_a) {
        *o += a - t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a map whose slope is exact and whose offset is wrong by c, the
    /// anchored answer has no error: q* = q_a + (x* − x_a) for f(q) = q.
    #[test]
    fn shift_removes_an_offset_error_of_the_map() {
        let g = |x: f64| vec![x + 0.3]; // the true inverse is q = x
        let (xa, qa) = (0.5, 0.5); // observed: q_a = 0.5 reached x_a = 0.5
        let mut out = g(0.62);
        shift(&mut out, &[qa], &g(xa));
        assert!((out[0] - 0.62).abs() < 1e-12, "{out:?}");
    }

    #[test]
    fn keeps_the_latest_sample_per_cell_and_branch() {
        let mut a = Anchors::new(2, 2, 0.1, 10);
        a.insert(&[0.01, 0.01], &[1.0, 0.0], 0);
        a.insert(&[0.02, 0.02], &[2.0, 0.0], 0);
        a.insert(&[0.03, 0.03], &[3.0, 0.0], 1);
        assert_eq!(a.len(), 2);
        let (x, q, _) = a.nearest(&[0.0, 0.0], 0).unwrap();
        assert_eq!((x, q), (&[0.02, 0.02][..], &[2.0, 0.0][..]));
        let (_, q, _) = a.nearest(&[0.0, 0.0], 1).unwrap();
        assert_eq!(q, &[3.0, 0.0][..]);
        assert!(a.nearest(&[0.0, 0.0], 2).is_none());
        a.insert(&[f64::NAN, 0.0], &[0.0, 0.0], 0);
        a.insert(&[0.5], &[0.0, 0.0], 0);
        assert_eq!(a.len(), 2);
    }

    #[test]
    fn nearest_searches_two_cells_around_and_capacity_bounds() {
        let mut a = Anchors::new(2, 1, 0.1, 3);
        a.insert(&[0.25, 0.0], &[1.0], 0); // two cells away
        a.insert(&[-0.35, 0.0], &[2.0], 0); // four cells away
        a.insert(&[0.15, 0.0], &[3.0], 0); // one cell away, nearest
        a.insert(&[0.05, 0.05], &[4.0], 0); // beyond capacity
        assert_eq!(a.len(), 3);
        let (_, q, d) = a.nearest(&[0.0, 0.0], 0).unwrap();
        assert_eq!(q, &[3.0][..]);
        assert!((d - 0.15).abs() < 1e-12);
        assert!(
            a.nearest(&[-0.9, 0.0], 0).is_none(),
            "nothing within two cells"
        );
    }

    #[test]
    fn index_is_rebuilt_after_loading() {
        let mut a = Anchors::new(3, 1, 0.1, 10);
        a.insert(&[0.01, 0.01, -0.3], &[0.5], 3);
        let cfg = bincode::config::standard();
        let bytes = bincode::serde::encode_to_vec(&a, cfg).unwrap();
        let (mut back, _): (Anchors, usize) =
            bincode::serde::decode_from_slice(&bytes, cfg).unwrap();
        assert_eq!(back.nearest(&[0.0, 0.0, -0.3], 3).unwrap().1, &[0.5][..]);
        back.insert(&[0.02, 0.02, -0.3], &[0.7], 3);
        assert_eq!(back.len(), 1, "the same cell after loading");
        assert_eq!(back.nearest(&[0.0, 0.0, -0.3], 3).unwrap().1, &[0.7][..]);
    }
}
