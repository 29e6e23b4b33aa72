//! Feedback-loop queries (Fig. 5.1.2): IK drives x and iterates q, FK
//! drives q; both allocate nothing once a [`Query`] is sized for the net.

use super::{Oarbf, OarbfError, QueryOutcome, QueryParams};
use std::ops::Range;

/// Most compass-search evaluations of an FK search ([`Query::fk_search`]).
pub const FK_SEARCH_EVALS: usize = 200;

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

    /// One pass of the net at the state z = [x, q] (no feedback): how far
    /// the net's own x̂ is from `x` (metres) and its q̂ from `q` (radians),
    /// i.e. the IK loop's and the FK loop's convergence criteria at that
    /// state (§5.1, wᵍᵇ‖x* − [W h(x*, q)]_x‖² and ‖q* − [W h(x, q*)]_q‖).
    /// A pair the net learned is reproduced (both small); a posture of
    /// another solution branch than the one that reaches `x` is not.
    pub fn reconstruction(
        &mut self,
        net: &Oarbf,
        x: &[f64],
        q: &[f64],
    ) -> Result<(f64, f64), OarbfError> {
        net.check(x, q)?;
        let (n, d) = (net.n, net.n + net.m);
        self.z.resize(d, 0.0);
        self.zhat.resize(d, 0.0);
        net.normalise(x, q, &mut self.z);
        net.activations(&self.z, &mut self.h, 0..d, &[]);
        net.output(&self.h, &mut self.zhat);
        let miss = |r: std::ops::Range<usize>| {
            r.map(|k| {
                let e = net.denormalise(k, self.zhat[k]) - net.denormalise(k, self.z[k]);
                e * e
            })
            .sum::<f64>()
            .sqrt()
        };
        Ok((miss(0..n), miss(n..d)))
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
