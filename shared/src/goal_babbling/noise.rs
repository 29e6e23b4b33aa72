//! Exploratory noise, correlated in time and linear in x (Rolf et al. 2010;
//! SPEC §3.2 step 2, Alg. 1 l. 9): σ(x*, t) = Aₜ x* + cₜ.

use crate::support::rng::Rng;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExplorationNoise {
    n: usize,
    m: usize,
    /// σ per joint (radians, and radians per metre for A).
    sigma: Vec<f64>,
    /// Relative random-walk step κ: σΔ = κ·σ.
    kappa: f64,
    /// A, m×n row-major.
    a: Vec<f64>,
    c: Vec<f64>,
}

impl ExplorationNoise {
    /// A and c start with entries σⱼ·N(0, 1).
    pub fn new(n: usize, sigma: Vec<f64>, kappa: f64, rng: &mut Rng) -> Self {
        let m = sigma.len();
        let a = (0..m * n).map(|i| sigma[i / n] * rng.normal()).collect();
        let c = (0..m).map(|j| sigma[j] * rng.normal()).collect();
        ExplorationNoise {
            n,
            m,
            sigma,
            kappa,
            a,
            c,
        }
    }

    /// Adds Aₜx* + cₜ to `q` (radians).
    pub fn apply(&self, x_target: &[f64], q: &mut [f64]) {
        self.apply_scaled(x_target, q, 1.0);
    }

    /// Adds s·(Aₜx* + cₜ) to `q` (radians): the same noise, its std
    /// scaled by `s`.
    pub fn apply_scaled(&self, x_target: &[f64], q: &mut [f64], s: f64) {
        for j in 0..self.m {
            let row = &self.a[j * self.n..(j + 1) * self.n];
            q[j] += s * (self.c[j] + row.iter().zip(x_target).map(|(a, x)| a * x).sum::<f64>());
        }
    }

    /// Variance-preserving random walk:
    /// Aₜ₊₁ = √(σ²/(σ²+σΔ²))·(Aₜ + σΔ·N(0,1)), the same for c, σΔ = κσ.
    /// The stationary std of every entry stays σ.
    pub fn step(&mut self, rng: &mut Rng) {
        let shrink = (1.0 / (1.0 + self.kappa * self.kappa)).sqrt();
        for (i, a) in self.a.iter_mut().enumerate() {
            let s = self.sigma[i / self.n];
            *a = shrink * (*a + self.kappa * s * rng.normal());
        }
        for (j, c) in self.c.iter_mut().enumerate() {
            let s = self.sigma[j];
            *c = shrink * (*c + self.kappa * s * rng.normal());
        }
    }

    pub fn a(&self) -> &[f64] {
        &self.a
    }
    pub fn c(&self) -> &[f64] {
        &self.c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_is_affine_hand_computed() {
        let mut rng = Rng::seed(1);
        let mut nz = ExplorationNoise::new(2, vec![0.1, 0.1], 0.1, &mut rng);
        nz.a = vec![1.0, 2.0, 3.0, 4.0];
        nz.c = vec![0.5, -0.5];
        let mut q = [0.0, 1.0];
        nz.apply(&[0.1, 0.2], &mut q);
        assert!((q[0] - (0.5 + 0.1 + 0.4)).abs() < 1e-15);
        assert!((q[1] - (1.0 - 0.5 + 0.3 + 0.8)).abs() < 1e-15);
    }

    #[test]
    fn a_scaled_noise_is_the_same_noise_times_the_scale() {
        let mut rng = Rng::seed(3);
        let nz = ExplorationNoise::new(2, vec![0.1, 0.2], 0.1, &mut rng);
        let (mut q1, mut q3) = ([0.5, -0.5], [0.5, -0.5]);
        nz.apply(&[0.3, 0.4], &mut q1);
        nz.apply_scaled(&[0.3, 0.4], &mut q3, 3.0);
        for j in 0..2 {
            assert!(
                ((q3[j] - 0.5 * [1.0, -1.0][j]) - 3.0 * (q1[j] - 0.5 * [1.0, -1.0][j])).abs()
                    < 1e-15
            );
        }
    }

    #[test]
    fn random_walk_preserves_variance() {
        let mut rng = Rng::seed(2);
        let sigma = 0.05;
        let mut nz = ExplorationNoise::new(2, vec![sigma; 3], 0.1, &mut rng);
        let (mut sum2, mut count) = (0.0, 0usize);
        for t in 0..200_000 {
            nz.step(&mut rng);
            if t % 50 == 0 {
                for v in nz.a.iter().chain(&nz.c) {
                    sum2 += v * v;
                    count += 1;
                }
            }
        }
        let std = (sum2 / count as f64).sqrt();
        assert!((std - sigma).abs() < 0.05 * sigma, "std {std}");
    }
}
