//! The channels of a recording and of the live Foxglove view, one definition for both:
//! protobuf messages encoded with the Foxglove SDK. Joints, poses, frames and the scene use
//! Foxglove's well-known schemas, which its 3D and plot panels know; steady's own figures
//! are types below whose protobuf schema the SDK derives, so what is written and what is
//! described cannot drift apart.

use crate::arm;
use foxglove::Encode;
use foxglove::Schema;
use foxglove::messages::{
    FrameTransforms, JointState, JointStates, Pose, PoseInFrame, Quaternion, SceneUpdate,
    Timestamp, Vector3,
};
use steady_ipc::{Mode as IpcMode, Telemetry, fault_bits, status_flags};

pub use crate::arm::FRAME_ID;
pub const JOINT_NAMES: [&str; 3] = ["joint_1", "joint_2", "joint_3"];

pub const JOINT_STATES: &str = "/joint_states";
pub const POSE: &str = "/pose";
pub const SET_POINT: &str = "/set_point";
pub const TORQUE: &str = "/torque";
pub const LEARNING: &str = "/learning";
pub const TIMING: &str = "/timing";
pub const MODE: &str = "/mode";
pub const FAULT: &str = "/fault";
/// The arm's frames, one per link, and the set-point's.
pub const TF: &str = "/tf";
/// The learned force as an arrow at the tool, the set-point as a sphere.
pub const SCENE: &str = "/scene";
/// The arm's URDF, where Foxglove's 3D panel finds a robot description: a topic named
/// `robot_description` of schema `std_msgs/String` (a name protobuf cannot have, so this
/// one channel is JSON). Written with the first cycle and again each time the daemon's
/// cycle number passes a multiple of `DESCRIPTION_EVERY_CYCLES` (a second at 1 kHz,
/// whether every cycle is written or the 100 Hz telemetry), so that a replay started
/// anywhere, a cut-off file, or an app connecting late has it.
pub const ROBOT_DESCRIPTION: &str = "/robot_description";
pub const ROBOT_DESCRIPTION_SCHEMA: &str = "std_msgs/String";
pub const DESCRIPTION_EVERY_CYCLES: u64 = 1000;

/// The message encoding of every channel but `/robot_description` (`JSON`).
pub const ENCODING: &str = "protobuf";
pub const JSON: &str = "json";

/// Every channel: topic and schema name, in the order they are created.
pub const TOPICS: [(&str, &str); 11] = [
    (JOINT_STATES, "foxglove.JointStates"),
    (POSE, "foxglove.PoseInFrame"),
    (SET_POINT, "foxglove.PoseInFrame"),
    (TORQUE, "torque.Torque"),
    (LEARNING, "learning.Learning"),
    (TIMING, "timing.Timing"),
    (MODE, "mode.Mode"),
    (FAULT, "fault.Fault"),
    (TF, "foxglove.FrameTransforms"),
    (SCENE, "foxglove.SceneUpdate"),
    (ROBOT_DESCRIPTION, ROBOT_DESCRIPTION_SCHEMA),
];

/// Written every cycle (the others, mode and fault, on change only).
pub const EVERY_CYCLE: [&str; 8] = [
    JOINT_STATES,
    POSE,
    SET_POINT,
    TORQUE,
    LEARNING,
    TIMING,
    TF,
    SCENE,
];

/// `/torque` (torque.Torque): the joint torques sent, after DAC quantisation, and the heat
/// they leave in each motor's winding (a fraction of its allowed rise: 0.8 warns, 1
/// faults).
#[derive(Encode, Debug, Clone, PartialEq)]
pub struct Torque {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub tau_nm: [f64; 3],
    pub winding_heat: [f64; 3],
}

/// `/learning` (learning.Learning): the Git term and what it says the tool weighs.
#[derive(Encode, Debug, Clone, PartialEq)]
pub struct Learning {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub learned_force_n: [f64; 3],
    pub payload_estimate_kg: f64,
}

