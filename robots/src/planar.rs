//! Planar N-DoF arm (SPEC §5): revolute joints in series in the x–y plane,
//! base at the origin, q = 0 stretched along +x. Lengths in metres, angles in
//! radians; joint k's angle is relative to link k − 1.

use nalgebra::DMatrix;

#[derive(Debug, Clone, PartialEq)]
pub struct PlanarArm {
    pub links: Vec<f64>,
    pub limits: Vec<[f64; 2]>,
}

impl PlanarArm {
    pub fn dof(&self) -> usize {
        self.links.len()
    }

    /// End-effector position = sum of the link vectors, each at the cumulative
    /// joint angle.
    pub fn fk(&self, q: &[f64], out: &mut [f64]) {
        let (mut x, mut y, mut a) = (0.0, 0.0, 0.0);
        for (l, qi) in self.links.iter().zip(q) {
            a += qi;
            let (s, c) = a.sin_cos();
            x += l * c;
            y += l * s;
        }
        out[0] = x;
        out[1] = y;
    }

    /// 2×m Jacobian ∂x/∂q.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        let m = self.dof();
        let mut cum = Vec::with_capacity(m);
        let mut a = 0.0;
        for qi in q {
            a += qi;
            cum.push(a);
        }
        let mut j = DMatrix::zeros(2, m);
        for k in 0..m {
            for i in k..m {
                let (s, c) = cum[i].sin_cos();
                j[(0, k)] -= self.links[i] * s;
                j[(1, k)] += self.links[i] * c;
            }
        }
        j
    }

    /// Whether `goal` can be reached within the joint limits: damped least
    /// squares IK with clamping from `starts`. Returns the residual
    /// distance of the best attempt (m).
    pub fn reach_residual(&self, goal: &[f64], starts: &[Vec<f64>]) -> f64 {
        crate::reach::residual(
            goal,
            starts,
            &self.limits,
            300,
            |q, x| self.fk(q, x),
            |q, _| self.jacobian(q),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(n: usize) -> PlanarArm {
        PlanarArm {
            links: vec![0.1; n],
            limits: vec![[-1.6, 1.6]; n],
        }
    }

    #[test]
    fn fk_hand_computed() {
        let mut x = [0.0; 2];
        let a = arm(10);
        a.fk(&[0.0; 10], &mut x);
        assert!((x[0] - 1.0).abs() < 1e-12 && x[1].abs() < 1e-12);
        let b = PlanarArm {
            links: vec![0.3, 0.2],
            limits: vec![[-3.0, 3.0]; 2],
        };
        // q = (π/2, −π/2): first link up (0, 0.3), second along +x (0.2, 0).
        b.fk(
            &[std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2],
            &mut x,
        );
        assert!((x[0] - 0.2).abs() < 1e-12 && (x[1] - 0.3).abs() < 1e-12);
        // q = (π/4, π/4): (0.3/√2, 0.3/√2) + (0, 0.2).
        b.fk(
            &[std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4],
            &mut x,
        );
        let h = 0.3 / 2f64.sqrt();
        assert!((x[0] - h).abs() < 1e-12 && (x[1] - (h + 0.2)).abs() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let a = arm(4);
        let q = [0.3, -0.2, 0.5, 0.1];
        let j = a.jacobian(&q);
        let (mut xp, mut xm) = ([0.0; 2], [0.0; 2]);
        for k in 0..4 {
            let (mut qp, mut qm) = (q, q);
            qp[k] += 1e-6;
            qm[k] -= 1e-6;
            a.fk(&qp, &mut xp);
            a.fk(&qm, &mut xm);
            for d in 0..2 {
                assert!((j[(d, k)] - (xp[d] - xm[d]) / 2e-6).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn reachability() {
        let a = arm(10);
        let starts = vec![vec![0.2; 10]];
        assert!(a.reach_residual(&[0.5, 0.5], &starts) < 1e-4);
        assert!(a.reach_residual(&[0.0, 0.97], &starts) < 1e-4);
        assert!(a.reach_residual(&[0.8, 0.8], &starts) > 0.1);
    }
}
