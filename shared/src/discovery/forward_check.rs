//! A forward check of an IK answer against what the arm has observed.
//!
//! The inverse estimates g_b answer IK between the goals by interpolation.
//! Near a discontinuity of the inverse (above a UR's base joint 1 turns by
//! up to 180° across a few centimetres) that interpolation can land far from
//! the target while the goals nearby are learned well, so the error nearby
//! does not warn of it. The arm's observed samples (x_s, q_s), the
//! [`Anchors`], tell where a posture lands without a kinematic model: the
//! K samples nearest to q̂ in joint space give a local linear forward model,
//! fitted by weighted least squares,
//!
//! ```text
//! x_s ≈ b + A (q_s − q̂),   w_s = max(0, 1 − (‖q_s − q̂‖ / h)²) + 10⁻³
//! ```
//!
//! (h: the distance of the K-th nearest), whose intercept b = f̂(q̂) is the
//! forward estimate, and whose weighted RMS residual ρ on those samples
//! says how far to trust it. The check compares the answer's predicted
//! error ‖f̂(q̂) − x*‖ with the distance d_a from x* to the sample observed
//! nearest to it: commanding that observed posture q_a lands exactly d_a
//! away. The answer is q_a when d_a + ρ < ‖f̂(q̂) − x*‖ (the map's answer is
//! predicted to land farther away by more than the fit's own error), q̂
//! otherwise.
//!
//! Units: metres (x), radians (q; metres for prismatic joints, so the joint
//! space metric mixes them as the joint vector does). A check allocates
//! nothing; building its index ([`ForwardCheck::new`]) does.

use crate::discovery::anchors::Anchors;
use crate::discovery::knn::KdTree;
use crate::support::stats::distance as dist;

/// Most joints and task dimensions the check handles (larger arms are
/// answered unchecked).
const MAX_JOINTS: usize = 16;
const MAX_DIM: usize = 4;
const MAX_K: usize = 2 * (MAX_JOINTS + 1);

/// Samples in the local fit: twice the unknowns per task coordinate
/// (m slopes and the intercept), at least 24.
fn neighbours(m: usize) -> usize {
    (2 * (m + 1)).clamp(24, MAX_K)
}

/// Which answer the check kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Checked {
    /// The map's answer: predicted nearer to the target than any observed
    /// sample (or nothing to check against).
    Map,
    /// The posture of the sample observed nearest to the target, of
    /// `branch`, `distance_m` from it; the map's answer was predicted to
    /// land `predicted_m` from it.
    Observed {
        branch: u16,
        distance_m: f64,
        predicted_m: f64,
    },
}

/// The anchors' joint vectors in a k-d tree ([`KdTree`]), and the anchors
/// sorted along the task coordinate that spreads most, so that the search
/// for the anchor nearest to a target scans outward from it and stops once
/// that coordinate alone is farther than the nearest found (with a packed
/// copy of the positions, read in order). Built for one state of the
/// anchors: build it again after inserting (a search on a stale index still
/// answers, ranking the records as they were indexed).
#[derive(Debug, Clone, Default)]
pub struct ForwardCheck {
    by_q: KdTree,
    by_x: Vec<(f64, u32)>,
    jx: usize,
    /// The positions x (m) in `by_x`'s order, `n` each.
    x_packed: Vec<f64>,
}

/// The coordinate j < `dim` whose values `of(record, j)` spread most.
fn widest(anchors: &Anchors, dim: usize, of: impl Fn(usize, usize) -> f64) -> usize {
    let spread = |j: usize| {
        let (lo, hi) = (0..anchors.len())
            .map(|i| of(i, j))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(v), h.max(v))
            });
        hi - lo
    };
    (0..dim)
        .max_by(|&a, &b| spread(a).total_cmp(&spread(b)))
        .unwrap_or(0)
}

