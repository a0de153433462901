//! What the control cycle is doing, why it stopped, and the flags it reports: the values
//! the wire protocol carries as u32 (steady_ipc re-exports them).

use crate::safety::SafetyFault;

/// What the loop is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Mode {
    /// Waiting for the first encoder sample.
    Waiting = 0,
    /// The start-up interpolation (12) is running.
    Starting = 1,
    Holding = 2,
    Tracking = 3,
    /// pHRI on: the user moves the tool.
    Interaction = 4,
    /// A fault latched: torque ramped to zero.
    Fault = 5,
    ShuttingDown = 6,
}

impl Mode {
    pub fn from_u32(v: u32) -> Option<Self> {
        Some(match v {
            0 => Self::Waiting,
            1 => Self::Starting,
            2 => Self::Holding,
            3 => Self::Tracking,
            4 => Self::Interaction,
            5 => Self::Fault,
            6 => Self::ShuttingDown,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Waiting => "waiting",
            Self::Starting => "starting",
            Self::Holding => "holding",
            Self::Tracking => "tracking",
            Self::Interaction => "interaction",
            Self::Fault => "fault",
            Self::ShuttingDown => "shutting-down",
        }
    }
}

pub mod status_flags {
    pub const PHRI_ENABLED: u32 = 1;
    pub const LEARNING_ENABLED: u32 = 2;
    pub const LOCKSTEP: u32 = 4;
    /// Set by the daemon: its RT thread runs SCHED_FIFO.
    pub const SCHED_FIFO: u32 = 8;
    /// The plant says it is a simulation.
    pub const PLANT_SIMULATED: u32 = 16;
    /// Telemetry (black box) only: this cycle had no new sample; the pose and torque
    /// fields are the last known.
    pub const STALE_CYCLE: u32 = 32;
    /// The plant's watchdog tripped (no command in time): its outputs are at zero.
    pub const PLANT_WATCHDOG_TRIPPED: u32 = 64;
    /// The plant clipped the last command at the DAC's full scale.
    pub const PLANT_DAC_SATURATED: u32 = 128;
    /// Set by the daemon: its memory is locked (mlockall), so the loop never page-faults.
    pub const MEMORY_LOCKED: u32 = 256;
    /// Holding, and the hold settled for the last `SETTLE_S` (the spring carries at most
    /// `SETTLE_FORCE_N`): what pHRI waits for, and where a hold error means something.
    pub const HOLD_SETTLED: u32 = 512;
    /// A motor's winding is past 80 % of its allowed rise: the tool can be held a while
    /// longer, not for ever (the fault comes at 100 %).
    pub const MOTOR_WARM: u32 = 1024;
}

pub mod fault_bits {
    /// No encoder sample for longer than the stale timeout.
    pub const STALE_SAMPLES: u32 = 1;
    /// A measurement or a computed torque was NaN or infinite.
    pub const NON_FINITE: u32 = 2;
    /// The plant's calibration is not the one the loop adopted.
    pub const CALIBRATION: u32 = 4;
    /// A motor's winding reached its maximum temperature (the heat model's).
    pub const MOTOR_HOT: u32 = 8;
    /// The Cartesian force the law asked for exceeded its limit.
    pub const FORCE: u32 = 16;
    /// The end effector left the workspace box.
    pub const WORKSPACE: u32 = 32;
    /// The end effector moved faster than the speed limit.
    pub const SPEED: u32 = 64;
    /// The learned term exceeded its bound.
    pub const LEARNED_FORCE: u32 = 128;
    /// The plant's sample sequence began again: a new plant process.
    pub const PLANT_RESTARTED: u32 = 256;
    /// The plant's samples come on another period, or another clock, than the controller's.
    pub const PLANT_PERIOD: u32 = 512;
    /// The loop itself did not run for longer than the stale timeout (steadyd stopped or
    /// starved): the arm was not driven meanwhile.
    pub const DAEMON_STALLED: u32 = 1024;
    /// The first sample came from a plant an earlier daemon drove: this daemon restarted
    /// (after a crash the arm fell, and may be in someone's hands), so it waits for reset.
    pub const DAEMON_RESTARTED: u32 = 2048;

