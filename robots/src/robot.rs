//! The robots babble knows (kinematics only, no learning): a planar chain,
//! or a serial chain in 3-D from a URDF (Baxter's left arm is one).

use crate::chain::Chain;
use crate::planar::PlanarArm;

#[derive(Debug, Clone, PartialEq)]
pub enum Robot {
    Planar(PlanarArm),
    /// A serial chain from a URDF; the task space is its tip's position.
    Chain(Chain),
}

impl Robot {
    /// m, number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Robot::Planar(a) => a.dof(),
            Robot::Chain(c) => c.dof(),
        }
    }
    /// n, task-space dimension.
    pub fn dim(&self) -> usize {
        match self {
            Robot::Planar(_) => 2,
            Robot::Chain(_) => 3,
        }
    }
    /// Joint position limits (rad; m for prismatic joints).
    pub fn limits(&self) -> &[[f64; 2]] {
        match self {
            Robot::Planar(a) => &a.limits,
            Robot::Chain(c) => &c.limits,
        }
    }
    /// Narrows the joint limits to `limits` (each within the model's own).
    pub fn set_limits(&mut self, limits: Vec<[f64; 2]>) {
        match self {
            Robot::Planar(a) => a.limits = limits,
            Robot::Chain(c) => c.limits = limits,
        }
    }
    /// Forward kinematics (true end-effector position, metres).
    pub fn fk(&self, q: &[f64], out: &mut [f64]) {
        match self {
            Robot::Planar(a) => a.fk(q, out),
            Robot::Chain(c) => c.fk(q, out),
        }
    }
    /// The robot's own joint velocity limits (rad/s), if its description
    /// has them all (a URDF joint without one has 0).
    pub fn velocity_limits(&self) -> Option<&[f64]> {
        match self {
            Robot::Planar(_) => None,
            Robot::Chain(c) => (c.velocity.iter().all(|v| *v > 0.0)).then_some(&c.velocity[..]),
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
            Robot::Chain(c) => c.reach_residual(goal, starts),
        }
    }
    /// The n × m position Jacobian ∂x/∂q at `q` (analytic for a planar
    /// arm, forward differences for a chain).
    pub fn jacobian(&self, q: &[f64]) -> nalgebra::DMatrix<f64> {
        match self {
            Robot::Planar(a) => a.jacobian(q),
            Robot::Chain(c) => c.jacobian(q, &self.fk_vec(q)),
        }
    }
    /// Largest distance from the base the end effector can have (metres).
    pub fn max_reach(&self) -> f64 {
        match self {
            Robot::Planar(a) => a.links.iter().sum(),
            Robot::Chain(c) => c.max_reach(),
        }
    }
}
