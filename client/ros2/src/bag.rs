//! A recording `ros2 bag` reads: MCAP of profile `ros2`, each channel's schema its type's
//! ros2msg text (definitions.rs), each message the CDR bytes the rmw_zenoh bridge
//! publishes (messages.rs), on the bridge's topics under its namespace plus `/tf`,
//! `/diagnostics` and `/robot_description`. The Recorder (steady-record) does the rest.

use crate::definitions::{self as def, Msg};
use crate::messages;
use crate::topics::{self, check_namespace, qualified};
use crate::{Ros2Error, messages::DiagnosticsDue};
use std::collections::BTreeMap;
use steady_ipc::Telemetry;
use steady_record::RecordError;
use steady_record::arm::Links;
use steady_record::channels::{CycleChanges, Written};
use steady_record::format::{CycleFormat, Emit, FormatChannel};

/// The MCAP profile rosbag2's mcap storage writes and expects.
pub const PROFILE: &str = "ros2";
pub const SCHEMA_ENCODING: &str = "ros2msg";
pub const MESSAGE_ENCODING: &str = "cdr";
/// The channel metadata rosbag2 reads each topic's QoS from, at playback.
pub const QOS_KEY: &str = "offered_qos_profiles";

/// Each topic under the namespace (or absolute), its type, and how it was offered.
const CHANNELS: [(&str, &Msg, Qos); 7] = [
    (topics::JOINT_STATES, &def::JOINT_STATE, Qos::STREAM),
    (topics::POSE, &def::POSE_STAMPED, Qos::STREAM),
    (topics::SET_POINT, &def::POINT_STAMPED, Qos::STREAM),
    (topics::LEARNED_FORCE, &def::WRENCH_STAMPED, Qos::STREAM),
    (topics::TF, &def::TF_MESSAGE, Qos::STREAM),
    (topics::DIAGNOSTICS, &def::DIAGNOSTIC_ARRAY, Qos::STREAM),
    (topics::ROBOT_DESCRIPTION, &def::STRING, Qos::LATCHED),
];

/// The QoS a publisher offered, as rosbag2 (Jazzy on, metadata version 9) writes it.
#[derive(Debug, Clone, Copy)]
struct Qos {
    depth: u32,
    durability: &'static str,
}

impl Qos {
    /// The bridge's publishers: RELIABLE, VOLATILE, KEEP_LAST 10.
    const STREAM: Qos = Qos {
        depth: 10,
        durability: "volatile",
    };
    /// robot_state_publisher's description: TRANSIENT_LOCAL, KEEP_LAST 1, so that a
    /// subscriber joining after the start of a playback (RViz's robot model) has it.
    const LATCHED: Qos = Qos {
        depth: 1,
        durability: "transient_local",
    };

    /// A one-profile list in rosbag2's YAML; infinite durations as RMW_DURATION_INFINITE.
    fn yaml(self) -> String {
        let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
        format!(
            "- history: keep_last\n  depth: {}\n  reliability: reliable\n  durability: {}\n  \
             deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: automatic\n  \
             liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false",
            self.depth, self.durability
        )
    }
}

/// The ROS 2 bag format of a recording.
#[derive(Clone)]
pub struct Bag {
    /// The arm's name, the diagnostics' hardware id (as the bridge says it).
    arm: String,
    links: Links,
    /// Each topic's fully qualified name, in `CHANNELS` order.
    names: Vec<String>,
    description: Vec<u8>,
    /// The description's schedule and the mode and fault changes, as the Foxglove
    /// recording keeps them (so the summaries count the same).
    changes: CycleChanges,
    diagnostics: DiagnosticsDue,
}

impl Bag {
    /// Topics under `namespace` (checked: `/steady`, or `/` for none); `arm` is the
    /// diagnostics' hardware id.
    pub fn new(namespace: &str, arm: &str) -> Result<Self, Ros2Error> {
        check_namespace(namespace)?;
        let links = Links::of_the_model();
        let description = messages::robot_description(&steady_record::urdf::phantom(&links))?;
        Ok(Self {
            arm: arm.to_string(),
            names: CHANNELS
                .iter()
                .map(|(topic, _, _)| qualified(namespace, topic))
                .collect(),
            links,
            description,
            changes: CycleChanges::default(),
            diagnostics: DiagnosticsDue::default(),
        })
    }
}

