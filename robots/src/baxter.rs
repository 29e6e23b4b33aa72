//! Baxter's left arm, as a URDF arm: the kinematic part of Rethink
//! Robotics' published URDF (`robots/data/baxter/baxter_left_arm.urdf`,
//! baxter_common 1.2.0), the chain from `base` to `left_gripper` (the
//! electric gripper) or `left_hand`. Positions in metres in the `base`
//! frame (the frame of the real robot's `/robot/limb/left/endpoint_state`).

use crate::chain::Chain;

/// The URDF shipped with babble.
pub const LEFT_ARM_URDF: &str = include_str!("../data/baxter/baxter_left_arm.urdf");

/// The left arm from `base` to `tip` (`left_gripper` or `left_hand`).
pub fn left_arm(tip: &str) -> Result<Chain, String> {
    crate::urdf::parse(LEFT_ARM_URDF, "base", tip).map_err(|e| format!("Baxter's URDF: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
    use serde::Deserialize;

    /// The JSON chain babble used before its URDF model, kept as test data:
    /// the reference the URDF model is checked against.
    const LEFT_ARM_JSON: &str = include_str!("../data/baxter/baxter_left_arm.json");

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
    struct JsonArm {
        links: Vec<Link>,
        /// The link whose origin is the end effector (`left_gripper`, or
        /// `left_hand` without a gripper).
        pub tip: String,
        pub limits: Vec<[f64; 2]>,
        /// Joint velocity limits (rad/s).
        pub velocity: Vec<f64>,
    }

    impl JsonArm {
        /// The chain from the base to `tip`, parsed from the JSON description.
        pub fn from_json(text: &str, tip: &str) -> Result<JsonArm, String> {
            let f: ChainFile =
                serde_json::from_str(text).map_err(|e| format!("Baxter chain: {e}"))?;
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
            Ok(JsonArm {
                links,
                tip: tip.into(),
                limits,
                velocity,
            })
        }

        fn fk(&self, q: &[f64], out: &mut [f64]) {
            let mut t = Isometry3::identity();
            for l in &self.links {
                t *= l.origin;
                if let Some((axis, i)) = &l.joint {
                    t *= UnitQuaternion::from_axis_angle(axis, q[*i]);
                }
            }
            out[..3].copy_from_slice(t.translation.vector.as_slice());
        }
    }

    fn postures() -> Vec<Vec<f64>> {
        let v: serde_json::Value = serde_json::from_str(LEFT_ARM_JSON).unwrap();
        let mut out = vec![vec![0.0; 7]];
        for name in v["fk_checks"].as_object().unwrap().keys() {
            if let Some((_, rest)) = name.split_once('_') {
                if let Ok(q) = rest
                    .split('_')
                    .map(|s| s.parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                {
                    if q.len() == 7 {
                        out.push(q);
                    }
                }
            }
        }
        out
    }

    /// The URDF model and the JSON chain give the same tip to 1e-9 m, at
    /// the JSON's check postures and at 200 spread postures, for both tips.
    #[test]
    fn the_urdf_model_equals_the_json_chain() {
        let mut qs = postures();
        assert_eq!(qs.len(), 4, "zeros + three named check postures");
        let a = left_arm("left_gripper").unwrap();
        for k in 0..200 {
            qs.push(
                a.limits
                    .iter()
                    .enumerate()
                    .map(|(i, [lo, hi])| lo + ((k * 7 + i * 13) % 97) as f64 / 96.0 * (hi - lo))
                    .collect(),
            );
        }
        for tip in ["left_hand", "left_gripper"] {
            let (u, j) = (
                left_arm(tip).unwrap(),
                JsonArm::from_json(LEFT_ARM_JSON, tip).unwrap(),
            );
            assert_eq!(u.limits, j.limits);
            assert_eq!(u.velocity, j.velocity);
            for q in &qs {
                let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
                u.fk(q, &mut a);
                j.fk(q, &mut b);
                let d = (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
                assert!(d <= 1e-9, "{tip} at {q:?}: {a:?} vs {b:?}");
            }
        }
    }

    /// The published check values (given to 0.1 mm).
    #[test]
    fn fk_matches_the_published_check_values() {
        let v: serde_json::Value = serde_json::from_str(LEFT_ARM_JSON).unwrap();
        let checks = v["fk_checks"].as_object().unwrap();
        let mut n = 0;
        for (name, c) in checks {
            let q: Vec<f64> = if name == "zeros" {
                vec![0.0; 7]
            } else {
                match name.split_once('_').map(|(_, r)| {
                    r.split('_')
                        .map(|s| s.parse::<f64>())
                        .collect::<Result<Vec<_>, _>>()
                }) {
                    Some(Ok(q)) if q.len() == 7 => q,
                    _ => continue,
                }
            };
            for tip in ["left_hand", "left_gripper"] {
                let want: Vec<f64> = c[tip]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                let mut x = [0.0; 3];
                left_arm(tip).unwrap().fk(&q, &mut x);
                let d = (0..3).map(|i| (x[i] - want[i]).powi(2)).sum::<f64>().sqrt();
                assert!(d <= 1e-4, "{tip} at {q:?}: {x:?} vs {want:?}");
                n += 1;
            }
        }
        assert_eq!(n, 8, "four postures × two tips");
    }

    #[test]
    fn limits_come_from_the_urdf() {
        let a = left_arm("left_gripper").unwrap();
        assert_eq!(a.dof(), 7);
        assert!((a.limits[0][1] - 1.70168).abs() < 1e-4);
        assert!((a.limits[3][0] - -0.05).abs() < 1e-9);
        assert_eq!(a.velocity, vec![1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0]);
    }

    #[test]
    fn ik_residual_finds_reachable_points_and_not_far_ones() {
        let a = left_arm("left_gripper").unwrap();
        let home = vec![-0.17, -0.25, -0.12, 0.93, -0.71, 1.72, 0.61];
        let mut x = [0.0; 3];
        a.fk(&[0.3, -0.5, 0.2, 1.2, 0.1, 1.0, 0.0], &mut x);
        assert!(a.reach_residual(&x, std::slice::from_ref(&home)) < 1e-5);
        assert!(a.reach_residual(&[3.0, 3.0, 3.0], &[home]) > 1.0);
    }

    #[test]
    fn a_tip_that_is_not_in_the_chain_is_an_error() {
        let e = left_arm("right_gripper").unwrap_err();
        assert!(e.contains("right_gripper"), "{e}");
    }
}
