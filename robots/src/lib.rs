//! babble-robots: the robots babble knows and the scenario files that
//! describe one experiment on them.
//!
//! - [`robot::Robot`]: a kinematic model (forward kinematics, joint and
//!   velocity limits, reach); [`planar::PlanarArm`] and
//!   [`baxter::BaxterArm`] are the kinds.
//! - [`scenario::Scenario`]: a validated scenario file (robot, goal sets,
//!   learning parameters, demonstrations, solution branches).
//!
//! The daemon, the simulator and the robot adapters all read robots and
//! scenarios from here; nothing here does IPC or learning.
//! Units: metres in task space, radians in joint space.

pub mod baxter;
pub mod planar;
pub mod robot;
pub mod scenario;

pub use robot::Robot;
pub use scenario::{Scenario, ScenarioError};
