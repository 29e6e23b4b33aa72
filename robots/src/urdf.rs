//! Serial chains from URDF files, parsed with the `urdf-rs` crate. Only
//! what a position-only learner needs is taken: the joints from a base
//! link to a tip link, their origins, axes and limits. Everything that
//! would make the model half-understood is an error that names the joint
//! or link: a missing link, no chain from base to tip, a loop, a missing
//! limit, a zero or non-finite axis, a mimic joint, a joint type other
//! than revolute, continuous, prismatic or fixed.

use crate::chain::{origin, Chain, Joint, Motion};
use nalgebra::{Isometry3, Unit, Vector3};
use std::collections::HashSet;
use std::f64::consts::PI;
use thiserror::Error;
use urdf_rs::JointType;

/// A URDF that cannot become a chain; `path` names the file.
#[derive(Debug, Error)]
#[error("URDF {path}: {problem}")]
pub struct UrdfError {
    pub path: String,
    pub problem: Problem,
}

#[derive(Debug, Error, PartialEq)]
pub enum Problem {
    #[error("cannot read it: {0}")]
    Read(String),
    #[error("not a URDF that urdf-rs can parse: {0}")]
    Parse(String),
    #[error("no link named '{link}' (the {role}); its links are {known}")]
    NoLink {
        link: String,
        role: &'static str,
        known: String,
    },
    #[error("no chain from '{base}' to '{tip}': walking up from the tip ends at '{ends}', the child of no joint")]
    NoChain {
        base: String,
        tip: String,
        ends: String,
    },
    #[error("link '{link}' is the child of two joints ('{first}' and '{second}'): the joints form a loop, not a tree")]
    TwoParents {
        link: String,
        first: String,
        second: String,
    },
    #[error("the joints above '{link}' form a loop")]
    Loop { link: String },
    #[error("joint '{joint}' ({kind}) has no usable <limit>: lower {lower}, upper {upper} (needs finite lower < upper; continuous joints need none)")]
    Limit {
        joint: String,
        kind: &'static str,
        lower: f64,
        upper: f64,
    },
    #[error("joint '{joint}': its axis {axis:?} is not a finite, non-zero vector")]
    Axis { joint: String, axis: [f64; 3] },
    #[error("joint '{joint}': its origin has a non-finite value (xyz {xyz:?}, rpy {rpy:?})")]
    Origin {
        joint: String,
        xyz: [f64; 3],
        rpy: [f64; 3],
    },
    #[error("joint '{joint}' mimics '{other}': mimic joints are not supported (babble would have to command both); fix the joint or pick a tip before it")]
    Mimic { joint: String, other: String },
    #[error("joint '{joint}' is {kind}: only revolute, continuous, prismatic and fixed joints are supported")]
    Unsupported { joint: String, kind: &'static str },
    #[error("joint '{joint}': velocity limit {velocity} is not a finite number >= 0")]
    Velocity { joint: String, velocity: f64 },
    #[error("no actuated joint between '{base}' and '{tip}'")]
    NoJoints { base: String, tip: String },
}

fn kind_name(k: &JointType) -> &'static str {
    match k {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

/// Reads the chain from `base` to `tip` of the URDF file at `path`.
pub fn load(path: &std::path::Path, base: &str, tip: &str) -> Result<Chain, UrdfError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| UrdfError {
        path: p.clone(),
        problem: Problem::Read(e.to_string()),
    })?;
    parse(&text, base, tip).map_err(|problem| UrdfError { path: p, problem })
}

/// The chain from `base` to `tip` of a URDF document. Velocity limits
/// missing from the file are 0 (the scenario must then give them).
pub fn parse(text: &str, base: &str, tip: &str) -> Result<Chain, Problem> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| Problem::Parse(e.to_string()))?;
    let names: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    for (link, role) in [(base, "base"), (tip, "tip")] {
        if !names.contains(link) {
            let mut known: Vec<&str> = names.iter().copied().collect();
            known.sort_unstable();
            return Err(Problem::NoLink {
                link: link.into(),
                role,
                known: known.join(", "),
            });
        }
    }
    // Each link has at most one parent joint.
    let mut parent_of = std::collections::HashMap::new();
    for j in &robot.joints {
        if let Some(first) = parent_of.insert(j.child.link.as_str(), j) {
            return Err(Problem::TwoParents {
                link: j.child.link.clone(),
                first: first.name.clone(),
                second: j.name.clone(),
            });
        }
    }
    // Walk up from the tip.
    let mut path = Vec::new();
    let mut seen = HashSet::new();
    let mut at = tip;
    while at != base {
        if !seen.insert(at) {
            return Err(Problem::Loop { link: at.into() });
        }
        let Some(j) = parent_of.get(at) else {
            return Err(Problem::NoChain {
                base: base.into(),
                tip: tip.into(),
                ends: at.into(),
            });
        };
        path.push(*j);
        at = j.parent.link.as_str();
    }
    path.reverse();
    let mut joints = Vec::new();
    let (mut limits, mut velocity) = (Vec::new(), Vec::new());
    let mut pending = Isometry3::identity();
    for j in path {
        let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
        if !xyz.iter().chain(&rpy).all(|v| v.is_finite()) {
            return Err(Problem::Origin {
                joint: j.name.clone(),
                xyz,
                rpy,
            });
        }
        let o = origin(xyz, rpy);
        let kind = kind_name(&j.joint_type);
        let motion = match j.joint_type {
            JointType::Fixed => {
                pending *= o;
                continue;
            }
            JointType::Revolute | JointType::Continuous | JointType::Prismatic => {
                let a = j.axis.xyz.0;
                let v = Vector3::new(a[0], a[1], a[2]);
                if !a.iter().all(|c| c.is_finite()) || v.norm() < 1e-12 {
                    return Err(Problem::Axis {
                        joint: j.name.clone(),
                        axis: a,
                    });
                }
                let axis = Unit::new_normalize(v);
                if j.joint_type == JointType::Prismatic {
                    Motion::Slide(axis)
                } else {
                    Motion::Rotate(axis)
                }
            }
            _ => {
                return Err(Problem::Unsupported {
                    joint: j.name.clone(),
                    kind,
                })
            }
        };
        if let Some(m) = &j.mimic {
            return Err(Problem::Mimic {
                joint: j.name.clone(),
                other: m.joint.clone(),
            });
        }
        let l = &j.limit;
        let range = if j.joint_type == JointType::Continuous {
            [-PI, PI]
        } else {
            if !(l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper) {
                return Err(Problem::Limit {
                    joint: j.name.clone(),
                    kind,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
            [l.lower, l.upper]
        };
        if !(l.velocity.is_finite() && l.velocity >= 0.0) {
            return Err(Problem::Velocity {
                joint: j.name.clone(),
                velocity: l.velocity,
            });
        }
        joints.push(Joint {
            name: j.name.clone(),
            origin: pending * o,
            motion,
        });
        pending = Isometry3::identity();
        limits.push(range);
        velocity.push(l.velocity);
    }
    if joints.is_empty() {
        return Err(Problem::NoJoints {
            base: base.into(),
            tip: tip.into(),
        });
    }
    Ok(Chain {
        base: base.into(),
        tip: tip.into(),
        joints,
        tip_origin: pending,
        limits,
        velocity,
    })
}

#[cfg(test)]
mod tests;
