//! steady's cycle as ROS 2's standard messages, in CDR with their RIHS01 type hashes: one
//! definition for the rmw_zenoh bridge (steady-remote's `ros2`) and for recordings that
//! `ros2 bag` reads. No ROS installation is needed to build or use it (docs/ros2.md).

mod error;
pub mod messages;

pub use error::Ros2Error;
pub use messages::RosType;
