//! babble's learning library: online inverse-kinematics learning by
//! interest-driven Goal Babbling, with learning from demonstrated goals and
//! several solutions through the Online Associative RBF network. The folders
//! follow the thesis:
//!
//! | thesis | module | what |
//! |---|---|---|
//! | ch. 3, App. .1 | [`goal_babbling`] | the LLM (App. .1, Eq. 1–5), Goal Babbling as a step API (Algorithm 1), goal selection and the interest signals (§3.2–3.3, Eq. 3.1–3.3), the sample weights (Eq. 3.4), OEMR (§3.5) |
//! | ch. 4, App. .2 | [`demos`] | demonstrated goals: novelty (§4.2, Eq. 4.4–4.8), the intrinsic / extrinsic strategy (§4.1–4.4), the extrinsic signal (§4.3.1, Eq. 4.9–4.12) |
//! | ch. 5 | [`oarbf`] | the OARBF (Eq. 5.1–5.5), associative learning over solution branches (§5.2–5.3), the offline ARBF baseline (§5.4) |
//! | App. .4 | [`discovery`] | a whole reachable workspace with branches the learner opens itself, anchored and checked IK |
//! | — | [`support`] | random numbers and seeds, statistics, framing and persistence |
//! | — | [`params`] | [`LearningParams`]: every parameter with its thesis symbol |
//!
//! The main types:
//! - [`GoalBabbling`]: one learner, Algorithm 1 as a step API (ask for the
//!   next command, tell the observation), over an [`Llm`];
//! - [`Selector`] and [`Signal`]: which goal to practise (§3.2–3.3);
//! - [`demos::strategy::Strategy`]: the intrinsic / extrinsic state machine
//!   of chapter 4;
//! - [`discovery::branches::BranchingGb`]: Goal Babbling over a whole
//!   reachable region with solution branches it opens itself;
//! - [`oarbf::associative::AssociativeGb`]: solution branches feeding one
//!   [`oarbf::Oarbf`] (chapter 5).
//!
//! ## Which way the chapters depend
//!
//! ```text
//! support ◀── goal_babbling ──▶ demos        (the learner holds the strategy)
//!                  ▲
//!       oarbf ─────┤               (a branch is a goal_babbling learner)
//!                  │
//!   discovery ─────┴──▶ oarbf      (every branch found feeds one net)
//! ```
//!
//! Chapter 5 and the whole-workspace learner build on chapter 3's learner
//! and never the other way round; chapter 3 knows nothing of the net. The
//! one arrow from chapter 3 to chapter 4 is deliberate: Algorithm 2 (§4.2)
//! is Algorithm 1 with a demonstration step inside its loop. A demonstrated
//! goal is tried *between* two training samples, freezes E_thr, and decides
//! what the next epoch's goal set is, so the strategy has to live where the
//! loop is, and a learner without demos simply never leaves
//! [`demos::strategy::Mode::Intrinsic`]. [`demos`] itself depends only on
//! [`support`] and never on the learner.
//!
//! No IPC, no robot models and no I/O beyond (de)serialization live here;
//! the daemon and the experiment runner wire these parts to a robot.
//! Units: task space in metres, joint space in radians.

pub mod demos;
pub mod discovery;
pub mod goal_babbling;
pub mod oarbf;
pub mod params;
pub mod support;

pub use goal_babbling::learner::{BabbleError, GoalBabbling, Limits, StepOutcome};
pub use goal_babbling::llm::Llm;
pub use goal_babbling::selection::{GoalSelection, Selector, Signal};
pub use params::LearningParams;
