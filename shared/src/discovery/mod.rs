//! A whole reachable workspace (the combination sketched in the thesis's
//! Appendix .4): solution branches the learner opens itself, IK anchored on
//! what the arm observed and checked against it.
//!
//! - [`branches`]: [`branches::BranchingGb`], the branch set, its goals, the
//!   opening rule, snapshot return and damping, the reach report;
//! - [`anchors`]: IK anchored on the nearest observed sample;
//! - [`forward_check`]: answers checked by a local forward model, its
//!   neighbours found by a k-d tree ([`knn`]);
//! - [`posture_memory`] and [`cells`]: the observed postures by place.
//!
//! Builds on [`crate::goal_babbling`] (each branch is a learner) and
//! [`crate::oarbf`] (every branch found feeds one net).

pub mod anchors;
pub mod branches;
pub mod cells;
pub mod forward_check;
pub mod knn;
pub mod posture_memory;
