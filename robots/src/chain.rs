//! A serial kinematic chain: the joints from a base link to a tip link, as
//! a URDF describes them. Fixed joints are folded into the origin of the
//! next moving joint, so forward kinematics is one transform product per
//! actuated joint and allocates nothing.
//!
//! URDF convention: each joint's transform is
//! `Trans(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll) · Motion(axis, q)`, where the
//! motion is a rotation by q (rad) about the axis for revolute and
//! continuous joints and a translation by q (m) along it for prismatic
//! ones. Positions are in metres in the base link's frame.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// How an actuated joint moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Rotation about the unit axis (rad): URDF `revolute` or `continuous`.
    Rotate(Unit<Vector3<f64>>),
    /// Translation along the unit axis (m): URDF `prismatic`.
    Slide(Unit<Vector3<f64>>),
}

/// One actuated joint with every fixed transform before it folded in.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    /// From the previous actuated joint's frame (or the base) to this
    /// joint's frame at q = 0.
    pub origin: Isometry3<f64>,
    pub motion: Motion,
}

/// The chain from `base` to `tip`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    pub base: String,
    pub tip: String,
    pub joints: Vec<Joint>,
    /// From the last actuated joint's frame to the tip link.
    pub tip_origin: Isometry3<f64>,
    /// Position limits per joint: rad, or m for prismatic joints.
    pub limits: Vec<[f64; 2]>,
    /// Velocity limits per joint: rad/s, or m/s for prismatic joints.
    pub velocity: Vec<f64>,
}

/// `Trans(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll)`, URDF's `<origin>`.
pub fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl Chain {
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The tip link's pose in the base frame for posture `q`.
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (j, &v) in self.joints.iter().zip(q) {
            t *= j.origin;
            match j.motion {
                Motion::Rotate(axis) => t *= UnitQuaternion::from_axis_angle(&axis, v),
                Motion::Slide(axis) => t *= Translation3::from(axis.into_inner() * v),
            }
        }
        t * self.tip_origin
    }

    /// Forward kinematics: the tip's position in the base frame (m) into
    /// `out[..3]`. Allocates nothing.
    pub fn fk(&self, q: &[f64], out: &mut [f64]) {
        let p = self.pose(q).translation.vector;
        out[..3].copy_from_slice(p.as_slice());
    }

    /// An upper bound of the tip's distance from the base (m): the sum of
    /// the offsets between joint frames, plus every prismatic joint's
    /// largest extension.
    pub fn max_reach(&self) -> f64 {
        let offsets: f64 = self
            .joints
            .iter()
            .map(|j| j.origin.translation.vector.norm())
            .sum::<f64>()
            + self.tip_origin.translation.vector.norm();
        let slides: f64 = self
            .joints
            .iter()
            .zip(&self.limits)
            .filter(|(j, _)| matches!(j.motion, Motion::Slide(_)))
            .map(|(_, [lo, hi])| lo.abs().max(hi.abs()))
            .sum();
        offsets + slides
    }

    /// The actuated joints' names, in the order of q.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }
}

impl Chain {
    /// Residual (m) of the best damped-least-squares IK attempt to `goal`
    /// from each start, joint limits enforced; ≈ 0 if reachable. The
    /// Jacobian is taken by forward differences.
    pub fn reach_residual(&self, goal: &[f64], starts: &[Vec<f64>]) -> f64 {
        crate::reach::residual(
            goal,
            starts,
            &self.limits,
            200,
            |q, x| self.fk(q, x),
            |q, x| self.jacobian(q, x),
        )
    }

    /// The 3 × m position Jacobian ∂x/∂q at `q` by forward differences
    /// (step 10⁻⁶), `x` being the tip position at `q`.
    pub fn jacobian(&self, q: &[f64], x: &[f64]) -> nalgebra::DMatrix<f64> {
        let m = self.dof();
        let mut j = nalgebra::DMatrix::zeros(3, m);
        let (mut qp, mut xp) = (q.to_vec(), [0.0; 3]);
        for k in 0..m {
            let h = 1e-6;
            qp[k] += h;
            self.fk(&qp, &mut xp);
            for r in 0..3 {
                j[(r, k)] = (xp[r] - x[r]) / h;
            }
            qp[k] = q[k];
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    /// Counts this thread's allocations (tests run on threads of their own).
    struct Counting;
    thread_local!(static ALLOCS: Cell<u64> = const { Cell::new(0) });
    // SAFETY: forwards to the system allocator; only counts.
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, l: Layout) -> *mut u8 {
            let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
            // SAFETY: the caller's layout, passed on.
            unsafe { System.alloc(l) }
        }
        unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
            // SAFETY: p came from System.alloc with this layout.
            unsafe { System.dealloc(p, l) }
        }
    }
    #[global_allocator]
    static A: Counting = Counting;

    #[test]
    fn forward_kinematics_allocates_nothing() {
        let arm = crate::baxter::left_arm("left_gripper").unwrap();
        let q = [0.3, -0.5, 0.2, 1.2, 0.1, 1.0, 0.0];
        let mut x = [0.0; 3];
        arm.fk(&q, &mut x);
        let before = ALLOCS.with(|a| a.get());
        for _ in 0..1000 {
            arm.fk(&q, &mut x);
        }
        assert_eq!(ALLOCS.with(|a| a.get()) - before, 0);
        assert!(x.iter().all(|v| v.is_finite()));
    }
}
