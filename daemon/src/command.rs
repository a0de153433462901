//! Commands as the RT thread receives them: already validated, Copy, no allocation.

use nalgebra::Vector3;
use steady_control::{ConcaveSquare, GitConfig, ImpedanceGains};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Status,
    PhriOn,
    PhriOff,
    Hold,
    SetPoint {
        target_m: Vector3<f64>,
        over_s: f64,
    },
    Track(ConcaveSquare),
    LearnOn,
    LearnOff,
    LearnReset,
    LearnLoad(Vector3<f64>),
    SetGains {
        gains: ImpedanceGains,
        git: GitConfig,
    },
    ResetFault,
}

/// A command with the id its reply is matched by.
#[derive(Debug, Clone, Copy)]
pub struct Envelope {
    pub id: u64,
    pub command: Command,
}

/// The RT thread's answer: done, or why not (a static text: the RT thread formats nothing).
#[derive(Debug, Clone, Copy)]
pub struct Reply {
    pub id: u64,
    pub result: Result<(), &'static str>,
}
