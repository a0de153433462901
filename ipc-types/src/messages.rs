//! The message types. Units are SI unless a name says otherwise; times are nanoseconds of
//! CLOCK_MONOTONIC of the sending process; all integers and floats are native-endian
//! (little-endian on every supported target).

use crate::PROTOCOL_VERSION;
use crate::text::Reason;
use iceoryx2::prelude::*;

/// Plant -> daemon, once per period: what the encoders read.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::EncoderSample")]
#[repr(C)]
pub struct EncoderSample {
    pub protocol_version: u32,
    /// `encoder_status::*` bits.
    pub status: u32,
    /// Counts up by one per sample from 1.
    pub seq: u64,
    /// `answers_seq` of the DacCommand applied before this sample (0: none yet).
    pub applied_command_seq: u64,
    pub plant_time_ns: u64,
    /// Encoder counts of joints 1..3.
    pub counts: [i64; 3],
    /// CLOCK_MONOTONIC when the counts were read and published: the loop's one clock.
    pub publish_time_ns: u64,
    /// Sensor to actuator of the command `applied_command_seq`: this plant's publish of
    /// that sample to its receiving the command, ns (0: none, or not timed).
    pub command_latency_ns: i64,
    /// The fingerprint (`Calibration::fingerprint`) of the calibration `counts` are in:
    /// the `calibration_id` of the PlantInfo this plant published.
    pub calibration_id: u64,
}

pub mod encoder_status {
    //! The plant's status bits, defined where the cycle reads them.
    pub use steady_control::cycle::plant_status::*;
}

/// The plant's status as facts, to and from `encoder_status` bits.
pub use steady_control::cycle::PlantFlags;

/// Daemon -> plant, once per period: DAC codes for the amplifiers.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::DacCommand")]
#[repr(C)]
pub struct DacCommand {
    pub protocol_version: u32,
    /// `dac_flags::*` bits.
    pub flags: u32,
    /// `seq` of the EncoderSample this command was computed from.
    pub answers_seq: u64,
    pub daemon_time_ns: u64,
    /// Signed DAC codes of joints 1..3.
    pub dac: [i32; 3],
    pub reserved: u32,
    /// The sending daemon's session: a random nonzero number it draws at start. A plant
    /// drives its outputs from one session only (docs/ipc.md, "One writer per plant").
    pub session_id: u64,
}

pub mod dac_flags {
    /// Amplifiers enabled; without it the plant outputs zero.
    pub const ENABLE: u32 = 1;
    /// The daemon's last command before it exits: the plant zeroes its outputs and
    /// applies nothing more from that session.
    pub const FINAL: u32 = 2;
    /// The daemon drives the arm (not faulted, ramping out or stopping).
    pub const DRIVING: u32 = 4;
}

/// Daemon -> anyone, every `telemetry_every` cycles.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("steady::Telemetry")]
#[repr(C)]
pub struct Telemetry {
    pub protocol_version: u32,
    /// `Mode` as u32.
    pub mode: u32,
    pub cycle: u64,
    pub time_ns: u64,
    pub q_rad: [f64; 3],
    pub x_m: [f64; 3],
    pub x_d_m: [f64; 3],
    pub tau_nm: [f64; 3],
    pub learned_force_n: [f64; 3],
    pub payload_estimate_kg: f64,
    /// `fault_bits::*`.
    pub fault_bits: u32,
    /// `status_flags::*`.
    pub flags: u32,
    pub wake_latency_ns: i64,
    pub compute_ns: i64,
    /// The plant's publish of a sample to its receiving the command that answers it, as
    /// the plant reported it in this cycle's sample (for the previous command; 0: none).
    pub sensor_to_actuator_ns: i64,
    pub period_ns: i64,
    /// Control steps since start (1 for the first); `cycle` also counts stale cycles.
    pub control_step: u64,
    /// Each motor winding's temperature rise as a fraction of what its maximum allows.
    pub winding_heat: [f64; 3],
}

// The mode, status flags and fault bits are the control cycle's own values.
pub use steady_control::cycle::{Mode, fault_bits, status_flags};

