//! Robot models the sim knows (kinematics only, no learning).

use crate::baxter::BaxterArm;
use crate::planar::PlanarArm;

#[derive(Debug, Clone, PartialEq)]
pub enum Robot {
    Planar(PlanarArm),
    Baxter(BaxterArm),
}

impl Robot {
    /// m, number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Robot::Planar(a) => a.dof(),
            Robot::Baxter(a) => a.dof(),
        }
    }
    /// n, task-space dimension.
    pub fn dim(&self) -> usize {
        match self {
            Robot::Planar(_) => 2,
            Robot::Baxter(_) => 3,
        }
    }
    pub fn limits(&self) -> &[[f64; 2]] {
        match self {
            Robot::Planar(a) => &a.limits,
            Robot::Baxter(a) => &a.limits,
        }
    }
    /// Forward kinematics (true end-effector position, metres).
    pub fn fk(&self, q: &[f64], out: &mut [f64]) {
        match self {
            Robot::Planar(a) => a.fk(q, out),
            Robot::Baxter(a) => a.fk(q, out),
        }
    }
    /// The robot's own joint velocity limits (rad/s), if its description
    /// has them.
    pub fn velocity_limits(&self) -> Option<&[f64]> {
        match self {
            Robot::Planar(_) => None,
            Robot::Baxter(a) => Some(&a.velocity),
        }
    }
    pub fn fk_vec(&self, q: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0; self.dim()];
        self.fk(q, &mut x);
        x
    }
    /// Residual of the best IK attempt to `goal` (metres); ≈ 0 if reachable.
    pub fn reach_residual(&self, goal: &[f64], starts: &[Vec<f64>]) -> f64 {
        match self {
            Robot::Planar(a) => a.reach_residual(goal, starts),
            Robot::Baxter(a) => a.reach_residual(goal, starts),
        }
    }
    /// Largest distance from the base the end effector can have (metres).
    pub fn max_reach(&self) -> f64 {
        match self {
            Robot::Planar(a) => a.links.iter().sum(),
            Robot::Baxter(a) => a.max_reach(),
        }
    }
}
