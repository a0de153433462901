//! steady-rig: the steadyctl tools that run a plant and a daemon of their own, as supervised
//! child processes found next to steadyctl: the launcher (`steadyctl up`), the scripted demo,
//! the soak and the timing bench; the supervisor keeps `up`'s pair running. Their run folders hold a recording (steady-record).

pub mod args;
pub mod bench;
pub mod demo;
mod error;
pub mod launcher;
pub mod soak;
pub mod supervisor;

pub use error::{LaunchError, RigError};
