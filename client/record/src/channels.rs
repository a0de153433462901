//! The recording's channels: one serde type per channel, its JSON Schema derived from the
//! same type, so what is written and what is described cannot drift apart. Pose and joint
//! channels use Foxglove's own schema names, which its 3D and plot panels know.

use schemars::JsonSchema;
use serde::Serialize;
use steady_ipc::{Mode, Telemetry, fault_bits, status_flags};

/// The frame the Cartesian channels are in: the PHANTOM's base frame of the model.
pub const FRAME_ID: &str = "phantom_base";
pub const JOINT_NAMES: [&str; 3] = ["joint_1", "joint_2", "joint_3"];

/// Every channel: topic and schema name, in the order they are created.
pub const TOPICS: [(&str, &str); 8] = [
    (JOINT_STATES, "foxglove.JointStates"),
    (POSE, "foxglove.PoseInFrame"),
    (SET_POINT, "foxglove.PoseInFrame"),
    (TORQUE, "steady.Torque"),
    (LEARNING, "steady.Learning"),
    (TIMING, "steady.Timing"),
    (MODE, "steady.Mode"),
    (FAULT, "steady.Fault"),
];
pub const JOINT_STATES: &str = "/joint_states";
pub const POSE: &str = "/pose";
pub const SET_POINT: &str = "/set_point";
pub const TORQUE: &str = "/torque";
pub const LEARNING: &str = "/learning";
pub const TIMING: &str = "/timing";
pub const MODE: &str = "/mode";
pub const FAULT: &str = "/fault";

#[derive(Serialize, JsonSchema, Clone, Copy, Debug, PartialEq)]
pub struct Timestamp {
    pub sec: u32,
    pub nsec: u32,
}

impl Timestamp {
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Serialize, JsonSchema)]
pub struct JointState {
    pub name: &'static str,
    /// rad.
    pub position: f64,
    /// N m: the commanded torque after DAC quantisation.
    pub effort: f64,
}

/// foxglove.JointStates: measured joint angles and commanded torques.
#[derive(Serialize, JsonSchema)]
pub struct JointStates {
    pub timestamp: Timestamp,
    pub joints: [JointState; 3],
}

#[derive(Serialize, JsonSchema)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Serialize, JsonSchema)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

#[derive(Serialize, JsonSchema)]
pub struct Pose {
    /// m.
    pub position: Vector3,
    /// Identity: the 3-DOF arm positions the tool, it does not orient it.
    pub orientation: Quaternion,
}

/// foxglove.PoseInFrame: the measured tool position (/pose) or the reference (/set_point).
#[derive(Serialize, JsonSchema)]
pub struct PoseInFrame {
    pub timestamp: Timestamp,
    pub frame_id: &'static str,
    pub pose: Pose,
}

/// steady.Torque: the joint torques sent, after DAC quantisation.
#[derive(Serialize, JsonSchema)]
pub struct Torque {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub tau_nm: [f64; 3],
}

/// steady.Learning: the Git term and what it says the tool weighs.
#[derive(Serialize, JsonSchema)]
pub struct Learning {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub learned_force_n: [f64; 3],
    pub payload_estimate_kg: f64,
}

/// steady.Timing: the cycle's own figures. A stale cycle had no new encoder sample: the
/// other channels repeat the last measured values for it.
#[derive(Serialize, JsonSchema)]
pub struct Timing {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub control_step: u64,
    pub stale: bool,
    pub wake_latency_ns: i64,
    pub compute_ns: i64,
    /// The plant's publish of a sample to its receiving the command that answers it, as
    /// reported in this cycle's sample; null on cycles that brought no new report.
    pub sensor_to_actuator_ns: Option<i64>,
    pub period_ns: i64,
}

/// steady.Mode: written when the mode or a switch changes.
#[derive(Serialize, JsonSchema)]
pub struct ModeChange {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub mode: String,
    pub phri_enabled: bool,
    pub learning_enabled: bool,
    pub lockstep: bool,
    pub sched_fifo: bool,
    /// The plant's own bits, as its last sample said them.
    pub plant_simulated: bool,
    pub plant_watchdog_tripped: bool,
    pub plant_dac_saturated: bool,
}

