//! The control cycle around the Git-impedance step: modes, faults, the ramp, the stale,
//! restart, period and clock checks, the safety monitor and the limits on commands. Pure:
//! the time is an input, nothing is read, nothing allocates.

mod apply;
mod axis_stability;
pub mod combination;
mod command;
mod control_cycle;
pub mod defaults;
mod gates;
mod io;
mod last_command;
mod limits;
mod mode;
pub mod plant_period;
mod plant_watch;
mod ramp;
mod refused_combination;

pub use combination::{Combination, Unsafe};
pub use command::{Command, GainsChange, Refusal, ResetBlocked, Unsettled, refusal_code};
pub use control_cycle::{
    ControlCycle, CycleConfig, CycleError, CycleStatus, Offer, STOP_DEADLINE_S, STOP_RAMP_S,
    STOP_SILENT_PERIODS,
};
pub use gates::{SETTLE_FORCE_N, SETTLE_S};
pub use io::{
    Actuation, CycleInput, CycleOutput, PlantFlags, PlantSample, Reading, Record, plant_status,
};
pub use limits::CommandLimits;
pub use mode::{Fault, Mode, fault_bits, status_flags};