/// Client -> daemon. Build and read it with `DaemonRequest::encode` and `decode`
/// (request.rs), from and into the cycle's `Command`: the one definition of what each
/// kind carries.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::DaemonRequest")]
#[repr(C)]
pub struct DaemonRequest {
    pub protocol_version: u32,
    /// `daemon_request::*`.
    pub kind: u32,
    /// Bit i set: `values[i]` is given. A value not given is "unchanged" or "default",
    /// never a NaN.
    pub given: u32,
    pub reserved: u32,
    /// Arguments, by kind (see docs/ipc.md).
    pub values: [f64; 6],
}

pub mod daemon_request {
    pub const STATUS: u32 = 1;
    pub const PHRI_ON: u32 = 2;
    pub const PHRI_OFF: u32 = 3;
    pub const HOLD: u32 = 4;
    /// values: x, y, z (m), and optionally the transition time (s; not given: a step).
    pub const SET_POINT: u32 = 5;
    /// values: radius (m), period (s).
    pub const TRACK_CONCAVE_SQUARE: u32 = 6;
    pub const LEARN_ON: u32 = 7;
    pub const LEARN_OFF: u32 = 8;
    pub const LEARN_RESET: u32 = 9;
    /// values: u_x, u_y, u_z (N).
    pub const LEARN_LOAD: u32 = 10;
    /// values, each optional (not given: unchanged): km, dm, eta, gamma, t_it.
    pub const SET_GAINS: u32 = 11;
    pub const RESET_FAULT: u32 = 12;
}

/// Daemon -> client: the answer to every request, with the daemon's state after it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("steady::DaemonStatus")]
#[repr(C)]
pub struct DaemonStatus {
    pub protocol_version: u32,
    /// 0: done; otherwise a `result_code::*` saying why it was refused (`reason` in
    /// words); nothing changed.
    pub result: u32,
    pub reason: Reason,
    pub mode: u32,
    pub flags: u32,
    pub fault_bits: u32,
    /// Times a new plant process appeared (its sequence began again).
    pub plant_restarts: u32,
    pub cycle: u64,
    /// Cycles missed since start: a cycle n periods after the previous counts n - 1 (a 2 s
    /// stall at 1 kHz is 1999, not one overrun).
    pub overruns: u64,
    pub stale_samples: u64,
    pub rejected_messages: u64,
    /// Cycle of the last fresh encoder sample, and cycle at which the current fault
    /// latched (0: none).
    pub last_sample_cycle: u64,
    pub fault_cycle: u64,
    pub x_m: [f64; 3],
    pub x_d_m: [f64; 3],
    pub set_point_m: [f64; 3],
    pub learned_force_n: [f64; 3],
    pub payload_estimate_kg: f64,
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
    pub eta: f64,
    pub gamma: f64,
    pub t_it_s: f64,
    /// Wake latency p50, p99, p99.9 and max over the run, ns.
    pub wake_latency_ns: [i64; 4],
    pub compute_ns: [i64; 4],
    /// Why the current fault latched, in words (empty: no fault).
    pub fault_reason: Reason,
    /// The fingerprint of the calibration the loop reads counts with: the plant's, once
    /// adopted (0: none yet).
    pub calibration_id: u64,
    /// Each motor winding's temperature rise as a fraction of what its maximum allows.
    pub winding_heat: [f64; 3],
}

pub const RESULT_OK: u32 = 0;
/// Refused, for a reason without its own code (a plant's refusals, a stats request).
pub const RESULT_REJECTED: u32 = 1;

/// Why a daemon request was refused: `DaemonStatus.result`.
pub mod result_code {
    pub const OK: u32 = 0;
    pub const REJECTED: u32 = super::RESULT_REJECTED;
    /// Another protocol version.
    pub const PROTOCOL: u32 = 2;
    /// An unknown kind, a missing or extra value, a value not finite.
    pub const MALFORMED: u32 = 3;
    /// A set-point or square the arm cannot reach (joint limits, singularity, the
    /// workspace box).
    pub const WORKSPACE: u32 = 4;
    /// The command queue was full.
    pub const BUSY: u32 = 5;
    /// The control loop did not take the command in time.
    pub const NOT_TAKEN: u32 = 6;
    /// The client sent more requests than its limit (the reason says it); nothing done.
    pub const RATE_LIMITED: u32 = 7;
    /// The control cycle's refusals, numbered where the cycle defines them.
    pub use steady_control::cycle::refusal_code::*;
}

