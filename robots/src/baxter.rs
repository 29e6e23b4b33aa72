//! Baxter's left arm: forward kinematics of its published kinematic chain
//! (`robots/data/baxter_left_arm.json`, from RethinkRobotics/baxter_common
//! 1.2.0), joint position and velocity limits. Kinematics only.
//!
//! URDF convention: each joint's transform is
//! `Trans(xyz) · Rz(yaw) · Ry(pitch) · Rx(roll) · Rot(axis, q)`; positions
//! in metres in the `base` frame (the frame of the real robot's
//! `/robot/limb/left/endpoint_state`), angles in radians.

use nalgebra::{DMatrix, DVector, Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::Deserialize;

/// The chain shipped with babble-sim.
pub const LEFT_ARM_JSON: &str = include_str!("../data/baxter_left_arm.json");

#[derive(Deserialize)]
struct ChainFile {
    base_link: String,
    actuated_joint_order: Vec<String>,
    joints: Vec<JointSpec>,
}

#[derive(Deserialize)]
struct JointSpec {
    name: String,
    #[serde(rename = "type")]
    kind: String,
    parent: String,
    child: String,
    origin_xyz: [f64; 3],
    origin_rpy: [f64; 3],
    axis: Option<[f64; 3]>,
    limit: Option<LimitSpec>,
}

#[derive(Deserialize)]
struct LimitSpec {
    lower: f64,
    upper: f64,
    velocity: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Link {
    origin: Isometry3<f64>,
    /// Revolute: its axis and index into q; fixed: None.
    joint: Option<(Unit<Vector3<f64>>, usize)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BaxterArm {
    links: Vec<Link>,
    /// The link whose origin is the end effector (`left_gripper`, or
    /// `left_hand` without a gripper).
    pub tip: String,
    pub limits: Vec<[f64; 2]>,
    /// Joint velocity limits (rad/s).
    pub velocity: Vec<f64>,
}

impl BaxterArm {
    /// The chain from the base to `tip`, parsed from the JSON description.
    pub fn from_json(text: &str, tip: &str) -> Result<BaxterArm, String> {
        let f: ChainFile = serde_json::from_str(text).map_err(|e| format!("Baxter chain: {e}"))?;
        // Walk up from the tip to the base.
        let mut path = Vec::new();
        let mut at = tip.to_string();
        while at != f.base_link {
            let j = f.joints.iter().find(|j| j.child == at).ok_or_else(|| {
                format!("Baxter chain: no joint leads to link '{at}' (tip '{tip}')")
            })?;
            path.push(j);
            at = j.parent.clone();
            if path.len() > f.joints.len() {
                return Err("Baxter chain: the joints form a loop".into());
            }
        }
        path.reverse();
        let m = f.actuated_joint_order.len();
        let mut limits = vec![[0.0; 2]; m];
        let mut velocity = vec![0.0; m];
        let mut seen = vec![false; m];
        let mut links = Vec::new();
        for j in path {
            let [x, y, z] = j.origin_xyz;
            let [r, p, yaw] = j.origin_rpy;
            let origin = Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(r, p, yaw),
            );
            let joint = match j.kind.as_str() {
                "fixed" => None,
                "revolute" => {
                    let i = f
                        .actuated_joint_order
                        .iter()
                        .position(|n| *n == j.name)
                        .ok_or_else(|| {
                            format!(
                                "Baxter chain: joint {} is not in actuated_joint_order",
                                j.name
                            )
                        })?;
                    let a = j.axis.ok_or_else(|| format!("{}: no axis", j.name))?;
                    let l = j
                        .limit
                        .as_ref()
                        .ok_or_else(|| format!("{}: no limit", j.name))?;
                    limits[i] = [l.lower, l.upper];
                    velocity[i] = l.velocity;
                    seen[i] = true;
                    Some((Unit::new_normalize(Vector3::new(a[0], a[1], a[2])), i))
                }
                other => return Err(format!("{}: joint type '{other}' not supported", j.name)),
            };
            links.push(Link { origin, joint });
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(format!(
                "Baxter chain: joint {} is not between the base and '{tip}'",
                f.actuated_joint_order[i]
            ));
        }
        Ok(BaxterArm {
            links,
            tip: tip.into(),
            limits,
            velocity,
        })
    }

    /// The shipped left arm with the electric gripper (`left_gripper`) or
    /// without (`left_hand`).
    pub fn left_arm(tip: &str) -> Result<BaxterArm, String> {
        Self::from_json(LEFT_ARM_JSON, tip)
    }

    pub fn dof(&self) -> usize {
        self.limits.len()
    }

    /// Forward kinematics: the tip's position in the base frame (m).
    pub fn fk(&self, q: &[f64], out: &mut [f64]) {
        let mut t = Isometry3::identity();
        for l in &self.links {
            t *= l.origin;
            if let Some((axis, i)) = &l.joint {
                t *= UnitQuaternion::from_axis_angle(axis, q[*i]);
            }
        }
        let p = t.translation.vector;
        out[..3].copy_from_slice(p.as_slice());
    }

    /// Upper bound of the tip's distance from the base (m): the sum of the
    /// link offsets.
    pub fn max_reach(&self) -> f64 {
        self.links
            .iter()
            .map(|l| l.origin.translation.vector.norm())
            .sum()
    }

    /// Residual (m) of the best damped-least-squares IK attempt to `goal`
    /// from each start, joint limits enforced; ≈ 0 if reachable.
    pub fn reach_residual(&self, goal: &[f64], starts: &[Vec<f64>]) -> f64 {
        let m = self.dof();
        let mut best = f64::INFINITY;
        let (mut x, mut xp) = ([0.0; 3], [0.0; 3]);
        for start in starts {
            let mut q = start.clone();
            for _ in 0..200 {
                self.fk(&q, &mut x);
                let e = DVector::from_fn(3, |r, _| goal[r] - x[r]);
                let err = e.norm();
                best = best.min(err);
                if err < 1e-6 {
                    return err;
                }
                // Numerical Jacobian (forward differences).
                let mut j = DMatrix::zeros(3, m);
                for k in 0..m {
                    let h = 1e-6;
                    let mut qp = q.clone();
                    qp[k] += h;
                    self.fk(&qp, &mut xp);
                    for r in 0..3 {
                        j[(r, k)] = (xp[r] - x[r]) / h;
                    }
                }
                let jjt = &j * j.transpose() + DMatrix::identity(3, 3) * 1e-4;
                let Some(inv) = jjt.try_inverse() else { break };
                let dq = j.transpose() * inv * e;
                for (k, v) in q.iter_mut().enumerate() {
                    *v = (*v + dq[k]).clamp(self.limits[k][0], self.limits[k][1]);
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(arm: &BaxterArm, q: &[f64], want: [f64; 3]) {
        let mut x = [0.0; 3];
        arm.fk(q, &mut x);
        let d =
            ((x[0] - want[0]).powi(2) + (x[1] - want[1]).powi(2) + (x[2] - want[2]).powi(2)).sqrt();
        // The check values are given to 0.1 mm.
        assert!(
            d <= 1e-4,
            "{} at {q:?}: {x:?} vs {want:?} ({:.3} mm)",
            arm.tip,
            d * 1e3
        );
    }

    #[test]
    fn fk_matches_the_published_check_values() {
        let v: serde_json::Value = serde_json::from_str(LEFT_ARM_JSON).unwrap();
        let checks = v["fk_checks"].as_object().unwrap();
        let mut n = 0;
        for (name, c) in checks {
            let q: Vec<f64> = if name == "zeros" {
                vec![0.0; 7]
            } else if let Some(rest) = name.split_once('_').map(|(_, r)| r) {
                match rest
                    .split('_')
                    .map(|s| s.parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                {
                    Ok(q) if q.len() == 7 => q,
                    _ => continue, // not a posture (frame, workspace statistics)
                }
            } else {
                continue;
            };
            for tip in ["left_hand", "left_gripper"] {
                let want: Vec<f64> = c[tip]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                check(
                    &BaxterArm::left_arm(tip).unwrap(),
                    &q,
                    [want[0], want[1], want[2]],
                );
                n += 1;
            }
        }
        assert_eq!(n, 8, "four postures × two tips");
    }

    #[test]
    fn limits_come_from_the_chain() {
        let a = BaxterArm::left_arm("left_gripper").unwrap();
        assert_eq!(a.dof(), 7);
        assert!((a.limits[0][1] - 1.70168).abs() < 1e-4);
        assert!((a.limits[3][0] - -0.05).abs() < 1e-9);
        assert_eq!(a.velocity, vec![1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn ik_residual_finds_reachable_points_and_not_far_ones() {
        let a = BaxterArm::left_arm("left_gripper").unwrap();
        let home = vec![-0.17, -0.25, -0.12, 0.93, -0.71, 1.72, 0.61];
        let mut x = [0.0; 3];
        a.fk(&[0.3, -0.5, 0.2, 1.2, 0.1, 1.0, 0.0], &mut x);
        assert!(a.reach_residual(&x, std::slice::from_ref(&home)) < 1e-5);
        assert!(a.reach_residual(&[3.0, 3.0, 3.0], &[home]) > 1.0);
    }

    #[test]
    fn a_tip_that_is_not_in_the_chain_is_an_error() {
        let e = BaxterArm::left_arm("right_gripper").unwrap_err();
        assert!(e.contains("right_gripper"), "{e}");
    }
}
