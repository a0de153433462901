//! The standard messages steady publishes, in CDR (classic, little-endian, after its
//! 4-byte encapsulation header) by the `cdr` crate, and when `/diagnostics` is due.
//! Field order and types are the ROS 2 definitions'; a test outside Rust decodes them
//! with the `rosbags` package's own definitions (python/tests/test_ros2.py).

use crate::Ros2Error;
use serde::Serialize;
use steady_ipc::Telemetry;
use steady_record::arm::{self, FRAME_ID, Links, link_frames};
use steady_record::channels::JOINT_NAMES;

/// A standard type as rmw_zenoh names it in keys and tokens, and its RIHS01 hash
/// (REP-2016: SHA-256 of the type description; the same for Jazzy, Kilted and Rolling,
/// and checked against `rosbags`' own computation in python/tests/test_ros2.py).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RosType {
    pub name: &'static str,
    pub hash: &'static str,
}

pub const JOINT_STATE: RosType = RosType {
    name: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};
pub const POSE_STAMPED: RosType = RosType {
    name: "geometry_msgs::msg::dds_::PoseStamped_",
    hash: "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
};
pub const POINT_STAMPED: RosType = RosType {
    name: "geometry_msgs::msg::dds_::PointStamped_",
    hash: "RIHS01_4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897",
};
pub const WRENCH_STAMPED: RosType = RosType {
    name: "geometry_msgs::msg::dds_::WrenchStamped_",
    hash: "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
};
pub const TF_MESSAGE: RosType = RosType {
    name: "tf2_msgs::msg::dds_::TFMessage_",
    hash: "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
};
pub const STRING: RosType = RosType {
    name: "std_msgs::msg::dds_::String_",
    hash: "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
};
pub const DIAGNOSTIC_ARRAY: RosType = RosType {
    name: "diagnostic_msgs::msg::dds_::DiagnosticArray_",
    hash: "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
};

/// builtin_interfaces/msg/Time.
#[derive(Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

/// std_msgs/msg/Header.
#[derive(Serialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

/// sensor_msgs/msg/JointState.
#[derive(Serialize)]
struct JointState {
    header: Header,
    name: Vec<String>,
    position: Vec<f64>,
    velocity: Vec<f64>,
    effort: Vec<f64>,
}

/// geometry_msgs/msg/Point and Vector3 (the same fields).
#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

