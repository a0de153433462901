//! What a client may ask of the running loop, already decoded and range-checked against
//! the limits, and why the loop may still refuse it (the mode decides the rest).

use super::combination::Unsafe;
use nalgebra::Vector3;
use steady_model::validate::InvalidValue;

/// A command as a client sends it and the cycle takes it: Copy, no allocation. The wire
/// (`steady_ipc::DaemonRequest`) encodes and decodes exactly this type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    Status,
    PhriOn,
    PhriOff,
    Hold,
    /// `over_s` None (or 0): a step to the target.
    SetPoint {
        target_m: Vector3<f64>,
        over_s: Option<f64>,
    },
    /// The concave square of (33) about the origin.
    Track {
        radius_m: f64,
        period_s: f64,
    },
    LearnOn,
    LearnOff,
    LearnReset,
    LearnLoad(Vector3<f64>),
    SetGains(GainsChange),
    ResetFault,
}

impl Command {
    /// The name a refusal and the wire use for it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Status => "status",
            Self::PhriOn => "phri_on",
            Self::PhriOff => "phri_off",
            Self::Hold => "hold",
            Self::SetPoint { .. } => "set_point",
            Self::Track { .. } => "track",
            Self::LearnOn => "learn_on",
            Self::LearnOff => "learn_off",
            Self::LearnReset => "learn_reset",
            Self::LearnLoad(_) => "learn_load",
            Self::SetGains(_) => "set_gains",
            Self::ResetFault => "reset_fault",
        }
    }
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
    /// A reset while what faulted the arm is still there: it would latch again at once.
    ResetBlocked(ResetBlocked),
    /// pHRI only from a settled hold: the learned force must carry the load as it is now.
    PhriUnsettled(Unsettled),
    /// Each value may be in range, but together they would fault the arm or hold it
    /// badly (cycle::combination).
    Unsafe(Unsafe),
}

/// What still holds at a reset that would fault the arm again at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ResetBlocked {
    /// No sample for at least the stale timeout.
    PlantSilent { silent_ns: i64 },
    /// The last measured pose, axis 0, 1, 2 = x, y, z.
    OutsideBox { axis: usize, x_m: f64 },
    /// The arm moves faster than the speed limit (it is falling or being thrown).
    Moving {
        speed_m_per_s: f64,
        limit_m_per_s: f64,
    },
    /// The same plant, still on another period than the controller's.
    PlantPeriod {
        plant_period_ns: f64,
        period_ns: i64,
    },
    /// The plant runs lockstep (true) or free (false), the loop the other way.
    PlantClock { plant_lockstep: bool },
    /// The last sample was in a calibration the loop has not adopted.
    Calibration { plant_id: u64, adopted_id: u64 },
    /// The last measurement or pose was NaN or infinite.
    NonFinite,
    /// Joint `joint`'s motor winding is still at `winding_c`, above the warning level:
    /// powered again now, it would fault again at once.
    MotorHot {
        joint: usize,
        winding_c: f64,
        warn_c: f64,
    },
}

/// Why the hold is not settled enough to let go of it for pHRI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unsettled {
    /// Not holding (starting, tracking): `mode` is the loop's.
    NotHolding { mode: super::mode::Mode },
    /// The spring still carries `force_n` of the load, or did within the last `settle_s`;
    /// at most `max_force_n` is let go.
    Spring {
        force_n: f64,
        max_force_n: f64,
        settle_s: f64,
    },
}