    pub fn describe(bits: u32) -> Vec<&'static str> {
        [
            (STALE_SAMPLES, "encoder samples stale"),
            (NON_FINITE, "non-finite value"),
            (CALIBRATION, "plant calibration mismatch"),
            (MOTOR_HOT, "motor winding at its maximum temperature"),
            (FORCE, "Cartesian force limit"),
            (WORKSPACE, "outside the workspace box"),
            (SPEED, "speed limit"),
            (LEARNED_FORCE, "learned force bound"),
            (PLANT_RESTARTED, "plant restarted"),
            (PLANT_PERIOD, "plant period is not the controller's"),
            (DAEMON_STALLED, "daemon stalled"),
            (DAEMON_RESTARTED, "daemon restarted"),
        ]
        .into_iter()
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, text)| text)
        .collect()
    }
}

/// Why a fault latched. Displays without allocating, so the RT thread can write it into
/// a fixed buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    Stale {
        silent_ns: i64,
        timeout_ns: i64,
    },
    Safety(SafetyFault),
    PlantRestarted,
    PlantPeriod {
        plant_period_ns: f64,
        period_ns: i64,
    },
    /// The plant runs lockstep (true) or free (false), the loop the other way.
    PlantClock {
        plant_lockstep: bool,
    },
    /// The plant's samples are in a calibration other than the adopted one.
    Calibration {
        plant_id: u64,
        adopted_id: u64,
    },
    /// This cycle started `gap_ns` after the previous one, more than `limit_ns`.
    DaemonStalled {
        gap_ns: i64,
        limit_ns: i64,
    },
    /// The plant's first sample said an earlier daemon drove it.
    DaemonRestarted,
}

impl Fault {
    pub fn bit(&self) -> u32 {
        use fault_bits::*;
        match self {
            Self::Stale { .. } => STALE_SAMPLES,
            Self::Safety(s) => match s {
                SafetyFault::NonFinite => NON_FINITE,
                SafetyFault::MotorHot { .. } => MOTOR_HOT,
                SafetyFault::Force { .. } => FORCE,
                SafetyFault::Workspace { .. } => WORKSPACE,
                SafetyFault::Speed { .. } => SPEED,
                SafetyFault::LearnedForce { .. } => LEARNED_FORCE,
            },
            Self::PlantRestarted => PLANT_RESTARTED,
            Self::PlantPeriod { .. } | Self::PlantClock { .. } => PLANT_PERIOD,
            Self::Calibration { .. } => CALIBRATION,
            Self::DaemonStalled { .. } => DAEMON_STALLED,
            Self::DaemonRestarted => DAEMON_RESTARTED,
        }
    }
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::Stale {
                silent_ns,
                timeout_ns,
            } => write!(
                f,
                "no encoder sample for {:.1} ms (stale_timeout_ms = {})",
                silent_ns as f64 / 1e6,
                timeout_ns as f64 / 1e6
            ),
            Self::Safety(s) => s.fmt(f),
            Self::PlantRestarted => {
                write!(f, "the plant restarted: its sample sequence began again")
            }
            Self::DaemonRestarted => write!(
                f,
                "steadyd restarted: an earlier one drove this arm, which fell; it stays unpowered until an operator's reset"
            ),
            Self::PlantPeriod {
                plant_period_ns,
                period_ns,
            } => write!(
                f,
                "the plant samples every {:.0} us, the controller runs every {} us: velocities would be wrong",
                plant_period_ns / 1e3,
                period_ns / 1000
            ),
            Self::PlantClock { plant_lockstep } => write!(
                f,
                "{}: start both with the same --clock",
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
                "the plant's samples are in calibration {plant_id:#018x}, the loop adopted {adopted_id:#018x}"
            ),
            Self::DaemonStalled { gap_ns, limit_ns } => write!(
                f,
                "daemon stalled for {:.1} ms between two cycles (limit {:.0} ms): the arm was not driven",
                gap_ns as f64 / 1e6,
                limit_ns as f64 / 1e6
            ),
        }
    }
}