/// geometry_msgs/msg/Quaternion.
#[derive(Serialize)]
struct Quaternion {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

/// geometry_msgs/msg/Pose.
#[derive(Serialize)]
struct Pose {
    position: Xyz,
    orientation: Quaternion,
}

/// geometry_msgs/msg/PoseStamped.
#[derive(Serialize)]
struct PoseStamped {
    header: Header,
    pose: Pose,
}

/// geometry_msgs/msg/PointStamped.
#[derive(Serialize)]
struct PointStamped {
    header: Header,
    point: Xyz,
}

/// geometry_msgs/msg/Wrench.
#[derive(Serialize)]
struct Wrench {
    force: Xyz,
    torque: Xyz,
}

/// geometry_msgs/msg/WrenchStamped.
#[derive(Serialize)]
struct WrenchStamped {
    header: Header,
    wrench: Wrench,
}

/// geometry_msgs/msg/Transform.
#[derive(Serialize)]
struct Transform {
    translation: Xyz,
    rotation: Quaternion,
}

/// geometry_msgs/msg/TransformStamped.
#[derive(Serialize)]
struct TransformStamped {
    header: Header,
    child_frame_id: String,
    transform: Transform,
}

/// tf2_msgs/msg/TFMessage.
#[derive(Serialize)]
struct TfMessage {
    transforms: Vec<TransformStamped>,
}

/// diagnostic_msgs/msg/KeyValue.
#[derive(Serialize)]
struct KeyValue {
    key: String,
    value: String,
}

/// diagnostic_msgs/msg/DiagnosticStatus.
#[derive(Serialize)]
struct DiagnosticStatus {
    /// OK 0, WARN 1, ERROR 2, STALE 3.
    level: u8,
    name: String,
    message: String,
    hardware_id: String,
    values: Vec<KeyValue>,
}

/// diagnostic_msgs/msg/DiagnosticArray.
#[derive(Serialize)]
struct DiagnosticArray {
    header: Header,
    status: Vec<DiagnosticStatus>,
}

fn header(log_time_ns: u64, frame_id: &str) -> Header {
    Header {
        stamp: Time {
            sec: (log_time_ns / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (log_time_ns % 1_000_000_000) as u32,
        },
        frame_id: frame_id.to_string(),
    }
}

fn xyz(v: &[f64; 3]) -> Xyz {
    Xyz {
        x: v[0],
        y: v[1],
        z: v[2],
    }
}

pub(crate) fn cdr<T: Serialize>(message: &T, name: &'static str) -> Result<Vec<u8>, Ros2Error> {
    cdr::serialize::<_, _, cdr::CdrLe>(message, cdr::Infinite).map_err(|e| Ros2Error::Cdr {
        message: name,
        cause: e.to_string(),
    })
}

/// The joints' angles and torques (the loop measures no velocity: none is sent, as the
/// message allows).
pub fn joint_state(t: &Telemetry, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let message = JointState {
        header: header(log_time_ns, ""),
        name: JOINT_NAMES.iter().map(|n| n.to_string()).collect(),
        position: t.q_rad.to_vec(),
        velocity: Vec::new(),
        effort: t.tau_nm.to_vec(),
    };
    cdr(&message, "sensor_msgs/msg/JointState")
}

/// The tool's position in the model's frame (a 3-DOF arm: no orientation of its own).
pub fn pose(t: &Telemetry, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let message = PoseStamped {
        header: header(log_time_ns, FRAME_ID),
        pose: Pose {
            position: xyz(&t.x_m),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    };
    cdr(&message, "geometry_msgs/msg/PoseStamped")
}

pub fn set_point(t: &Telemetry, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let message = PointStamped {
        header: header(log_time_ns, FRAME_ID),
        point: xyz(&t.x_d_m),
    };
    cdr(&message, "geometry_msgs/msg/PointStamped")
}

/// The learned gravity compensation u, a force at the tool.
pub fn learned_force(t: &Telemetry, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let message = WrenchStamped {
        header: header(log_time_ns, FRAME_ID),
        wrench: Wrench {
            force: xyz(&t.learned_force_n),
            torque: xyz(&[0.0; 3]),
        },
    };
    cdr(&message, "geometry_msgs/msg/WrenchStamped")
}

/// The arm's frames, as Foxglove's `/tf` (steady_record::arm): every link's and the
/// set-point's.
pub fn tf(links: &Links, t: &Telemetry, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let transforms = link_frames(links, &t.q_rad)
        .into_iter()
        .map(|(parent, child, translation, rotation)| {
            let translation = if child == arm::SET_POINT {
                t.x_d_m
            } else {
                [translation.x, translation.y, translation.z]
            };
            TransformStamped {
                header: header(log_time_ns, parent),
                child_frame_id: child.to_string(),
                transform: Transform {
                    translation: xyz(&translation),
                    rotation: Quaternion {
                        x: rotation.i,
                        y: rotation.j,
                        z: rotation.k,
                        w: rotation.w,
                    },
                },
            }
        })
        .collect();
    cdr(&TfMessage { transforms }, "tf2_msgs/msg/TFMessage")
}

/// The mode and the faults: level OK, or ERROR with the faults named while any is latched.
pub fn diagnostics(t: &Telemetry, arm: &str, log_time_ns: u64) -> Result<Vec<u8>, Ros2Error> {
    let mode = steady_ipc::Mode::from_u32(t.mode).map_or("unknown", steady_ipc::Mode::name);
    let faults = steady_ipc::fault_bits::describe(t.fault_bits);
    let message = if faults.is_empty() {
        mode.to_string()
    } else {
        format!("{mode}: {}", faults.join(", "))
    };
    let status = DiagnosticStatus {
        level: if t.fault_bits == 0 { 0 } else { 2 },
        name: "steady: controller".into(),
        message,
        hardware_id: arm.to_string(),
        values: vec![
            KeyValue {
                key: "mode".into(),
                value: mode.into(),
            },
            KeyValue {
                key: "fault_bits".into(),
                value: t.fault_bits.to_string(),
            },
            KeyValue {
                key: "cycle".into(),
                value: t.cycle.to_string(),
            },
        ],
    };
    let message = DiagnosticArray {
        header: header(log_time_ns, ""),
        status: vec![status],
    };
    cdr(&message, "diagnostic_msgs/msg/DiagnosticArray")
}

/// std_msgs/msg/String.
#[derive(Serialize)]
struct StringMessage<'a> {
    data: &'a str,
}

/// The arm's URDF on `/robot_description`, as robot_state_publisher gives it.
pub fn robot_description(urdf: &str) -> Result<Vec<u8>, Ros2Error> {
    cdr(&StringMessage { data: urdf }, "std_msgs/msg/String")
}

/// The diagnostics at least this often, and at once when the mode or the faults change.
pub const DIAGNOSTICS_EVERY_CYCLES: u64 = 1000;

/// When `/diagnostics` is due: the first cycle, a change of the mode or the fault bits,
/// and `DIAGNOSTICS_EVERY_CYCLES` after the last said.
#[derive(Debug, Clone, Default)]
pub struct DiagnosticsDue {
    /// The mode and fault bits last said, and at which cycle.
    said: Option<((u32, u32), u64)>,
}

impl DiagnosticsDue {
    /// Whether cycle `t` says its diagnostics; if so, it is remembered as said.
    pub fn due(&mut self, t: &Telemetry) -> bool {
        let state = (t.mode, t.fault_bits);
        let due = match self.said {
            Some((said, cycle)) => {
                // A cycle number below the last said: a new daemon, counting from 1.
                said != state
                    || t.cycle < cycle
                    || t.cycle >= cycle.saturating_add(DIAGNOSTICS_EVERY_CYCLES)
            }
            None => true,
        };
        if due {
            self.said = Some((state, t.cycle));
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_are_due_first_on_change_each_second_and_after_a_restart() {
        let at = |cycle, mode| Telemetry {
            cycle,
            mode,
            ..Telemetry::default()
        };
        let mut due = DiagnosticsDue::default();
        let said: Vec<u64> = [1, 2, 999, 1001, 1500, 1501, 2000, 5, 6, 1005]
            .into_iter()
            .map(|c| at(c, if c == 1500 { 3 } else { 2 }))
            .filter(|t| due.due(t))
            .map(|t| t.cycle)
            .collect();
        // 1500 changes the mode and 1501 changes it back; 5 is a new daemon's.
        assert_eq!(said, [1, 1001, 1500, 1501, 5, 1005]);
    }

    #[test]
    fn a_joint_state_has_the_encapsulation_header_and_aligned_doubles() {
        let t = Telemetry {
            q_rad: [0.1, 0.2, 0.3],
            tau_nm: [1.0, 2.0, 3.0],
            ..Telemetry::default()
        };
        let b = joint_state(&t, 1_000_000_002).unwrap();
        // CDR little-endian, no options.
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        // stamp: sec 1, nanosec 2.
        assert_eq!(&b[4..12], &[1, 0, 0, 0, 2, 0, 0, 0]);
        // The first position, 8-aligned from the end of the header.
        let at = b
            .windows(8)
            .position(|w| w == 0.1f64.to_le_bytes())
            .unwrap();
        assert_eq!((at - 4) % 8, 0, "{b:?}");
    }
}