/// steady.Fault: written when the latched fault bits change (0 when a reset cleared them).
#[derive(Serialize, JsonSchema)]
pub struct Fault {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub fault_bits: u32,
    /// The bits in words, separated by "; ".
    pub faults: String,
    /// The daemon's sentence with the value that tripped, as its status gave it.
    pub reason: String,
}

/// The JSON Schema of a channel's type.
pub fn schema_of<T: JsonSchema>() -> Vec<u8> {
    serde_json::to_vec(&schemars::schema_for!(T)).unwrap_or_default()
}

/// The channel's schema by schema name (see `TOPICS`).
pub fn schema_for_name(name: &str) -> Vec<u8> {
    match name {
        "foxglove.JointStates" => schema_of::<JointStates>(),
        "foxglove.PoseInFrame" => schema_of::<PoseInFrame>(),
        "steady.Torque" => schema_of::<Torque>(),
        "steady.Learning" => schema_of::<Learning>(),
        "steady.Timing" => schema_of::<Timing>(),
        "steady.Mode" => schema_of::<ModeChange>(),
        _ => schema_of::<Fault>(),
    }
}

pub fn joint_states(t: &Telemetry, at: Timestamp) -> JointStates {
    let joint = |i: usize| JointState {
        name: JOINT_NAMES[i],
        position: t.q_rad[i],
        effort: t.tau_nm[i],
    };
    JointStates {
        timestamp: at,
        joints: [joint(0), joint(1), joint(2)],
    }
}

pub fn pose(x_m: &[f64; 3], at: Timestamp) -> PoseInFrame {
    PoseInFrame {
        timestamp: at,
        frame_id: FRAME_ID,
        pose: Pose {
            position: Vector3 {
                x: x_m[0],
                y: x_m[1],
                z: x_m[2],
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    }
}

pub fn torque(t: &Telemetry, at: Timestamp) -> Torque {
    Torque {
        timestamp: at,
        cycle: t.cycle,
        tau_nm: t.tau_nm,
    }
}

pub fn learning(t: &Telemetry, at: Timestamp) -> Learning {
    Learning {
        timestamp: at,
        cycle: t.cycle,
        learned_force_n: t.learned_force_n,
        payload_estimate_kg: t.payload_estimate_kg,
    }
}

pub fn timing(t: &Telemetry, at: Timestamp) -> Timing {
    Timing {
        timestamp: at,
        cycle: t.cycle,
        control_step: t.control_step,
        stale: t.flags & status_flags::STALE_CYCLE != 0,
        wake_latency_ns: t.wake_latency_ns,
        compute_ns: t.compute_ns,
        sensor_to_actuator_ns: (t.sensor_to_actuator_ns > 0).then_some(t.sensor_to_actuator_ns),
        period_ns: t.period_ns,
    }
}

pub fn mode_change(t: &Telemetry, at: Timestamp) -> ModeChange {
    let mode =
        Mode::from_u32(t.mode).map_or_else(|| format!("unknown {}", t.mode), |m| format!("{m:?}"));
    ModeChange {
        timestamp: at,
        cycle: t.cycle,
        mode,
        phri_enabled: t.flags & status_flags::PHRI_ENABLED != 0,
        learning_enabled: t.flags & status_flags::LEARNING_ENABLED != 0,
        lockstep: t.flags & status_flags::LOCKSTEP != 0,
        sched_fifo: t.flags & status_flags::SCHED_FIFO != 0,
        plant_simulated: t.flags & status_flags::PLANT_SIMULATED != 0,
        plant_watchdog_tripped: t.flags & status_flags::PLANT_WATCHDOG_TRIPPED != 0,
        plant_dac_saturated: t.flags & status_flags::PLANT_DAC_SATURATED != 0,
    }
}

pub fn fault(t: &Telemetry, at: Timestamp, reason: String) -> Fault {
    Fault {
        timestamp: at,
        cycle: t.cycle,
        fault_bits: t.fault_bits,
        faults: fault_bits::describe(t.fault_bits).join("; "),
        reason,
    }
}

/// What decides a new /mode message: the mode and the switches, not the per-cycle
/// STALE_CYCLE flag.
pub fn mode_key(t: &Telemetry) -> (u32, u32) {
    (t.mode, t.flags & !status_flags::STALE_CYCLE)
}
