//! Chapter 4: learning from demonstrated goals.
//!
//! - [`novelty`]: known or novel, from the five-number summary (§4.2, Eq. 4.4–4.8);
//! - [`strategy`]: the intrinsic / extrinsic state machine (§4.1–4.4);
//! - [`extrinsic`]: the probabilistic extrinsic signal: auxiliary goals and the
//!   goal PMF (§4.3.1, Eq. 4.9–4.12).
//!
//! Depends only on [`crate::support`]; [`crate::goal_babbling`]'s learner
//! holds a [`strategy::Strategy`].

pub mod extrinsic;
pub mod novelty;
pub mod strategy;
