//! Support code used by every chapter: reproducible random numbers and run
//! seeds, result statistics, and saved learners.
//!
//! - [`rng`] and [`seeds`]: the generator and the seed of every run;
//! - [`stats`]: distances, RMSE, quantiles, Welch's test;
//! - [`brief`]: bounded one-line texts for status fields;
//! - [`frame`] and [`persist`]: the checksummed envelope of saved learners;
//! - [`revision`]: which state of a model a copy is.

pub mod brief;
pub mod frame;
pub mod persist;
pub mod revision;
pub mod rng;
pub mod seeds;
pub mod stats;
