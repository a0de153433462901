//! Commands as the RT thread receives them: decoded and validated by the service thread,
//! Copy, matched to their replies by id.

pub use steady_control::cycle::{Command, Refusal};

/// A command with the id its reply is matched by.
#[derive(Debug, Clone, Copy)]
pub struct Envelope {
    pub id: u64,
    pub command: Command,
}

/// The cycle's answer, and the cycle it was applied in: the snapshot of that cycle shows
/// its effect.
#[derive(Debug, Clone, Copy)]
pub struct Reply {
    pub id: u64,
    pub result: Result<(), Refusal>,
    pub cycle: u64,
}