/// A message that cannot be encoded, named by its topic.
fn encoding(topic: &str) -> impl FnOnce(Ros2Error) -> RecordError + '_ {
    move |e| RecordError::Encode {
        topic: topic.to_string(),
        cause: e.to_string(),
    }
}

impl CycleFormat for Bag {
    fn profile(&self) -> &'static str {
        PROFILE
    }

    fn channels(&self) -> Vec<FormatChannel> {
        CHANNELS
            .iter()
            .zip(&self.names)
            .map(|((_, msg, qos), name)| FormatChannel {
                topic: name.clone(),
                message_encoding: MESSAGE_ENCODING,
                schema_name: msg.name.to_string(),
                schema_encoding: SCHEMA_ENCODING.to_string(),
                schema_data: msg.schema().into_bytes(),
                metadata: BTreeMap::from([(QOS_KEY.to_string(), qos.yaml())]),
            })
            .collect()
    }

    /// The bridge's diagnostics carry no sentence for a fault (the bag's bytes are its
    /// bytes): none is asked of the daemon.
    fn wants_fault_reason(&self, _: &Telemetry) -> bool {
        false
    }

    fn encode(
        &mut self,
        t: &Telemetry,
        log_time_ns: u64,
        _fault_reason: &mut dyn FnMut() -> String,
        emit: &mut Emit,
    ) -> Result<Written, RecordError> {
        let mut written = Written::default();
        let [
            joint_states,
            pose,
            set_point,
            learned_force,
            tf,
            diagnostics,
            description,
        ] = [0, 1, 2, 3, 4, 5, 6].map(|i| self.names[i].as_str());
        let mut put = |topic: &str, bytes: Result<Vec<u8>, Ros2Error>| {
            emit(topic, &bytes.map_err(encoding(topic))?)?;
            written.messages += 1;
            Ok::<(), RecordError>(())
        };
        if self.changes.description_due(t) {
            put(description, Ok(self.description.clone()))?;
        }
        put(joint_states, messages::joint_state(t, log_time_ns))?;
        put(pose, messages::pose(t, log_time_ns))?;
        put(set_point, messages::set_point(t, log_time_ns))?;
        put(learned_force, messages::learned_force(t, log_time_ns))?;
        put(tf, messages::tf(&self.links, t, log_time_ns))?;
        if self.diagnostics.due(t) {
            put(
                diagnostics,
                messages::diagnostics(t, &self.arm, log_time_ns),
            )?;
        }
        // Counted as the Foxglove recording counts them, for the same summary.
        written.mode_changed = self.changes.note_mode(t);
        written.fault_changed = self.changes.note_faults(t);
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use steady_ipc::{Mode, fault_bits};
    use steady_record::Recorder;

    #[test]
    fn the_channels_are_the_bridges_topics_with_ros2msg_schemas_and_their_qos() {
        let bag = Bag::new("/steady", "arm").unwrap();
        assert_eq!(bag.profile(), "ros2");
        let channels = bag.channels();
        let names: Vec<_> = channels
            .iter()
            .map(|c| (c.topic.as_str(), c.schema_name.as_str()))
            .collect();
        assert_eq!(
            names,
            [
                ("/steady/joint_states", "sensor_msgs/msg/JointState"),
                ("/steady/pose", "geometry_msgs/msg/PoseStamped"),
                ("/steady/set_point", "geometry_msgs/msg/PointStamped"),
                ("/steady/learned_force", "geometry_msgs/msg/WrenchStamped"),
                ("/tf", "tf2_msgs/msg/TFMessage"),
                ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
                ("/robot_description", "std_msgs/msg/String"),
            ]
        );
        for c in &channels {
            assert_eq!(
                (c.message_encoding, c.schema_encoding.as_str()),
                ("cdr", "ros2msg")
            );
            let qos = &c.metadata[QOS_KEY];
            assert!(qos.starts_with("- history: keep_last\n"), "{qos}");
            let latched = c.topic == "/robot_description";
            assert_eq!(
                qos.contains("durability: transient_local\n"),
                latched,
                "{qos}"
            );
            assert!(qos.contains("reliability: reliable\n"), "{qos}");
        }
        let root = Bag::new("/", "arm").unwrap().channels();
        assert_eq!(root[0].topic, "/joint_states");
        let refused = Bag::new("steady", "arm").err().unwrap().to_string();
        assert!(refused.contains("'steady'"), "{refused}");
    }

    fn cycle(n: u64) -> Telemetry {
        let faulted = (1500..1600).contains(&n);
        Telemetry {
            cycle: n,
            time_ns: 1_000_000 * n,
            mode: (if faulted { Mode::Fault } else { Mode::Holding }) as u32,
            fault_bits: if faulted { fault_bits::FORCE } else { 0 },
            q_rad: [0.001 * n as f64, -0.5, 1.0 / 3.0],
            tau_nm: [0.1, 0.2, 0.3],
            x_m: [0.1, 0.2, 0.3 + 1e-6 * n as f64],
            x_d_m: [0.1, 0.2, 0.3],
            learned_force_n: [0.0, 0.0, -1.5],
            ..Telemetry::default()
        }
    }

    /// Every message is the bytes the bridge's functions make for its cycle at its log
    /// time; the summary's counts are the file's statistics.
    #[test]
    fn a_recorded_bag_holds_the_bridges_bytes() {
        let dir = std::env::temp_dir().join(format!("steady-ros2-bag-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bag.mcap");
        let bag = Bag::new("/steady", "arm").unwrap();
        let mut r = Recorder::create_as(&file, false, Box::new(bag)).unwrap();
        let cycles: Vec<_> = (1..=2100).map(cycle).collect();
        for t in &cycles {
            assert!(!r.wants_fault_reason(t));
            r.write(t, "").unwrap();
        }
        let s = r.finish(BTreeMap::new()).unwrap();
        assert_eq!((s.mode_changes, s.fault_changes), (3, 2));
        let bytes = std::fs::read(&file).unwrap();

        let profile = mcap::read::LinearReader::new(&bytes)
            .unwrap()
            .find_map(|r| match r.unwrap() {
                mcap::records::Record::Header(h) => Some(h.profile),
                _ => None,
            });
        assert_eq!(profile.as_deref(), Some("ros2"));
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.unwrap();
        assert_eq!((stats.message_count, stats.channel_count), (s.messages, 7));

        let links = Links::of_the_model();
        let description = messages::robot_description(&steady_record::urdf::phantom(&links));
        let description = description.unwrap();
        // Each cycle's messages are logged at its time plus one offset (to wall time).
        let mut offset_ns = None;
        let mut at: HashMap<String, Vec<u64>> = HashMap::new();
        let mut read = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            read += 1;
            let offset = *offset_ns.get_or_insert(m.log_time - cycles[0].time_ns);
            let t = &cycles[((m.log_time - offset) / 1_000_000 - 1) as usize];
            let topic = m.channel.topic.as_str();
            at.entry(topic.to_string()).or_default().push(t.cycle);
            let want = match topic {
                "/steady/joint_states" => messages::joint_state(t, m.log_time),
                "/steady/pose" => messages::pose(t, m.log_time),
                "/steady/set_point" => messages::set_point(t, m.log_time),
                "/steady/learned_force" => messages::learned_force(t, m.log_time),
                "/tf" => messages::tf(&links, t, m.log_time),
                "/diagnostics" => messages::diagnostics(t, "arm", m.log_time),
                "/robot_description" => Ok(description.clone()),
                other => panic!("unexpected topic {other}"),
            };
            assert_eq!(
                m.data.as_ref(),
                want.unwrap().as_slice(),
                "{topic} {}",
                t.cycle
            );
        }
        let every: Vec<u64> = (1..=2100).collect();
        for topic in ["/steady/joint_states", "/steady/pose", "/tf"] {
            assert_eq!(at[topic], every, "{topic}");
        }
        // The first cycle, a second later, the fault, its reset; the description with
        // the first cycle and each time a multiple of 1000 is passed.
        assert_eq!(at["/diagnostics"], [1, 1001, 1500, 1600]);
        assert_eq!(at["/robot_description"], [1, 1000, 2000]);
        assert_eq!(read, stats.message_count);
        std::fs::remove_dir_all(&dir).ok();
    }
}
