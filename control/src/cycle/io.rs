//! What one control cycle takes in and gives out.

use super::command::{Command, Refusal};
use super::mode::Mode;
use nalgebra::Vector3;

/// The joint angles as the plant reported them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// Encoder counts, turned into angles by the adopted calibration.
    Counts([i64; 3]),
    /// Exact angles and, optionally, velocities (an ideal simulated sensor).
    Angles {
        q_rad: Vector3<f64>,
        qd_rad_per_s: Option<Vector3<f64>>,
    },
}

/// The plant's bits on the wire (`EncoderSample.status`), defined here once; steady-ipc
/// re-exports them as `encoder_status`.
pub mod plant_status {
    /// No command arrived within the plant's watchdog time: outputs are at zero.
    pub const WATCHDOG_TRIPPED: u32 = 1;
    /// The plant is a simulation (payload and hand commands are accepted).
    pub const SIMULATED: u32 = 2;
    /// The last command was clipped at the DAC's full scale.
    pub const DAC_SATURATED: u32 = 4;
    /// The plant runs lockstep: it advances only on the command answering its sample.
    pub const LOCKSTEP: u32 = 8;
    /// A daemon session has driven this plant since it started. In a new steadyd's first
    /// sample: an earlier steadyd drove the arm (it crashed or was restarted), and the new
    /// one starts faulted until an operator's reset.
    pub const DRIVEN: u32 = 16;
}

/// What the plant says about itself in each sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlantFlags {
    /// It advances only on the command answering its sample.
    pub lockstep: bool,
    pub simulated: bool,
    /// No command reached it within its watchdog time: its outputs are at zero.
    pub watchdog_tripped: bool,
    /// It clipped the last command at the DAC's full scale.
    pub dac_saturated: bool,
    /// A daemon session has driven it since it started: in the first sample a loop
    /// sees, another loop drove the arm before this one.
    pub driven: bool,
}

impl PlantFlags {
    /// From the wire's `plant_status` bits; bits it does not define are ignored.
    pub fn from_bits(bits: u32) -> Self {
        let bit = |b: u32| bits & b != 0;
        Self {
            lockstep: bit(plant_status::LOCKSTEP),
            simulated: bit(plant_status::SIMULATED),
            watchdog_tripped: bit(plant_status::WATCHDOG_TRIPPED),
            dac_saturated: bit(plant_status::DAC_SATURATED),
            driven: bit(plant_status::DRIVEN),
        }
    }

    /// The wire's `plant_status` bits.
    pub fn bits(&self) -> u32 {
        [
            (self.lockstep, plant_status::LOCKSTEP),
            (self.simulated, plant_status::SIMULATED),
            (self.watchdog_tripped, plant_status::WATCHDOG_TRIPPED),
            (self.dac_saturated, plant_status::DAC_SATURATED),
            (self.driven, plant_status::DRIVEN),
        ]
        .iter()
        .filter(|(set, _)| *set)
        .fold(0, |bits, (_, b)| bits | b)
    }

    /// What of it the loop's status flags carry (telemetry, status).
    pub fn status_flags(&self) -> u32 {
        use super::mode::status_flags;
        [
            (self.simulated, status_flags::PLANT_SIMULATED),
            (self.watchdog_tripped, status_flags::PLANT_WATCHDOG_TRIPPED),
            (self.dac_saturated, status_flags::PLANT_DAC_SATURATED),
        ]
        .iter()
        .filter(|(set, _)| *set)
        .fold(0, |bits, (_, b)| bits | b)
    }
}

/// One encoder sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSample {
    /// Counts up by one per sample from 1; a smaller one is a new plant.
    pub seq: u64,
    /// The plant's own clock, for the period check.
    pub plant_time_ns: u64,
    pub reading: Reading,
    pub flags: PlantFlags,
    /// The calibration the counts are in (`Calibration::fingerprint`).
    pub calibration_id: u64,
    /// The seq answered by the last command the plant applied, and how long from that
    /// sample to applying it (the loop's sensor-to-actuator time), ns.
    pub applied_command_seq: u64,
    pub command_latency_ns: i64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleInput {
    /// CLOCK_MONOTONIC of this cycle (the lab: simulated time).
    pub now_ns: i64,
    /// None: no new sample arrived this cycle.
    pub sample: Option<PlantSample>,
    pub command: Option<Command>,
    /// The process is stopping: ramp out and finish.
    pub stop: bool,
}

/// A command for the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// The sample this answers.
    pub answers_seq: u64,
    pub dac_codes: [i32; 3],
    /// The torque commanded, after the safety saturations and the ramp and before the
    /// DAC's quantisation, N m (what an ideal actuator would apply).
    pub tau_nm: Vector3<f64>,
    /// The last command: the loop ends after sending it.
    pub last: bool,
    /// The loop drives the arm (not faulted, ramping out or stopping): a simulated arm
    /// held by hand while its plant was replaced is let go on the first such command.
    pub driving: bool,
}

/// One cycle as it happened: the telemetry record.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Record {
    /// Cycles so far, this one included; stale cycles count.
    pub cycle: u64,
    pub time_ns: i64,
    pub mode: u32,
    pub fault_bits: u32,
    /// `status_flags::*` (the cycle's own; a daemon adds SCHED_FIFO).
    pub flags: u32,
    pub q_rad: Vector3<f64>,
    pub x_m: Vector3<f64>,
    pub x_d_m: Vector3<f64>,
    /// What the amplifiers are told: the torque after DAC quantisation.
    pub tau_nm: Vector3<f64>,
    pub learned_force_n: Vector3<f64>,
    pub payload_estimate_kg: f64,
    /// Reported in this cycle's sample for the previous command (0: no new report).
    pub sensor_to_actuator_ns: i64,
    /// Control steps so far; unlike `cycle`, stale cycles do not count.
    pub control_step: u64,
    /// Each motor winding's rise as a fraction of what its maximum allows (the heat
    /// model's, `thermal`): 0.8 warns, 1 faults.
    pub winding_heat: Vector3<f64>,
    pub stale: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOutput {
    /// What to send the plant this cycle (None: nothing).
    pub actuation: Option<Actuation>,
    /// The answer to this cycle's command.
    pub reply: Option<Result<(), Refusal>>,
    pub record: Record,
    pub mode: Mode,
    /// The loop has ended: nothing more to send.
    pub finished: bool,
}

#[cfg(test)]
mod tests {
    use super::super::mode::status_flags;
    use super::*;

    /// Every combination of the wire's five bits reads back as itself, and each plant
    /// fact the status carries lands on its own status flag.
    #[test]
    fn the_wire_bits_and_the_status_flags_agree() {
        for bits in 0..32 {
            assert_eq!(PlantFlags::from_bits(bits).bits(), bits);
        }
        for (wire, status) in [
            (plant_status::SIMULATED, status_flags::PLANT_SIMULATED),
            (
                plant_status::WATCHDOG_TRIPPED,
                status_flags::PLANT_WATCHDOG_TRIPPED,
            ),
            (
                plant_status::DAC_SATURATED,
                status_flags::PLANT_DAC_SATURATED,
            ),
            (plant_status::LOCKSTEP, 0),
            (plant_status::DRIVEN, 0),
        ] {
            assert_eq!(PlantFlags::from_bits(wire).status_flags(), status);
        }
    }
}
