//! steady as a ROS 2 node over rmw_zenoh, with no ROS on the arm's host: the bridge
//! declares the node and its publishers with rmw_zenoh's liveliness tokens and publishes
//! on rmw_zenoh's key expressions, in CDR with the standard message types, so a ROS 2
//! machine with `RMW_IMPLEMENTATION=rmw_zenoh_cpp` lists and echoes them (docs/ros2.md).
//! The formats are rmw_zenoh's for Jazzy (0.2.5 on), Kilted and Rolling.

mod graph;
pub mod services;

use crate::RemoteError;
use graph::{Entity, Graph};
use std::time::Duration;
use steady_ipc::Telemetry;
use steady_record::arm::Links;
use zenoh::Wait;
use zenoh::qos::CongestionControl;
use zenoh_ext::{AdvancedPublisher, AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};

pub use graph::check_namespace;
pub use steady_ros2::RosType;
use steady_ros2::{attachment, messages};

/// The key `<ns>/joint_states` is published on: for a subscriber of it (`remote probe
/// --ros2`).
pub fn joint_states_key(o: &Ros2Options) -> Result<String, RemoteError> {
    Ok(Graph::new(o.domain, &o.namespace, "-")?.data_key(&graph::JOINT_STATES))
}

/// The sequence number and source time (ns since the Unix epoch) of an rmw_zenoh
/// attachment, if it is one.
pub fn read_attachment(a: &[u8]) -> Option<(i64, i64)> {
    attachment::Attachment::read(a).map(|a| (a.sequence, a.source_time_ns))
}

/// rmw_zenoh's heartbeat for a reliable transient-local publisher, by which a subscriber
/// learns it missed the last sample and asks the cache for it.
const TRANSIENT_LOCAL_HEARTBEAT: Duration = Duration::from_millis(500);

#[derive(Debug, Clone)]
pub struct Ros2Options {
    /// ROS_DOMAIN_ID.
    pub domain: u32,
    /// The node's namespace, `/steady` by default; its topics are under it.
    pub namespace: String,
    /// The arm's name, the diagnostics' hardware id.
    pub arm: String,
    /// The certificate names given the commands as services, each under `<ns>/<name>/`
    /// (with `--allow-commands`; services.rs).
    pub callers: Vec<String>,
}

/// The node `steady` and its publishers, announced while it lives.
pub struct Ros2Node {
    joint_states: Publication,
    pose: Publication,
    set_point: Publication,
    learned_force: Publication,
    tf: Publication,
    diagnostics: Publication,
    /// Sent once; its cache gives it to every late subscriber.
    _robot_description: Publication,
    /// When `/diagnostics` is next said (the recorder's rule too).
    diagnostics_due: messages::DiagnosticsDue,
    links: Links,
    arm: String,
    _node_token: zenoh::liveliness::LivelinessToken,
}

/// One publisher as rmw_zenoh makes it: its key, its token, and the attachment's count.
struct Publication {
    publisher: AdvancedPublisher<'static>,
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
        // rmw_zenoh: a RELIABLE, KEEP_LAST publisher drops what it cannot send; a
        // transient-local one keeps its last `depth` samples for subscribers that come
        // later, and says it exists so that they ask it.
        let builder = session
            .declare_publisher(graph.data_key(entity))
            .congestion_control(CongestionControl::Drop)
            .advanced();
        let builder = if entity.transient_local() {
            builder
                .cache(CacheConfig::default().max_samples(1))
                .publisher_detection()
                .sample_miss_detection(
                    MissDetectionConfig::default().sporadic_heartbeat(TRANSIENT_LOCAL_HEARTBEAT),
                )
        } else {
            builder
        };
        Ok(Self {
            publisher: builder.wait()?,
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
        let attachment = attachment::attachment(self.sequence, source_time_ns, &self.gid);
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
        let mut robot_description = declare(&graph::ROBOT_DESCRIPTION)?;
        let urdf = steady_record::urdf::phantom(&Links::of_the_model());
        robot_description.put(messages::robot_description(&urdf)?, now_ns())?;
        Ok(Self {
            joint_states: declare(&graph::JOINT_STATES)?,
            pose: declare(&graph::POSE)?,
            set_point: declare(&graph::SET_POINT)?,
            learned_force: declare(&graph::LEARNED_FORCE)?,
            tf: declare(&graph::TF)?,
            diagnostics: declare(&graph::DIAGNOSTICS)?,
            _robot_description: robot_description,
            diagnostics_due: messages::DiagnosticsDue::default(),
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
        if self.diagnostics_due.due(t) {
            let d = messages::diagnostics(t, &self.arm, log_time_ns)?;
            self.diagnostics.put(d, at)?;
        }
        Ok(())
    }
}

/// The system clock, ns since the Unix epoch: rmw_zenoh's source time.
fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}
