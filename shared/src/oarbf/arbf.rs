//! Offline associative RBF baseline (thesis §5.4, after its ref. \[40\]) —
//! **only a comparison for the OARBF**, never used for learning: a fixed
//! number of units with k-means centres over stored samples, output weights
//! fitted in batch (ridge least squares on the stored samples). The fitted
//! net answers queries through the same feedback loop as the OARBF.

use crate::oarbf::{Oarbf, OarbfError};
use crate::support::rng::Rng;
use nalgebra::{DMatrix, DVector};

/// Fits an offline ARBF to `samples` (x in metres, q in radians) with
/// `units` k-means centres (Lloyd, `kmeans_iterations`), βx, βq (None:
/// n/m·βx, Eq. 5.2) and ridge `lambda`. Deterministic for a seed.
#[allow(clippy::too_many_arguments)]
pub fn fit(
    task_bounds: &[[f64; 2]],
    joint_limits: &[[f64; 2]],
    samples: &[(Vec<f64>, Vec<f64>)],
    units: usize,
    beta_x: f64,
    beta_q: Option<f64>,
    kmeans_iterations: usize,
    lambda: f64,
    seed: u64,
) -> Result<Oarbf, OarbfError> {
    if samples.len() < units || units == 0 {
        return Err(OarbfError::Setup(format!(
            "{} samples for {units} units: need at least one sample per unit",
            samples.len()
        )));
    }
    // The OARBF supplies the normalisation and the query loop; start from a
    // one-unit net and replace its parameters.
    let (x0, q0) = &samples[0];
    let mut net = Oarbf::new(task_bounds, joint_limits, x0, q0, beta_x, 1.0)?;
    if let Some(b) = beta_q {
        net.set_beta_q(b)?;
    }
    let d = x0.len() + q0.len();
    let z: Vec<Vec<f64>> = samples.iter().map(|(x, q)| net.normalised(x, q)).collect();
    // k-means (Lloyd) from distinct random samples.
    let mut rng = Rng::seed(seed);
    let mut idx: Vec<usize> = (0..z.len()).collect();
    for i in 0..units {
        let j = i + rng.below(z.len() - i);
        idx.swap(i, j);
    }
    let mut centres: Vec<Vec<f64>> = idx[..units].iter().map(|&i| z[i].clone()).collect();
    let mut assign = vec![0usize; z.len()];
    for _ in 0..kmeans_iterations {
        for (a, p) in assign.iter_mut().zip(&z) {
            *a = (0..units)
                .min_by(|&i, &j| sq(&centres[i], p).total_cmp(&sq(&centres[j], p)))
                .unwrap();
        }
        let mut sum = vec![vec![0.0; d]; units];
        let mut count = vec![0usize; units];
        for (&a, p) in assign.iter().zip(&z) {
            count[a] += 1;
            for k in 0..d {
                sum[a][k] += p[k];
            }
        }
        for u in 0..units {
            if count[u] > 0 {
                centres[u] = sum[u].iter().map(|s| s / count[u] as f64).collect();
            }
        }
    }
    net.set_units(&centres.concat(), &centres.concat())?;
    // Batch ridge fit of W: minimise Σ‖z − W h(z)‖² + λ‖W‖².
    let mut hht = DMatrix::<f64>::zeros(units, units);
    let mut zht = DMatrix::<f64>::zeros(d, units);
    let mut h = Vec::new();
    for p in &z {
        net.activations_of(p, &mut h);
        let hv = DVector::from_column_slice(&h);
        hht += &hv * hv.transpose();
        zht += DVector::from_column_slice(p) * hv.transpose();
    }
    for i in 0..units {
        hht[(i, i)] += lambda;
    }
    let chol = hht
        .cholesky()
        .ok_or_else(|| OarbfError::Setup("ridge system is not positive definite".into()))?;
    // W = Z Hᵀ (H Hᵀ + λI)⁻¹  ⇔  (H Hᵀ + λI) Wᵀ = (Z Hᵀ)ᵀ.
    let wt = chol.solve(&zht.transpose());
    let mut out = Vec::with_capacity(units * d);
    for u in 0..units {
        for k in 0..d {
            out.push(wt[(u, k)]);
        }
    }
    net.set_units(&centres.concat(), &out)?;
    Ok(net)
}

fn sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oarbf::{Query, QueryParams};

    /// x = q/2 on a line: the batch fit reproduces it through the feedback loop.
    #[test]
    fn fits_a_line() {
        let samples: Vec<(Vec<f64>, Vec<f64>)> = (-40..=40)
            .map(|k| {
                let q = k as f64 * 0.045;
                (vec![q / 2.0], vec![q])
            })
            .collect();
        let net = fit(
            &[[-1.0, 1.0]],
            &[[-2.0, 2.0]],
            &samples,
            12,
            5.0,
            None,
            20,
            1e-6,
            1,
        )
        .unwrap();
        assert_eq!(net.units(), 12);
        let mut query = Query::new(
            QueryParams {
                e_th: 1e-4,
                ..Default::default()
            },
            2,
            16,
        );
        let (mut qo, mut xo) = ([0.0], [0.0]);
        for target in [-0.6, 0.1, 0.55] {
            query.ik(&net, &[target], &[0.0], &mut qo, &mut xo).unwrap();
            assert!(
                (qo[0] - 2.0 * target).abs() < 0.05,
                "IK({target}) = {}",
                qo[0]
            );
        }
        assert!(fit(
            &[[-1.0, 1.0]],
            &[[-2.0, 2.0]],
            &samples[..3],
            12,
            5.0,
            None,
            5,
            1e-6,
            1
        )
        .is_err());
    }
}
