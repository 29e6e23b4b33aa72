//! babble-sim: robot models (kinematics only) and the offline experiment
//! runner. The learning itself lives in the `babble` crate.

pub mod assoc;
pub mod baxter;
pub mod demos;
pub mod experiment;
pub mod planar;
pub mod robot;
pub mod scenario;
pub mod serve;