/// `/timing` (timing.Timing): the cycle's own figures. A stale cycle had no new encoder sample: the
/// other channels repeat the last measured values for it.
#[derive(Encode, Debug, Clone, PartialEq)]
pub struct Timing {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub control_step: u64,
    pub stale: bool,
    pub wake_latency_ns: i64,
    pub compute_ns: i64,
    /// The plant's publish of a sample to its receiving the command that answers it, as
    /// reported in this cycle's sample; absent on cycles that brought no new report.
    pub sensor_to_actuator_ns: Option<i64>,
    pub period_ns: i64,
}

/// `/mode` (mode.Mode): written when the mode or a switch changes.
#[derive(Encode, Debug, Clone, PartialEq)]
pub struct Mode {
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

/// `/fault` (fault.Fault): written when the latched fault bits change (0 when a reset cleared them).
#[derive(Encode, Debug, Clone, PartialEq)]
pub struct Fault {
    pub timestamp: Timestamp,
    pub cycle: u64,
    pub fault_bits: u32,
    /// The bits in words, separated by "; ".
    pub faults: String,
    /// The daemon's sentence with the value that tripped, as its status gave it.
    pub reason: String,
}

fn schema_of<T: Encode>() -> Schema {
    T::get_schema().expect("every channel type has a protobuf schema")
}

/// One channel as a writer or server creates it.
#[derive(Debug, Clone)]
pub struct Channel {
    pub topic: &'static str,
    pub message_encoding: &'static str,
    pub schema: Schema,
}

/// `std_msgs/String` as a JSON schema: one string field, `data`.
fn robot_description_schema() -> Schema {
    let schema = serde_json::json!({
        "title": ROBOT_DESCRIPTION_SCHEMA,
        "type": "object",
        "properties": { "data": { "type": "string", "description": "the URDF" } },
        "required": ["data"],
    });
    Schema::new(
        ROBOT_DESCRIPTION_SCHEMA,
        "jsonschema",
        schema.to_string().into_bytes(),
    )
}

/// Every channel, in `TOPICS` order.
pub fn channels() -> [Channel; 11] {
    let protobuf = |topic, schema| Channel {
        topic,
        message_encoding: ENCODING,
        schema,
    };
    [
        protobuf(JOINT_STATES, schema_of::<JointStates>()),
        protobuf(POSE, schema_of::<PoseInFrame>()),
        protobuf(SET_POINT, schema_of::<PoseInFrame>()),
        protobuf(TORQUE, schema_of::<Torque>()),
        protobuf(LEARNING, schema_of::<Learning>()),
        protobuf(TIMING, schema_of::<Timing>()),
        protobuf(MODE, schema_of::<Mode>()),
        protobuf(FAULT, schema_of::<Fault>()),
        protobuf(TF, schema_of::<FrameTransforms>()),
        protobuf(SCENE, schema_of::<SceneUpdate>()),
        Channel {
            topic: ROBOT_DESCRIPTION,
            message_encoding: JSON,
            schema: robot_description_schema(),
        },
    ]
}

/// The `/robot_description` message: `{"data": URDF}`.
pub fn robot_description(links: &arm::Links) -> Vec<u8> {
    serde_json::json!({ "data": crate::urdf::phantom(links) })
        .to_string()
        .into_bytes()
}

/// Nanoseconds since the Unix epoch as a protobuf timestamp.
pub fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

pub fn joint_states(t: &Telemetry, at: Timestamp) -> JointStates {
    JointStates {
        timestamp: Some(at),
        joints: (0..3)
            .map(|i| JointState {
                name: JOINT_NAMES[i].into(),
                position: Some(t.q_rad[i]),
                velocity: None,
                acceleration: None,
                effort: Some(t.tau_nm[i]),
            })
            .collect(),
    }
}

/// The tool's position in `FRAME_ID`; the orientation is the identity: the 3-DOF arm
/// positions the tool, it does not orient it.
pub fn pose(x_m: &[f64; 3], at: Timestamp) -> PoseInFrame {
    PoseInFrame {
        timestamp: Some(at),
        frame_id: FRAME_ID.into(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: x_m[0],
                y: x_m[1],
                z: x_m[2],
            }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }),
    }
}

