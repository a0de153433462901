//! What a client may ask of the running loop, already decoded and range-checked against
//! the limits, and why the loop may still refuse it (the mode decides the rest).

use super::combination::Unsafe;
use crate::reference::ConcaveSquare;
use nalgebra::Vector3;
use steady_model::validate::InvalidValue;

/// A command as the cycle takes it: Copy, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Status,
    PhriOn,
    PhriOff,
    Hold,
    SetPoint { target_m: Vector3<f64>, over_s: f64 },
    Track(ConcaveSquare),
    LearnOn,
    LearnOff,
    LearnReset,
    LearnLoad(Vector3<f64>),
    SetGains(GainsChange),
    ResetFault,
}

/// New gains and learning parameters; `None` keeps the running value. The change is
/// merged with the running values on the cycle itself, so it never depends on a copy
/// of them that may be a cycle old.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GainsChange {
    pub stiffness_n_per_m: Option<f64>,
    pub damping_n_s_per_m: Option<f64>,
    pub eta: Option<f64>,
    pub gamma: Option<f64>,
    pub t_it_s: Option<f64>,
}

/// Why the cycle refused a command; nothing changed. Displays without allocating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refusal {
    NoFault,
    FaultLatched,
    ShuttingDown,
    PhriAlreadyOff,
    /// pHRI is on and the command would move the reference under the user's hand.
    PhriOn {
        command: &'static str,
    },
    /// The value is out of its range or its limit.
    Invalid(InvalidValue),
    /// Each value may be in range, but together they would fault the arm or hold it
    /// badly (cycle::combination).
    Unsafe(Unsafe),
}

impl Refusal {
    /// A stable number per kind, for the wire (0 is "done").
    pub fn code(&self) -> u32 {
        match self {
            Self::NoFault => 10,
            Self::FaultLatched => 11,
            Self::ShuttingDown => 12,
            Self::PhriAlreadyOff => 13,
            Self::PhriOn { .. } => 14,
            Self::Invalid(_) => 20,
            Self::Unsafe(_) => 21,
        }
    }
}

impl From<Unsafe> for Refusal {
    fn from(e: Unsafe) -> Self {
        Self::Unsafe(e)
    }
}

impl From<InvalidValue> for Refusal {
    fn from(e: InvalidValue) -> Self {
        Self::Invalid(e)
    }
}

impl core::fmt::Display for Refusal {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NoFault => write!(f, "there is no fault to reset"),
            Self::FaultLatched => write!(f, "a fault is latched: reset it first"),
            Self::ShuttingDown => write!(f, "the daemon is shutting down"),
            Self::PhriAlreadyOff => write!(f, "pHRI is already off"),
            Self::PhriOn { command } => {
                write!(f, "pHRI is on: switch it off before {command}")
            }
            Self::Invalid(e) => e.fmt(f),
            Self::Unsafe(e) => e.fmt(f),
        }
    }
}