fn sorted(anchors: &Anchors, key: impl Fn(usize) -> f64) -> Vec<(f64, u32)> {
    let mut v: Vec<(f64, u32)> = (0..anchors.len()).map(|i| (key(i), i as u32)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

/// Visits the entries of `index` outward from `v` while `f(position in
/// index)` returns the current squared pruning bound and the key's squared
/// gap is below it.
fn outward(index: &[(f64, u32)], v: f64, mut f: impl FnMut(usize) -> f64) {
    let p = index.partition_point(|e| e.0 < v);
    let (mut lo, mut hi) = (p, p);
    let mut bound = f64::INFINITY;
    loop {
        let gl = (lo > 0).then(|| (v - index[lo - 1].0).powi(2));
        let gh = (hi < index.len()).then(|| (index[hi].0 - v).powi(2));
        let take_low = match (gl, gh) {
            (Some(a), Some(b)) => a <= b,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (None, None) => return,
        };
        let gap = if take_low { gl } else { gh }.unwrap_or(f64::INFINITY);
        if gap >= bound {
            return;
        }
        let pos = if take_low {
            lo -= 1;
            lo
        } else {
            hi += 1;
            hi - 1
        };
        bound = f(pos);
    }
}

impl ForwardCheck {
    /// Indexes `anchors` (allocates; O(N log N)).
    pub fn new(anchors: &Anchors) -> Self {
        if anchors.is_empty() {
            return ForwardCheck::default();
        }
        let (x0, q0, _) = anchors.record(0);
        let (n, m) = (x0.len(), q0.len());
        let jx = widest(anchors, n, |i, j| anchors.record(i).0[j]);
        let by_q = KdTree::new(m, anchors.len(), |i| anchors.record(i).1);
        let by_x = sorted(anchors, |i| anchors.record(i).0[jx]);
        let x_packed = by_x
            .iter()
            .flat_map(|&(_, i)| anchors.record(i as usize).0)
            .copied()
            .collect();
        ForwardCheck {
            by_q,
            by_x,
            jx,
            x_packed,
        }
    }

    /// The forward estimate f̂(q) (m) into `x` from the anchors nearest to
    /// `q` in joint space (module docs), and the fit's weighted RMS
    /// residual on them (m). None, `x` untouched, when there are too few
    /// anchors or the local fit is singular.
    pub fn local_forward(&self, anchors: &Anchors, q: &[f64], x: &mut [f64]) -> Option<f64> {
        let (m, n) = (q.len(), x.len());
        let k = neighbours(m);
        if m > MAX_JOINTS
            || n > MAX_DIM
            || self.by_q.len() < k
            || self.by_q.len() != anchors.len()
            || anchors.record(0).1.len() != m
        {
            return None;
        }
        // The k nearest in joint space (squared distances), sorted.
        let mut near = [(f64::INFINITY, 0usize); MAX_K];
        let near = &mut near[..k];
        self.by_q.nearest(q, near);
        if !near[k - 1].0.is_finite() {
            return None;
        }
        fit(anchors, near, q, x)
    }

    /// Checks the map's answer `q` (rad) for target `x` (m) and replaces
    /// it by the posture of the anchor observed nearest to `x` when that
    /// anchor is nearer to `x` than the answer is predicted to land
    /// (module docs).
    pub fn check(&self, anchors: &Anchors, x: &[f64], q: &mut [f64]) -> Checked {
        let n = x.len();
        if n > MAX_DIM || anchors.is_empty() || anchors.record(0).0.len() != n {
            return Checked::Map;
        }
        let mut xh = [0.0f64; MAX_DIM];
        let Some(residual) = self.local_forward(anchors, q, &mut xh[..n]) else {
            return Checked::Map;
        };
        let predicted = dist(&xh[..n], x);
        let mut nearest = (f64::INFINITY, 0usize);
        outward(&self.by_x, x[self.jx], |pos| {
            let xs = &self.x_packed[pos * n..(pos + 1) * n];
            let d2: f64 = xs.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
            if d2 < nearest.0 {
                nearest = (d2, self.by_x[pos].1 as usize);
            }
            nearest.0
        });
        let d = nearest.0.sqrt();
        if d + residual < predicted {
            let (_, qa, branch) = anchors.record(nearest.1);
            q.copy_from_slice(qa);
            Checked::Observed {
                branch,
                distance_m: d,
                predicted_m: predicted,
            }
        } else {
            Checked::Map
        }
    }
}

/// The weighted least-squares fit of the module docs over `near`
/// ((squared joint distance, anchor), ascending): its intercept into `x`
/// and its weighted RMS residual (m).
fn fit(anchors: &Anchors, near: &[(f64, usize)], q: &[f64], x: &mut [f64]) -> Option<f64> {
    let (m, n) = (q.len(), x.len());
    let h2 = near[near.len() - 1].0.max(1e-18);
    // Normal equations (ΦᵀWΦ + ridge) β = ΦᵀW X, Φ rows (1, q_s − q).
    let p = m + 1;
    let mut a = [[0.0f64; MAX_JOINTS + 1]; MAX_JOINTS + 1];
    let mut r = [[0.0f64; MAX_DIM]; MAX_JOINTS + 1];
    let mut phi = [0.0f64; MAX_JOINTS + 1];
    for &(d2, i) in near {
        let (xs, qs, _) = anchors.record(i);
        let w = (1.0 - d2 / h2).max(0.0) + 1e-3;
        phi[0] = 1.0;
        for j in 0..m {
            phi[j + 1] = qs[j] - q[j];
        }
        for u in 0..p {
            for v in 0..p {
                a[u][v] += w * phi[u] * phi[v];
            }
            for c in 0..n {
                r[u][c] += w * phi[u] * xs[c];
            }
        }
    }
    for (u, row) in a.iter_mut().enumerate().take(p).skip(1) {
        row[u] += 1e-6;
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..p {
        let piv = (col..p)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        r.swap(col, piv);
        for row in col + 1..p {
            let f = a[row][col] / a[col][col];
            if f == 0.0 {
                continue;
            }
            for v in col..p {
                a[row][v] -= f * a[col][v];
            }
            for c in 0..n {
                r[row][c] -= f * r[col][c];
            }
        }
    }
    let mut beta = [[0.0f64; MAX_DIM]; MAX_JOINTS + 1];
    for u in (0..p).rev() {
        for c in 0..n {
            let mut s = r[u][c];
            for v in u + 1..p {
                s -= a[u][v] * beta[v][c];
            }
            beta[u][c] = s / a[u][u];
        }
    }
    if beta[0][..n].iter().any(|v| !v.is_finite()) {
        return None;
    }
    let (mut sr, mut sw) = (0.0, 0.0);
    for &(d2, i) in near {
        let (xs, qs, _) = anchors.record(i);
        let w = (1.0 - d2 / h2).max(0.0) + 1e-3;
        for c in 0..n {
            let mut pred = beta[0][c];
            for j in 0..m {
                pred += beta[j + 1][c] * (qs[j] - q[j]);
            }
            sr += w * (xs[c] - pred).powi(2);
        }
        sw += w;
    }
    x.copy_from_slice(&beta[0][..n]);
    Some((sr / sw).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar two-link arm (links 0.5 m, 0.4 m): the samples' truth.
    fn fk(q: &[f64]) -> [f64; 2] {
        [
            0.5 * q[0].cos() + 0.4 * (q[0] + q[1]).cos(),
            0.5 * q[0].sin() + 0.4 * (q[0] + q[1]).sin(),
        ]
    }

    fn observed_grid() -> Anchors {
        let mut a = Anchors::new(2, 2, 0.01, 10_000);
        for i in 0..40 {
            for j in 0..40 {
                let q = [-1.0 + 0.05 * i as f64, 0.2 + 0.05 * j as f64];
                a.insert(&fk(&q), &q, 0);
            }
        }
        a
    }

    #[test]
    fn the_local_fit_predicts_where_an_unobserved_posture_lands() {
        let a = observed_grid();
        // Between grid postures: the local linear model over the 24 nearest
        // (±0.1 rad) is within 3 mm of the true FK (its curvature error).
        let q = [0.013, 1.027];
        let mut x = [0.0; 2];
        let residual = ForwardCheck::new(&a).local_forward(&a, &q, &mut x).unwrap();
        assert!(residual < 3e-3, "{residual}");
        let t = fk(&q);
        assert!(dist(&x, &t) < 3e-3, "{x:?} vs {t:?}");
    }

    #[test]
    fn a_bad_answer_is_replaced_by_the_nearest_observed_posture_and_a_good_one_kept() {
        let a = observed_grid();
        // Halfway between grid postures: the nearest observed sample lands
        // over a centimetre away.
        let target_q = [0.325, 1.225];
        let target = fk(&target_q);
        let d_a = a
            .iter()
            .map(|(x, _, _)| dist(x, &target))
            .fold(f64::INFINITY, f64::min);
        assert!(d_a > 0.01, "{d_a}");
        // A good answer (1 mrad off) is kept.
        let mut q = [0.326, 1.225];
        let fc = ForwardCheck::new(&a);
        assert_eq!(fc.check(&a, &target, &mut q), Checked::Map);
        assert_eq!(q, [0.326, 1.225]);
        // An answer landing 0.3 m away is replaced by an observed posture
        // that lands within a grid step of the target.
        let mut q = [0.825, 1.225];
        assert!(dist(&fk(&q), &target) > 0.2);
        assert!(matches!(
            fc.check(&a, &target, &mut q),
            Checked::Observed { branch: 0, distance_m, predicted_m } if distance_m == d_a && predicted_m > 0.2
        ));
        assert!((dist(&fk(&q), &target) - d_a).abs() < 1e-12, "{q:?}");
    }

    proptest::proptest! {
        /// The indexed search finds what scanning every anchor finds.
        #[test]
        fn the_index_finds_the_brute_force_neighbours(
            pts in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -2.0f64..2.0, -2.0f64..2.0), 30..200),
            q in (-2.0f64..2.0, -2.0f64..2.0),
            x in (-1.0f64..1.0, -1.0f64..1.0),
        ) {
            let mut a = Anchors::new(2, 2, 1e-4, 1000);
            for (x0, x1, q0, q1) in &pts {
                a.insert(&[*x0, *x1], &[*q0, *q1], 0);
            }
            let fc = ForwardCheck::new(&a);
            let q = [q.0, q.1];
            let x = [x.0, x.1];
            // Brute force: the same fit over the k nearest, and the nearest in x.
            let k = neighbours(2);
            let mut all: Vec<(f64, usize)> = (0..a.len())
                .map(|i| (a.record(i).1.iter().zip(&q).map(|(u, v)| (u - v).powi(2)).sum(), i))
                .collect();
            all.sort_by(|u, v| u.0.total_cmp(&v.0));
            let mut want = [0.0; 2];
            let want_r = if a.len() >= k { fit(&a, &all[..k], &q, &mut want) } else { None };
            let mut got = [0.0; 2];
            let got_r = fc.local_forward(&a, &q, &mut got);
            proptest::prop_assert_eq!(got_r.is_some(), want_r.is_some());
            if let (Some(g), Some(w)) = (got_r, want_r) {
                proptest::prop_assert!((g - w).abs() < 1e-9);
                proptest::prop_assert!(dist(&got, &want) < 1e-9, "{:?} {:?}", got, want);
            }
            let nearest = (0..a.len())
                .map(|i| dist(a.record(i).0, &x))
                .fold(f64::INFINITY, f64::min);
            let mut qq = q;
            if fc.check(&a, &x, &mut qq) != Checked::Map {
                let i = (0..a.len()).find(|&i| a.record(i).1 == qq).unwrap();
                proptest::prop_assert!((dist(a.record(i).0, &x) - nearest).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn too_few_samples_leave_the_answer_alone() {
        let mut a = Anchors::new(2, 2, 0.01, 100);
        a.insert(&fk(&[0.0, 1.0]), &[0.0, 1.0], 0);
        let mut q = [2.0, 2.0];
        assert_eq!(
            ForwardCheck::new(&a).check(&a, &[0.1, 0.1], &mut q),
            Checked::Map
        );
        assert_eq!(q, [2.0, 2.0]);
    }
}
