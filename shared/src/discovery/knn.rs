//! Exact k-nearest-neighbour search over a fixed set of points: a k-d
//! tree, for the forward check's neighbours in joint space.
//!
//! Distances are squared Euclidean, summed coordinate by coordinate in
//! order, as a linear scan sums them. Built once for a set of points
//! (allocates, O(N log N)); a search allocates nothing.

/// Points per leaf.
const LEAF: usize = 8;

#[derive(Debug, Clone, Copy)]
struct Node {
    /// Leaf: the range of points [lo, hi). Inner: `left` and `right`.
    lo: u32,
    hi: u32,
    /// Inner nodes only: split coordinate and value (points with a value
    /// below it on the left); `left == u32::MAX` marks a leaf.
    dim: u32,
    split: f64,
    left: u32,
    right: u32,
}

#[derive(Debug, Clone, Default)]
pub struct KdTree {
    dim: usize,
    /// The points, `dim` values each, in the tree's order.
    pts: Vec<f64>,
    /// The caller's index of each point in `pts`.
    ids: Vec<u32>,
    nodes: Vec<Node>,
}

impl KdTree {
    /// A tree over `count` points of `dim` coordinates; `point(i)` is the
    /// i-th.
    pub fn new<'a>(dim: usize, count: usize, point: impl Fn(usize) -> &'a [f64]) -> Self {
        let mut t = KdTree {
            dim,
            pts: Vec::with_capacity(count * dim),
            ids: Vec::with_capacity(count),
            nodes: Vec::new(),
        };
        if dim == 0 || count == 0 {
            return t;
        }
        let mut raw = Vec::with_capacity(count * dim);
        for i in 0..count {
            raw.extend_from_slice(&point(i)[..dim]);
        }
        let mut order: Vec<u32> = (0..count as u32).collect();
        t.build(&raw, &mut order, 0);
        for &i in &order {
            t.pts
                .extend_from_slice(&raw[i as usize * dim..(i as usize + 1) * dim]);
            t.ids.push(i);
        }
        t
    }

    /// Builds the subtree over `order[..]` (points of `raw`; positions
    /// `base..` in the final order) and returns its node.
    fn build(&mut self, raw: &[f64], order: &mut [u32], base: usize) -> u32 {
        let dim = self.dim;
        let at = |i: u32, d: usize| raw[i as usize * dim + d];
        let id = self.nodes.len() as u32;
        self.nodes.push(Node {
            lo: base as u32,
            hi: (base + order.len()) as u32,
            dim: 0,
            split: 0.0,
            left: u32::MAX,
            right: u32::MAX,
        });
        if order.len() <= LEAF {
            return id;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 32], [f64::NEG_INFINITY; 32]);
        let wide = dim.min(32);
        for &i in order.iter() {
            for d in 0..wide {
                lo[d] = lo[d].min(at(i, d));
                hi[d] = hi[d].max(at(i, d));
            }
        }
        let d = (0..wide)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| at(a, d).total_cmp(&at(b, d)));
        let split = at(order[mid], d);
        let (l, r) = order.split_at_mut(mid);
        let left = self.build(raw, l, base);
        let right = self.build(raw, r, base + mid);
        let n = &mut self.nodes[id as usize];
        (n.dim, n.split, n.left, n.right) = (d as u32, split, left, right);
        id
    }

    pub fn len(&self) -> usize {
        self.ids.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The `near.len()` points nearest to `q`, ascending by squared
    /// distance, into `near` as (squared distance, caller's index); slots
    /// left at infinity when there are fewer points.
    pub fn nearest(&self, q: &[f64], near: &mut [(f64, usize)]) {
        near.fill((f64::INFINITY, 0));
        if self.nodes.is_empty() || near.is_empty() || q.len() != self.dim {
            return;
        }
        self.visit(0, q, near);
    }

    fn visit(&self, node: u32, q: &[f64], near: &mut [(f64, usize)]) {
        let nd = self.nodes[node as usize];
        let k = near.len();
        if nd.left == u32::MAX {
            for p in nd.lo as usize..nd.hi as usize {
                let bound = near[k - 1].0;
                let mut d = 0.0;
                let mut beyond = false;
                for (a, b) in self.pts[p * self.dim..(p + 1) * self.dim].iter().zip(q) {
                    d += (a - b) * (a - b);
                    if d >= bound {
                        beyond = true;
                        break;
                    }
                }
                if beyond {
                    continue;
                }
                let mut j = k - 1;
                while j > 0 && near[j - 1].0 > d {
                    near[j] = near[j - 1];
                    j -= 1;
                }
                near[j] = (d, self.ids[p] as usize);
            }
            return;
        }
        let gap = q[nd.dim as usize] - nd.split;
        let (first, second) = if gap < 0.0 {
            (nd.left, nd.right)
        } else {
            (nd.right, nd.left)
        };
        self.visit(first, q, near);
        if gap * gap < near[k - 1].0 {
            self.visit(second, q, near);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::support::rng::Rng;

    /// The tree finds the same neighbours, at the same distances, as a
    /// scan of every point, for random clouds and k.
    #[test]
    fn the_tree_finds_what_a_scan_of_every_point_finds() {
        let mut rng = Rng::seed(7);
        for (dim, count) in [(1, 5), (2, 100), (6, 3000), (7, 40)] {
            let pts: Vec<Vec<f64>> = (0..count)
                .map(|_| (0..dim).map(|_| 6.0 * rng.uniform() - 3.0).collect())
                .collect();
            let t = KdTree::new(dim, count, |i| &pts[i]);
            for k in [1, 8, 24, 60] {
                for _ in 0..50 {
                    let q: Vec<f64> = (0..dim).map(|_| 7.0 * rng.uniform() - 3.5).collect();
                    let mut got = vec![(0.0, 0); k];
                    t.nearest(&q, &mut got);
                    let mut all: Vec<(f64, usize)> = pts
                        .iter()
                        .enumerate()
                        .map(|(i, p)| (p.iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum(), i))
                        .collect();
                    all.sort_by(|a, b| a.0.total_cmp(&b.0));
                    for j in 0..k {
                        if j < count {
                            assert_eq!(
                                got[j].0, all[j].0,
                                "dim {dim} count {count} k {k} slot {j}"
                            );
                            assert_eq!(
                                pts[got[j].1]
                                    .iter()
                                    .zip(&q)
                                    .map(|(a, b)| (a - b) * (a - b))
                                    .sum::<f64>(),
                                got[j].0
                            );
                        } else {
                            assert!(got[j].0.is_infinite());
                        }
                    }
                }
            }
        }
    }
}
