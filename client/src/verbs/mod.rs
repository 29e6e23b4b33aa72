//! One module per verb that talks to the daemon; each checks its counts
//! against the daemon's status before it sends anything.

pub mod bench;
pub mod demo;
pub mod goals;
pub mod home;
pub mod kinematics;
pub mod plot;
pub mod status;