/// Client -> plant (simulation events).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::PlantRequest")]
#[repr(C)]
pub struct PlantRequest {
    pub protocol_version: u32,
    /// `plant_request::*`.
    pub kind: u32,
    pub values: [f64; 6],
}

pub mod plant_request {
    pub const STATUS: u32 = 1;
    /// values: mass (kg), the total payload from now on.
    pub const ATTACH_PAYLOAD: u32 = 2;
    pub const DETACH_PAYLOAD: u32 = 3;
    /// values: fx, fy, fz (N), duration (s).
    pub const PUSH: u32 = 4;
    /// values: x, y, z (m), duration (s), stiffness (N/m): a hand that pulls the tool to
    /// the point and lets go.
    pub const GUIDE: u32 = 5;
}

impl PlantRequest {
    pub fn new(kind: u32, values: [f64; 6]) -> Self {
        Self {
            protocol_version: PROTOCOL_VERSION,
            kind,
            values,
        }
    }
}

/// Which plant answers: `PlantStatus::backend`, `PlantInfo::backend`.
pub mod plant_backend {
    /// The simulated PHANTOM.
    pub const SIMULATION: u32 = 1;
    /// A real PHANTOM through a board.
    pub const HARDWARE: u32 = 2;
}

/// The plant's clock: `PlantStatus::clock`, `PlantInfo::clock`.
pub mod plant_clock {
    /// It advances only on the command answering its sample.
    pub const LOCKSTEP: u32 = 1;
    /// It runs on its own period, whatever the commands do.
    pub const FREE: u32 = 2;
}

/// Plant -> anyone, once when its backend is ready, before its first sample, on
/// `{prefix}/plant/info` (history 1: a daemon that subscribes later gets it too): which
/// plant this is and the calibration its counts and codes are in, field by field as
/// `steady_model::Calibration` has them (joints 1..3 in each array). Build it with
/// `PlantInfo::from_calibration`, read it with `PlantInfo::calibration`, which refuses
/// a corrupt one.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::PlantInfo")]
#[repr(C)]
pub struct PlantInfo {
    pub protocol_version: u32,
    /// `plant_backend::*`.
    pub backend: u32,
    /// `plant_clock::*`.
    pub clock: u32,
    /// Signed DAC width: codes run from -(2^(bits-1) - 1) to 2^(bits-1) - 1.
    pub dac_bits: u32,
    /// The plant's period, ns.
    pub period_ns: u64,
    /// `Calibration::fingerprint` of the calibration below; every EncoderSample carries it.
    pub calibration_id: u64,
    /// Counts per motor revolution after quadrature decoding.
    pub counts_per_motor_rev: [f64; 3],
    /// Motor turns per joint turn.
    pub capstan_ratio: [f64; 3],
    /// +1 or -1: sign between joint angle and count, and between joint torque and code.
    pub direction: [i32; 3],
    /// Zero.
    pub reserved: u32,
    /// The count at q = 0.
    pub zero_offset_counts: [i64; 3],
    pub torque_constant_nm_per_a: [f64; 3],
    /// The voltage of the largest code, V.
    pub dac_full_scale_v: f64,
    /// Amplifier transconductance, A/V.
    pub amplifier_a_per_v: f64,
}

