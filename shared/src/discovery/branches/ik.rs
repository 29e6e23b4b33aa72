//! IK over the branches: which branch answers a target, anchored on what
//! the arm observed and checked against it.

use super::BranchingGb;
use crate::discovery::anchors::Anchors;
use crate::goal_babbling::llm::{LlmError, Scratch};
use crate::support::stats::distance as dist;

/// The IK branch choice of a [`BranchingGb`], detached from it: the goals
/// (m) and every branch's latest validation error on them (m).
#[derive(Debug, Clone, PartialEq)]
pub struct BranchChooser {
    goals: Vec<Vec<f64>>,
    err: Vec<Vec<f64>>,
}

impl BranchChooser {
    /// As [`BranchingGb::branch_for`] with these `anchors` (None: every
    /// branch is scored by its error nearby alone, as for the maps without
    /// anchors); allocates nothing.
    pub fn branch_for(&self, x: &[f64], anchors: Option<&Anchors>) -> usize {
        pick_branch(
            &self.goals,
            self.err.len(),
            |k, i| self.err[k][i],
            |k| anchors.and_then(|a| a.nearest(x, k as u16)).map(|r| r.2),
            x,
        )
    }
}

/// The branch whose answer for `x` (m) is expected closest: the smallest
/// score e_k + d_k, both in metres. e_k is branch k's inverse-distance
/// weighted validation error over the 3 goals nearest to `x` (`err(k, i)`
/// is its error on goal i); d_k is how far its answer is extrapolated from
/// where it is known: the distance from `x` to k's anchor
/// ([`crate::discovery::anchors`]; `anchor(k)`) or to the nearest goal, whichever is
/// nearer (the goal without an anchor). An anchored answer is exact at the
/// anchor and the map is trained on the goals; either way the error grows
/// with the distance, so between the goals a branch that observed the arm
/// near `x` is preferred over one whose error nearby is as low but that
/// never went there, and at a goal the errors alone decide.
pub(super) fn pick_branch(
    goals: &[Vec<f64>],
    branches: usize,
    err: impl Fn(usize, usize) -> f64,
    anchor: impl Fn(usize) -> Option<f64>,
    x: &[f64],
) -> usize {
    if branches <= 1 {
        return 0;
    }
    const K: usize = 3;
    let mut near: [(f64, usize); K] = [(f64::INFINITY, 0); K];
    for (i, gx) in goals.iter().enumerate() {
        let d = dist(gx, x);
        if d < near[K - 1].0 {
            near[K - 1] = (d, i);
            near.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }
    let d_goal = if near[0].0.is_finite() {
        near[0].0
    } else {
        0.0
    };
    let e = |k: usize| {
        let (mut s, mut w) = (0.0, 0.0);
        for &(d, i) in near.iter().filter(|n| n.0.is_finite()) {
            let wi = 1.0 / (d + 1e-6);
            s += wi * err(k, i);
            w += wi;
        }
        if w > 0.0 {
            s / w
        } else {
            f64::INFINITY
        }
    };
    // The branch with the smallest error nearby is scored first; a branch
    // whose error alone is no better than the best score cannot win, so
    // its anchor is not looked up.
    let first = (0..branches)
        .map(|k| (k, e(k)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(k, _)| k);
    let reach = |k: usize| anchor(k).map_or(d_goal, |d| d.min(d_goal));
    let mut best = (first, e(first) + reach(first));
    for k in (0..branches).filter(|&k| k != first) {
        let ek = e(k);
        if ek > best.1 || (ek == best.1 && k > best.0) {
            continue;
        }
        let score = ek + reach(k);
        if score < best.1 || (score == best.1 && k < best.0) {
            best = (k, score);
        }
    }
    best.0
}

impl BranchingGb {
    /// The branch that answers IK for `x` (m): the smallest recorded error
    /// over the goals nearest to x, weighted by inverse distance, plus the
    /// distance from x to the branch's anchor or to the nearest goal,
    /// whichever is nearer.
    pub fn branch_for(&self, x: &[f64]) -> usize {
        pick_branch(
            &self.goals,
            self.branches.len(),
            |k, i| self.branches[k].err[i],
            |k| self.anchors.nearest(x, k as u16).map(|r| r.2),
            x,
        )
    }

    /// What [`branch_for`](Self::branch_for) needs, detached from the
    /// learner (for a query thread).
    pub fn chooser(&self) -> BranchChooser {
        BranchChooser {
            goals: self.goals.clone(),
            err: self.branches.iter().map(|b| b.err.clone()).collect(),
        }
    }

    /// Whether `c` (from [`chooser`](Self::chooser)) still chooses as this
    /// learner does: the same goals and the same errors, bit for bit.
    /// Allocates nothing, so that a snapshot shares an unchanged chooser
    /// instead of copying it.
    pub fn chooser_unchanged(&self, c: &BranchChooser) -> bool {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(u, v)| u.to_bits() == v.to_bits())
        };
        c.goals.len() == self.goals.len()
            && c.err.len() == self.branches.len()
            && c.goals.iter().zip(&self.goals).all(|(a, b)| same(a, b))
            && c.err
                .iter()
                .zip(&self.branches)
                .all(|(e, b)| same(e, &b.err))
    }

    /// The IK answer for `x` (rad, clamped): branch b from
    /// [`branch_for`](Self::branch_for), anchored on the sample of b
    /// observed nearest to x ([`anchored_into`](Self::anchored_into)).
    pub fn estimate_into(
        &self,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        self.anchored_into(self.branch_for(x), x, out, s)
    }

    /// The index [`answer_into`](Self::answer_into) checks answers with,
    /// for the anchors as they are now (allocates).
    pub fn forward_check(&self) -> crate::discovery::forward_check::ForwardCheck {
        crate::discovery::forward_check::ForwardCheck::new(&self.anchors)
    }

    /// The default IK answer for `x` (rad, within the limits): the anchored
    /// map answer of [`estimate_into`](Self::estimate_into), checked
    /// against the observed samples ([`crate::discovery::forward_check`]; `fc` from
    /// [`forward_check`](Self::forward_check) since the last sample): the
    /// posture of the sample observed nearest to x when the map's answer
    /// is predicted to land farther away.
    pub fn answer_into(
        &self,
        fc: &crate::discovery::forward_check::ForwardCheck,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<crate::discovery::forward_check::Checked, LlmError> {
        self.estimate_into(x, out, s)?;
        Ok(fc.check(&self.anchors, x, out))
    }

    /// Branch `b`'s answer for `x` (rad, clamped), anchored
    /// ([`crate::discovery::anchors`]): q_a + g_b(x) − g_b(x_a) with b's sample
    /// (x_a, q_a) observed nearest to x, within two anchor cells; g_b(x)
    /// when b has none there.
    pub fn anchored_into(
        &self,
        b: usize,
        x: &[f64],
        out: &mut [f64],
        s: &mut Scratch,
    ) -> Result<(), LlmError> {
        let mut stack = [0.0; 32];
        let mut heap = Vec::new();
        let g_xa = if out.len() <= stack.len() {
            &mut stack[..out.len()]
        } else {
            heap.resize(out.len(), 0.0);
            &mut heap[..]
        };
        let llm = self.branches[b].gb.llm();
        crate::discovery::anchors::anchored_into(
            llm,
            Some(&self.anchors),
            b as u16,
            x,
            out,
            g_xa,
            s,
        )?;
        crate::goal_babbling::learner::clamp_to_limits(out, &self.limits);
        Ok(())
    }

    /// The anchors (observed samples per cell and branch).
    pub fn anchors(&self) -> &Anchors {
        &self.anchors
    }

    pub fn estimate(&self, x: &[f64]) -> Result<Vec<f64>, LlmError> {
        let mut out = vec![0.0; self.limits.len()];
        self.estimate_into(x, &mut out, &mut Scratch::default())?;
        Ok(out)
    }
}
