//! The reachability check both robot kinds use: damped-least-squares IK
//! within the joint limits, from several start postures.

use nalgebra::{DMatrix, DVector};

/// Residual (m) of the best damped-least-squares attempt to reach `goal`
/// from each start: at most `iterations` steps Δq = Jᵀ(JJᵀ + 10⁻⁴ I)⁻¹ e,
/// each clamped into `limits`; stops early below 1 µm. `fk(q, x)` writes
/// the tip position, `jacobian(q, x)` the n × m Jacobian at q (with x its
/// tip position).
pub fn residual(
    goal: &[f64],
    starts: &[Vec<f64>],
    limits: &[[f64; 2]],
    iterations: usize,
    fk: impl Fn(&[f64], &mut [f64]),
    jacobian: impl Fn(&[f64], &[f64]) -> DMatrix<f64>,
) -> f64 {
    let n = goal.len();
    let mut best = f64::INFINITY;
    let mut x = vec![0.0; n];
    for start in starts {
        let mut q = start.clone();
        for _ in 0..iterations {
            fk(&q, &mut x);
            let e = DVector::from_fn(n, |r, _| goal[r] - x[r]);
            let err = e.norm();
            best = best.min(err);
            if err < 1e-6 {
                return err;
            }
            let j = jacobian(&q, &x);
            let jjt = &j * j.transpose() + DMatrix::identity(n, n) * 1e-4;
            let Some(inv) = jjt.try_inverse() else { break };
            let dq = j.transpose() * inv * e;
            for (k, v) in q.iter_mut().enumerate() {
                *v = (*v + dq[k]).clamp(limits[k][0], limits[k][1]);
            }
        }
    }
    best
}