/// Plant -> client.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::PlantStatus")]
#[repr(C)]
pub struct PlantStatus {
    pub protocol_version: u32,
    pub result: u32,
    pub reason: Reason,
    /// `plant_backend::*`: SIMULATION or HARDWARE.
    pub backend: u32,
    /// `plant_clock::*`: LOCKSTEP or FREE.
    pub clock: u32,
    pub plant_time_ns: u64,
    pub samples: u64,
    pub commands: u64,
    pub watchdog_trips: u64,
    /// Every message refused: another protocol version, and the two kinds below.
    pub rejected_messages: u64,
    pub payload_kg: f64,
    pub q_rad: [f64; 3],
    pub x_m: [f64; 3],
    /// The daemon session whose commands the plant applies (0: none yet).
    pub session_id: u64,
    /// DacCommands refused for their session: another one than the bound one, session 0,
    /// or the bound one after its FINAL.
    pub session_refusals: u64,
    /// DacCommands refused because they answer a sample this plant never sent.
    pub unsent_seq_refusals: u64,
}

/// Client -> a loop, on `{prefix}/daemon/stats` or `{prefix}/plant/stats`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::StatsRequest")]
#[repr(C)]
pub struct StatsRequest {
    pub protocol_version: u32,
    /// 1: reset the histograms after answering.
    pub reset: u32,
    /// If not empty: a file the daemon writes the histograms to, in HdrHistogram's
    /// interval-log format (NUL-padded UTF-8 path).
    pub hdr_path: Reason,
}

impl StatsRequest {
    pub fn new(reset: bool, hdr_path: Option<&str>) -> Self {
        Self {
            protocol_version: PROTOCOL_VERSION,
            reset: reset as u32,
            hdr_path: Reason::new(hdr_path.unwrap_or("")),
        }
    }
}

/// Percentiles and count of one timing figure, ns.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("steady::Percentiles")]
#[repr(C)]
pub struct Percentiles {
    pub count: u64,
    pub p50: i64,
    pub p90: i64,
    pub p99: i64,
    pub p999: i64,
    pub p9999: i64,
    pub max: i64,
}

/// A loop (the daemon's RT thread or the plant's) -> client: its timing since start or the
/// last reset.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("steady::LoopStats")]
#[repr(C)]
pub struct LoopStats {
    pub protocol_version: u32,
    pub result: u32,
    pub reason: Reason,
    pub cycles: u64,
    /// Cycles missed (deadlines skipped, samples passed over), not events: a wake n
    /// periods late counts n - 1.
    pub overruns: u64,
    /// The daemon: cycles without a new encoder sample; the plant: ticks without a new
    /// DAC command.
    pub stale_cycles: u64,
    /// Cycle records the service thread could not take (its queue was full).
    pub dropped_records: u64,
    pub wake_latency: Percentiles,
    pub compute: Percentiles,
    pub sensor_to_actuator: Percentiles,
    pub period: Percentiles,
    /// The daemon: the controller's step alone; the plant: the simulation's step alone.
    pub step: Percentiles,
    /// The daemon's RT thread since warm-up: calls into the system allocator (the goal is
    /// 0), and allocations its fixed pool served (iceoryx2's per-publish loan); 0 for the
    /// plant.
    pub rt_system_allocations: u64,
    pub rt_pool_allocations: u64,
}

#[cfg(test)]
mod tests {
    use super::result_code::*;

    /// One number, one meaning: the transport's own codes sit below the cycle's, which
    /// come from the cycle itself (`Refusal::code`).
    #[test]
    fn the_transports_codes_and_the_cycles_do_not_collide() {
        let transport = [
            OK,
            REJECTED,
            PROTOCOL,
            MALFORMED,
            WORKSPACE,
            BUSY,
            NOT_TAKEN,
            RATE_LIMITED,
        ];
        let cycle = [
            NO_FAULT,
            FAULT_LATCHED,
            SHUTTING_DOWN,
            PHRI_ALREADY_OFF,
            PHRI_ON,
            RESET_REFUSED,
            PHRI_UNSETTLED,
            OUT_OF_RANGE,
            UNSAFE_COMBINATION,
        ];
        let mut all: Vec<u32> = transport.iter().chain(cycle.iter()).copied().collect();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), transport.len() + cycle.len());
        assert!(transport.iter().all(|c| *c < 10) && cycle.iter().all(|c| *c >= 10));
        let refusal = steady_control::cycle::Refusal::PhriAlreadyOff;
        assert_eq!(refusal.code(), PHRI_ALREADY_OFF);
    }
}
