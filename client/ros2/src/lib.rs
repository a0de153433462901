//! steady's cycle as ROS 2's standard messages, in CDR with their RIHS01 type hashes and
//! their .msg definitions: one definition for the rmw_zenoh bridge (steady-remote's
//! `ros2`) and for recordings that `ros2 bag` reads (`bag`). No ROS installation is needed
//! to build or use it (docs/ros2.md).

pub mod attachment;
pub mod bag;
pub mod definitions;
mod error;
pub mod messages;
pub mod services;
pub mod topics;

pub use bag::Bag;
pub use error::Ros2Error;
pub use messages::RosType;
pub use topics::check_namespace;
