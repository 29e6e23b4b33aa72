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

use crate::discovery::cells::CellStore;
use crate::goal_babbling::llm::{Llm, LlmError, Scratch};
use crate::support::stats::distance as dist;
use serde::{Deserialize, Serialize};

/// The store: one record per cell and branch, its extra value the branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Anchors {
    store: CellStore<true>,
}

/// Cells searched on each side of the target's cell.
const RINGS: i64 = 2;

impl Anchors {
    /// A store for task dimension `n` (1 to 4), `m` joints, cells of
    /// `cell_m` metres, at most `capacity` records.
    pub fn new(n: usize, m: usize, cell_m: f64, capacity: usize) -> Self {
        Anchors {
            store: CellStore::new(n, m, cell_m, capacity),
        }
    }

    /// Records held.
    pub fn len(&self) -> usize {
        self.store.len()
    }
    pub fn is_empty(&self) -> bool {
        self.store.is_empty()
    }

    /// Every record: (x (m), q (rad), branch).
    pub fn iter(&self) -> impl Iterator<Item = (&[f64], &[f64], u16)> + '_ {
        self.store.iter().map(|(x, q, b)| (x, q, b as u16))
    }

    /// Record `i` (< [`len`](Self::len)) as (x (m), q (rad), branch).
    pub fn record(&self, i: usize) -> (&[f64], &[f64], u16) {
        let (x, q, b) = self.store.record(i);
        (x, q, b as u16)
    }

    /// Records that command `q` (rad) of `branch` was observed at `x` (m);
    /// it replaces the cell's earlier sample of that branch. Non-finite
    /// input and wrong dimensions are ignored; a record beyond `capacity`
    /// is not kept.
    pub fn insert(&mut self, x: &[f64], q: &[f64], branch: u16) {
        self.store.put(x, q, f64::from(branch), |_| true);
    }

    /// The sample of `branch` observed nearest to `target` (m) within
    /// two cells of it: (x_a, q_a, distance). None when there is none.
    pub fn nearest(&self, target: &[f64], branch: u16) -> Option<(&[f64], &[f64], f64)> {
        let n = self.store.n();
        if target.len() != n {
            return None;
        }
        let c0 = self.store.cell(target);
        let best = if self.store.indexed() {
            let side = (2 * RINGS + 1) as usize;
            let mut best: Option<(usize, f64)> = None;
            for o in 0..side.pow(n as u32) {
                let mut c = c0;
                let mut rest = o;
                for ci in c.iter_mut().take(n) {
                    *ci += (rest % side) as i64 - RINGS;
                    rest /= side;
                }
                if let Some(i) = self.store.at(&c, f64::from(branch)) {
                    let d = dist(self.store.record(i).0, target);
                    if best.is_none_or(|(_, bd)| d < bd) {
                        best = Some((i, d));
                    }
                }
            }
            best
        } else {
            // Loaded and not indexed yet: the same answer by a scan.
            (0..self.len())
                .filter(|&i| {
                    let (x, _, b) = self.record(i);
                    let c = self.store.cell(x);
                    b == branch && (0..n).all(|k| (c[k] - c0[k]).abs() <= RINGS)
                })
                .map(|i| (i, dist(self.record(i).0, target)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        best.map(|(i, d)| {
            let (x, q, _) = self.record(i);
            (x, q, d)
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

/// Branch `branch`'s answer for `x` (m) from its map `llm`, anchored on
/// its sample (x_a, q_a) observed nearest to x within two cells:
/// q_a + g(x) − g(x_a) into `out` (rad, unclamped; the caller clamps);
/// g(x) when there is no such sample or no `anchors`. `g_xa`: scratch of
/// `out`'s length. Allocates nothing.
pub fn anchored_into(
    llm: &Llm,
    anchors: Option<&Anchors>,
    branch: u16,
    x: &[f64],
    out: &mut [f64],
    g_xa: &mut [f64],
    s: &mut Scratch,
) -> Result<(), LlmError> {
    llm.predict_into(x, out, s)?;
    if let Some((xa, qa, _)) = anchors.and_then(|a| a.nearest(x, branch)) {
        llm.predict_into(xa, g_xa, s)?;
        shift(out, qa, g_xa);
    }
    Ok(())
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