pub fn torque(t: &Telemetry, at: Timestamp) -> Torque {
    Torque {
        timestamp: at,
        cycle: t.cycle,
        tau_nm: t.tau_nm,
        winding_heat: t.winding_heat,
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

pub fn mode(t: &Telemetry, at: Timestamp) -> Mode {
    let mode = IpcMode::from_u32(t.mode)
        .map_or_else(|| format!("unknown {}", t.mode), |m| format!("{m:?}"));
    Mode {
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

/// What a recording writes on change only, or once a second: when the robot description
/// is due, and whether the mode or the faults changed since the last cycle noted. One
/// rule for every format (Foxglove's channels here, the ROS 2 bag in steady-ros2).
#[derive(Debug, Clone, Default)]
pub struct CycleChanges {
    /// `cycle / DESCRIPTION_EVERY_CYCLES` when the description was last written.
    described_in: Option<u64>,
    last_mode: Option<(u32, u32)>,
    last_fault_bits: u32,
}

impl CycleChanges {
    /// Whether cycle `t` writes the description: the first cycle, and each one whose
    /// number has passed a multiple of `DESCRIPTION_EVERY_CYCLES` since the last.
    pub fn description_due(&mut self, t: &Telemetry) -> bool {
        let period = t.cycle / DESCRIPTION_EVERY_CYCLES;
        self.described_in.replace(period) != Some(period)
    }

    /// Whether the fault bits differ from the last noted (before `note_faults`).
    pub fn fault_changed(&self, t: &Telemetry) -> bool {
        t.fault_bits != self.last_fault_bits
    }

    /// Notes the mode and the switches: whether they changed.
    pub fn note_mode(&mut self, t: &Telemetry) -> bool {
        let key = mode_key(t);
        self.last_mode.replace(key) != Some(key)
    }

    /// Notes the fault bits: whether they changed.
    pub fn note_faults(&mut self, t: &Telemetry) -> bool {
        let changed = self.fault_changed(t);
        self.last_fault_bits = t.fault_bits;
        changed
    }
}

/// What one cycle wrote besides the every-cycle channels.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Written {
    pub messages: u64,
    pub mode_changed: bool,
    pub fault_changed: bool,
}

/// Turns each cycle's telemetry into its channels' encoded messages, remembering the last
/// mode and fault bits so that those two are written on change only, and when the robot
/// description is due.
pub struct CycleEncoder {
    links: arm::Links,
    description: Vec<u8>,
    changes: CycleChanges,
    buf: Vec<u8>,
}

impl Default for CycleEncoder {
    fn default() -> Self {
        let links = arm::Links::of_the_model();
        Self {
            description: robot_description(&links),
            links,
            changes: CycleChanges::default(),
            buf: Vec::with_capacity(1024),
        }
    }
}

impl CycleEncoder {
    /// Whether this cycle's fault bits differ from the last written: the caller then has
    /// the daemon's sentence for them ready.
    pub fn fault_changed(&self, t: &Telemetry) -> bool {
        self.changes.fault_changed(t)
    }

    /// Hands `out` each channel's message for cycle `t`, logged at `log_time_ns` (since
    /// the Unix epoch). `fault_reason` is asked only when the fault bits changed to
    /// non-zero.
    pub fn encode<E>(
        &mut self,
        t: &Telemetry,
        log_time_ns: u64,
        fault_reason: impl FnOnce() -> String,
        mut out: impl FnMut(&'static str, &[u8]) -> Result<(), E>,
    ) -> Result<Written, E> {
        let at = timestamp(log_time_ns);
        let mut written = Written::default();
        if self.changes.description_due(t) {
            out(ROBOT_DESCRIPTION, &self.description)?;
            written.messages += 1;
        }
        macro_rules! put {
            ($topic:expr, $message:expr) => {{
                encode_into(&mut self.buf, $message);
                out($topic, &self.buf)?;
                written.messages += 1;
            }};
        }
        put!(JOINT_STATES, &joint_states(t, at));
        put!(POSE, &pose(&t.x_m, at));
        put!(SET_POINT, &pose(&t.x_d_m, at));
        put!(TORQUE, &torque(t, at));
        put!(LEARNING, &learning(t, at));
        put!(TIMING, &timing(t, at));
        put!(TF, &arm::transforms(&self.links, t, at));
        put!(SCENE, &arm::scene(t, at));
        if self.changes.note_mode(t) {
            written.mode_changed = true;
            put!(MODE, &mode(t, at));
        }
        if self.changes.note_faults(t) {
            written.fault_changed = true;
            let reason = if t.fault_bits == 0 {
                String::new()
            } else {
                fault_reason()
            };
            put!(FAULT, &fault(t, at, reason));
        }
        Ok(written)
    }
}

/// Protobuf into a growable buffer cannot run out of room, the only way encoding fails.
fn encode_into<T: Encode>(buf: &mut Vec<u8>, message: &T) {
    buf.clear();
    let _ = message.encode(buf);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_description_comes_first_and_once_a_second() {
        let mut encoder = CycleEncoder::default();
        let mut at = Vec::new();
        // Every cycle, as a recording; then every tenth, as the live telemetry.
        for cycle in (1..=2500u64).chain((2505..=4505).step_by(10)) {
            let t = Telemetry {
                cycle,
                ..Telemetry::default()
            };
            encoder
                .encode(&t, cycle, String::new, |topic, bytes| {
                    if topic == ROBOT_DESCRIPTION {
                        let v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                        assert!(v["data"].as_str().unwrap().starts_with("<?xml"));
                        at.push(cycle);
                    }
                    Ok::<(), ()>(())
                })
                .unwrap();
        }
        assert_eq!(at, [1, 1000, 2000, 3005, 4005]);
    }

    #[test]
    fn foxglove_finds_the_description_by_its_topic_and_schema_names() {
        // The 3D panel takes a URDF from a topic named .../robot_description whose schema
        // is std_msgs/String (or std_msgs/msg/String).
        let all = channels();
        let d = all.iter().find(|c| c.topic == ROBOT_DESCRIPTION).unwrap();
        assert!(d.topic.ends_with("/robot_description"));
        assert_eq!(
            (d.schema.name.as_str(), d.schema.encoding.as_str()),
            ("std_msgs/String", "jsonschema")
        );
        assert_eq!(d.message_encoding, "json");
        let names: Vec<_> = all
            .iter()
            .map(|c| (c.topic, c.schema.name.as_str()))
            .collect();
        assert_eq!(names, TOPICS);
    }

    /// `/torque` carries each winding's heat beside the torque, so a recording
    /// (and Foxglove, which serves the same channels) shows the motors warming.
    #[test]
    fn the_torque_channel_carries_the_windings_heat() {
        let t = Telemetry {
            cycle: 7,
            tau_nm: [0.1, 0.5, -0.1],
            winding_heat: [0.05, 0.82, 0.04],
            ..Telemetry::default()
        };
        let m = torque(&t, Timestamp::new(1, 0));
        assert_eq!(m.winding_heat, [0.05, 0.82, 0.04]);
        let mut bytes = Vec::new();
        m.encode(&mut bytes).unwrap();
        let pool = prost_reflect::DescriptorPool::decode(&schema_of::<Torque>().data[..]).unwrap();
        let message = prost_reflect::DynamicMessage::decode(
            pool.get_message_by_name("torque.Torque").unwrap(),
            bytes.as_slice(),
        )
        .unwrap();
        let heat = message.get_field_by_name("winding_heat").unwrap();
        assert_eq!(heat.as_list().unwrap()[1].as_f64(), Some(0.82));
    }
}
