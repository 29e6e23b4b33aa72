//! babble's learning library: online inverse-kinematics learning by
//! interest-driven Goal Babbling (thesis chapter 3 and Appendix .1), with
//! learning from demonstrated goals (chapter 4, Appendix .2) and several
//! solutions through the Online Associative RBF network (chapter 5).
//!
//! The main types:
//! - [`GoalBabbling`]: one learner, Algorithm 1 as a step API (ask for the
//!   next command, tell the observation), over an [`Llm`];
//! - [`Selector`] and [`Signal`]: which goal to practise (§3.2–3.3);
//! - [`strategy::Strategy`]: the intrinsic / extrinsic state machine of
//!   chapter 4, with [`novelty`] and [`extrinsic`];
//! - [`branches::BranchingGb`]: Goal Babbling over a whole reachable
//!   region with solution branches it opens itself;
//! - [`associative::AssociativeGb`]: solution branches feeding one
//!   [`oarbf::Oarbf`] (chapter 5);
//! - [`LearningParams`]: every parameter, with its thesis symbol;
//! - [`seeds`], [`rng`], [`persist`], [`stats`]: reproducible runs, saved
//!   learners, result statistics.
//!
//! No IPC, no robot models and no I/O beyond (de)serialization live here;
//! the daemon and the experiment runner wire these parts to a robot.
//! Units: task space in metres, joint space in radians.

pub mod anchors;
pub mod arbf;
pub mod associative;
pub mod babbling;
pub mod branches;
pub mod cells;
pub mod extrinsic;
pub mod forward_check;
pub mod frame;
pub mod grid;
pub mod interest;
pub mod llm;
pub mod noise;
pub mod novelty;
pub mod oarbf;
pub mod params;
pub mod path;
pub mod persist;
pub mod posture_memory;
pub mod rng;
pub mod seeds;
pub mod selection;
pub mod stats;
pub mod strategy;
pub mod weights;

pub use babbling::{BabbleError, GoalBabbling, Limits, StepOutcome};
pub use llm::Llm;
pub use params::LearningParams;
pub use selection::{GoalSelection, Selector, Signal};
