//! What the arm has observed, kept per task-space cell: for every cell of
//! side `cell_m` (metres) that an executed command reached, the commanded
//! posture (radians) and the observed position (metres) of the sample
//! farthest from the joint limits. A branching learner takes a new home
//! posture from here ([`crate::discovery::branches`]): a posture the arm has *observed*
//! reaching a place, not one computed from a kinematic model.
//!
//! Memory is bounded by `capacity` cells, reserved up front, so inserting
//! does not allocate in steady state.

use crate::discovery::cells::CellStore;
use crate::support::stats::distance as dist;
use serde::{Deserialize, Serialize};

/// The store: one record per cell, its extra value the limit margin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PostureMemory {
    store: CellStore<false>,
}

/// How far `q` is from its joint limits: the smallest distance to a limit
/// as a fraction of that joint's range, 0 (at a limit) … 0.5 (mid-range).
pub fn limit_margin(q: &[f64], limits: &[[f64; 2]]) -> f64 {
    q.iter()
        .zip(limits)
        .map(|(v, [lo, hi])| {
            let r = hi - lo;
            if r > 0.0 {
                ((v - lo).min(hi - v) / r).max(0.0)
            } else {
                0.0
            }
        })
        .fold(0.5, f64::min)
}

impl PostureMemory {
    /// A memory of task dimension `n` (≤ 4), `m` joints, cells of `cell_m`
    /// metres, at most `capacity` cells.
    pub fn new(n: usize, m: usize, cell_m: f64, capacity: usize) -> Self {
        PostureMemory {
            store: CellStore::new(n, m, cell_m, capacity),
        }
    }

    /// Cells held.
    pub fn len(&self) -> usize {
        self.store.len()
    }
    pub fn is_empty(&self) -> bool {
        self.store.is_empty()
    }

    /// Records that command `q` (rad) was observed at `x` (m), keeping per
    /// cell the posture with the largest limit margin. Non-finite input is
    /// ignored; a new cell beyond `capacity` is not kept.
    pub fn insert(&mut self, x: &[f64], q: &[f64], limits: &[[f64; 2]]) {
        let margin = limit_margin(q, limits);
        self.store.put(x, q, margin, |old| margin > old);
    }

    /// A posture observed near `target` (m): among the cells within one
    /// cell of the nearest observed position, the one with the largest
    /// limit margin. Returns (x, q, distance of x to `target`).
    pub fn toward(&self, target: &[f64]) -> Option<(Vec<f64>, Vec<f64>, f64)> {
        let nearest = self
            .store
            .iter()
            .map(|(x, _, _)| dist(x, target))
            .fold(f64::INFINITY, f64::min);
        if !nearest.is_finite() {
            return None;
        }
        let (x, q, _) = self
            .store
            .iter()
            .filter(|(x, _, _)| dist(x, target) <= nearest + self.store.cell_m())
            .max_by(|a, b| a.2.total_cmp(&b.2))?;
        Some((x.to_vec(), q.to_vec(), dist(x, target)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: [[f64; 2]; 2] = [[-1.0, 1.0], [-1.0, 1.0]];

    #[test]
    fn margin_is_distance_to_the_nearest_limit_over_the_range() {
        assert_eq!(limit_margin(&[0.0, 0.0], &LIM), 0.5);
        assert_eq!(limit_margin(&[0.5, 0.0], &LIM), 0.25);
        assert_eq!(limit_margin(&[1.0, 0.0], &LIM), 0.0);
    }

    #[test]
    fn keeps_the_posture_farthest_from_the_limits_per_cell() {
        let mut pm = PostureMemory::new(2, 2, 0.1, 10);
        pm.insert(&[0.01, 0.01], &[0.9, 0.0], &LIM);
        pm.insert(&[0.02, 0.02], &[0.1, 0.0], &LIM);
        pm.insert(&[0.03, 0.03], &[0.95, 0.0], &LIM);
        assert_eq!(pm.len(), 1);
        let (x, q, _) = pm.toward(&[0.0, 0.0]).unwrap();
        assert_eq!((x, q), (vec![0.02, 0.02], vec![0.1, 0.0]));
        // Non-finite samples and wrong dimensions are ignored.
        pm.insert(&[f64::NAN, 0.0], &[0.0, 0.0], &LIM);
        pm.insert(&[0.5], &[0.0, 0.0], &LIM);
        assert_eq!(pm.len(), 1);
    }

    #[test]
    fn toward_prefers_margin_among_the_nearest_cells_and_capacity_bounds() {
        let mut pm = PostureMemory::new(2, 2, 0.1, 3);
        pm.insert(&[0.95, 0.0], &[0.99, 0.0], &LIM); // nearest, at a limit
        pm.insert(&[0.85, 0.0], &[0.2, 0.0], &LIM); // one cell back, mid-range
        pm.insert(&[0.0, 0.0], &[0.0, 0.0], &LIM); // far
        pm.insert(&[-0.5, 0.0], &[0.0, 0.0], &LIM); // beyond capacity
        assert_eq!(pm.len(), 3);
        let (x, _, d) = pm.toward(&[1.0, 0.0]).unwrap();
        assert_eq!(x, vec![0.85, 0.0]);
        assert!((d - 0.15).abs() < 1e-12);
        assert!(PostureMemory::new(2, 2, 0.1, 3)
            .toward(&[0.0, 0.0])
            .is_none());
    }

    #[test]
    fn index_is_rebuilt_after_loading() {
        let mut pm = PostureMemory::new(2, 2, 0.1, 10);
        pm.insert(&[0.01, 0.01], &[0.5, 0.0], &LIM);
        let cfg = bincode::config::standard();
        let bytes = bincode::serde::encode_to_vec(&pm, cfg).unwrap();
        let (mut back, _): (PostureMemory, usize) =
            bincode::serde::decode_from_slice(&bytes, cfg).unwrap();
        back.insert(&[0.02, 0.02], &[0.0, 0.0], &LIM);
        assert_eq!(back.len(), 1, "the same cell after loading");
    }
}