/// The wire's numbers for the cycle's refusals (`DaemonStatus.result`): defined here
/// once, re-exported by steady-ipc's `result_code` beside the transport's own (0-9).
pub mod refusal_code {
    pub const NO_FAULT: u32 = 10;
    pub const FAULT_LATCHED: u32 = 11;
    pub const SHUTTING_DOWN: u32 = 12;
    pub const PHRI_ALREADY_OFF: u32 = 13;
    pub const PHRI_ON: u32 = 14;
    /// A reset while the fault's cause is still there (the plant silent, the arm outside
    /// the box, ...): it would latch again at once; the reason says what to do first.
    pub const RESET_REFUSED: u32 = 15;
    /// pHRI on refused: not holding, or the hold has not settled (the learned force does
    /// not carry the load yet).
    pub const PHRI_UNSETTLED: u32 = 16;
    /// A value outside its range or its `[limits]`.
    pub const OUT_OF_RANGE: u32 = 20;
    /// Values each in range that together would fault the arm or hold it badly: a
    /// set-point outside the workspace box, a move too fast for the speed or force
    /// limit, gains the held arm is not stable or damped with, learning that diverges.
    pub const UNSAFE_COMBINATION: u32 = 21;
}

impl Refusal {
    /// A stable number per kind, for the wire (0 is "done").
    pub fn code(&self) -> u32 {
        use refusal_code::*;
        match self {
            Self::NoFault => NO_FAULT,
            Self::FaultLatched => FAULT_LATCHED,
            Self::ShuttingDown => SHUTTING_DOWN,
            Self::PhriAlreadyOff => PHRI_ALREADY_OFF,
            Self::PhriOn { .. } => PHRI_ON,
            Self::ResetBlocked(_) => RESET_REFUSED,
            Self::PhriUnsettled(_) => PHRI_UNSETTLED,
            Self::Invalid(_) => OUT_OF_RANGE,
            Self::Unsafe(_) => UNSAFE_COMBINATION,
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
            Self::ResetBlocked(b) => b.fmt(f),
            Self::PhriUnsettled(u) => u.fmt(f),
            Self::Unsafe(e) => e.fmt(f),
        }
    }
}

impl core::fmt::Display for ResetBlocked {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        const AXES: [char; 3] = ['x', 'y', 'z'];
        match *self {
            Self::PlantSilent { silent_ns } => write!(
                f,
                "the plant has sent no sample for {:.0} ms: start it, then reset",
                silent_ns as f64 / 1e6
            ),
            Self::OutsideBox { axis, x_m } => write!(
                f,
                "the arm is at {} = {:.0} mm, outside the workspace box: move it inside, then reset",
                AXES[axis.min(2)],
                x_m * 1e3
            ),
            Self::Moving {
                speed_m_per_s,
                limit_m_per_s,
            } => write!(
                f,
                "the arm moves at {speed_m_per_s:.2} m/s, above the {limit_m_per_s} m/s limit: hold it still, then reset"
            ),
            Self::PlantPeriod {
                plant_period_ns,
                period_ns,
            } => write!(
                f,
                "the plant still samples every {:.0} us, the controller every {} us: start a plant on its period, then reset",
                plant_period_ns / 1e3,
                period_ns / 1000
            ),
            Self::PlantClock { plant_lockstep } => write!(
                f,
                "{}: start both with the same --clock, then reset",
                if plant_lockstep {
                    "the plant runs lockstep and steadyd free"
                } else {
                    "the plant runs free and steadyd lockstep"
                }
            ),
            Self::Calibration {
                plant_id,
                adopted_id,
            } => write!(
                f,
                "the samples are in calibration {plant_id:#x}, the loop's is {adopted_id:#x}: reset once the plant's is adopted"
            ),
            Self::NonFinite => write!(
                f,
                "the last measurement was not finite: check the encoders, then reset"
            ),
            Self::MotorHot {
                joint,
                winding_c,
                warn_c,
            } => write!(
                f,
                "joint {} motor winding at {winding_c:.0} degC: reset once it has cooled below {warn_c:.0} degC",
                joint + 1
            ),
        }
    }
}

impl core::fmt::Display for Unsettled {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::NotHolding { mode } => write!(
                f,
                "pHRI starts only from a settled hold, the loop is {}: hold, then switch pHRI on",
                mode.name()
            ),
            Self::Spring {
                force_n,
                max_force_n,
                settle_s,
            } => write!(
                f,
                "the hold has not settled ({force_n:.3} N on the spring; at most {max_force_n} N for {settle_s} s): let Git learn the tool"
            ),
        }
    }
}
