//! steady as a ROS 2 node over rmw_zenoh, with no ROS on the arm's host: the bridge
//! declares the node and its publishers with rmw_zenoh's liveliness tokens and publishes
//! on rmw_zenoh's key expressions, in CDR with the standard message types, so a ROS 2
//! machine with `RMW_IMPLEMENTATION=rmw_zenoh_cpp` lists and echoes them (docs/ros2.md).
//! The formats are rmw_zenoh's for Jazzy (0.2.5 on), Kilted and Rolling.

mod graph;

use crate::RemoteError;
use graph::{Entity, Graph};
use steady_ipc::Telemetry;
use steady_record::arm::Links;
use zenoh::Wait;
use zenoh::qos::CongestionControl;

pub use graph::check_namespace;
pub use steady_ros2::RosType;
use steady_ros2::messages;

/// The key `<ns>/joint_states` is published on: for a subscriber of it (`remote probe
/// --ros2`).
pub fn joint_states_key(o: &Ros2Options) -> Result<String, RemoteError> {
    Ok(Graph::new(o.domain, &o.namespace, "-")?.data_key(&graph::JOINT_STATES))
}

/// The sequence number and source time (ns since the Unix epoch) of an rmw_zenoh
/// attachment, if it is one.
pub fn read_attachment(a: &[u8]) -> Option<(i64, i64)> {
    if a.len() != 33 || a[16] != 16 {
        return None;
    }
    let seq = i64::from_le_bytes(a[..8].try_into().ok()?);
    let time = i64::from_le_bytes(a[8..16].try_into().ok()?);
    Some((seq, time))
}

/// The diagnostics at least this often, and at once when the mode or the faults change.
const DIAGNOSTICS_EVERY_CYCLES: u64 = 1000;

#[derive(Debug, Clone)]
pub struct Ros2Options {
    /// ROS_DOMAIN_ID.
    pub domain: u32,
    /// The node's namespace, `/steady` by default; its topics are under it.
    pub namespace: String,
    /// The arm's name, the diagnostics' hardware id.
    pub arm: String,
}

/// The node `steady` and its publishers, announced while it lives.
pub struct Ros2Node {
    joint_states: Publication,
    pose: Publication,
    set_point: Publication,
    learned_force: Publication,
    tf: Publication,
    diagnostics: Publication,
    /// The mode and fault bits last said on `/diagnostics`, and when.
    said: Option<((u32, u32), u64)>,
    links: Links,
    arm: String,
    _node_token: zenoh::liveliness::LivelinessToken,
}

/// One publisher as rmw_zenoh makes it: its key, its token, and the attachment's count.
struct Publication {
    publisher: zenoh::pubsub::Publisher<'static>,
    _token: zenoh::liveliness::LivelinessToken,
    sequence: i64,
    gid: [u8; 16],
}

impl Publication {
    fn declare(
        session: &zenoh::Session,
        graph: &Graph,
        entity: &Entity,
    ) -> Result<Self, RemoteError> {
        Ok(Self {
            // rmw_zenoh: a RELIABLE, KEEP_LAST publisher drops what it cannot send.
            publisher: session
                .declare_publisher(graph.data_key(entity))
                .congestion_control(CongestionControl::Drop)
                .wait()?,
            _token: session
                .liveliness()
                .declare_token(graph.entity_token(entity))
                .wait()?,
            sequence: 0,
            gid: graph.gid(entity),
        })
    }

    fn put(&mut self, cdr: Vec<u8>, source_time_ns: i64) -> Result<(), RemoteError> {
        self.sequence += 1;
        let attachment = messages::attachment(self.sequence, source_time_ns, &self.gid);
        Ok(self.publisher.put(cdr).attachment(attachment).wait()?)
    }
}

impl Ros2Node {
    pub fn declare(session: &zenoh::Session, o: &Ros2Options) -> Result<Self, RemoteError> {
        let graph = Graph::new(o.domain, &o.namespace, &session.zid().to_string())?;
        let node_token = session
            .liveliness()
            .declare_token(graph.node_token())
            .wait()?;
        let declare = |e: &Entity| Publication::declare(session, &graph, e);
        Ok(Self {
            joint_states: declare(&graph::JOINT_STATES)?,
            pose: declare(&graph::POSE)?,
            set_point: declare(&graph::SET_POINT)?,
            learned_force: declare(&graph::LEARNED_FORCE)?,
            tf: declare(&graph::TF)?,
            diagnostics: declare(&graph::DIAGNOSTICS)?,
            said: None,
            links: Links::of_the_model(),
            arm: o.arm.clone(),
            _node_token: node_token,
        })
    }

    /// The cycle on every topic, stamped with its time on the system clock; the
    /// diagnostics when they change, and once a second.
    pub fn publish(&mut self, t: &Telemetry, log_time_ns: u64) -> Result<(), RemoteError> {
        let at = log_time_ns as i64;
        self.joint_states
            .put(messages::joint_state(t, log_time_ns)?, at)?;
        self.pose.put(messages::pose(t, log_time_ns)?, at)?;
        self.set_point
            .put(messages::set_point(t, log_time_ns)?, at)?;
        self.learned_force
            .put(messages::learned_force(t, log_time_ns)?, at)?;
        self.tf
            .put(messages::tf(&self.links, t, log_time_ns)?, at)?;
        let state = (t.mode, t.fault_bits);
        let due = match self.said {
            Some((said, cycle)) => said != state || t.cycle >= cycle + DIAGNOSTICS_EVERY_CYCLES,
            None => true,
        };
        if due {
            let d = messages::diagnostics(t, &self.arm, log_time_ns)?;
            self.diagnostics.put(d, at)?;
            self.said = Some((state, t.cycle));
        }
        Ok(())
    }
}
