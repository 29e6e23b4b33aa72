//! The process-level tests, one module per scenario they prove, in one
//! test binary: one link instead of one per file, and the test harness runs
//! them two at a time (docs/testing.md). One of them:
//! `cargo test -p babble-tests --test process -- babblectl::`.
//!
//! The tests that count work done in a time or measure timing
//! (`ipc_cleanup_race`, `faults`, `realtime`) are binaries of their own
//! beside this one: no test of another file runs beside them.

mod babblectl;
mod baxter_ros;
mod branches;
mod daemon;
mod deploy;
mod durability;
mod estop;
mod experiment;
mod garbage;
mod imports;
mod movements;
mod orphans;
mod python;
mod ros2;
mod safety;
mod service;
mod sim;
mod slurm;
mod stop;
mod sweep;
mod unsettled;
mod urdf_arms;
mod whole_workspace;
