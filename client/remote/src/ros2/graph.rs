//! rmw_zenoh's names: the key expression a topic's samples go on, and the liveliness
//! tokens that put the node and its publishers in the ROS graph (rmw_zenoh's
//! docs/design.md, "Topic and Service name mapping" and "Graph Cache").

use crate::RemoteError;
use steady_ros2::messages::{self, RosType};
use steady_ros2::topics;

/// The node's name in the graph.
const NODE: &str = "steady";
/// rcl's default enclave, `/`.
const ENCLAVE: &str = "/";
/// RELIABLE, VOLATILE, KEEP_LAST 10, the rest rmw_zenoh's defaults (each field left empty
/// when it is rmw_zenoh's default, as it writes them): topics' and services' default.
pub const QOS_RELIABLE_DEPTH_10: &str = "::,10:,:,:,,";
/// RELIABLE, TRANSIENT_LOCAL (1), KEEP_LAST 1: robot_state_publisher's for the description.
const QOS_TRANSIENT_LOCAL_DEPTH_1: &str = ":1:,1:,:,:,,";

/// A publisher of the node.
#[derive(Debug, Clone, Copy)]
pub struct Entity {
    /// Under the namespace (`joint_states`), or absolute (`/tf`).
    pub topic: &'static str,
    pub ros_type: RosType,
    /// Distinct from the node's (0) and every other entity's.
    pub id: u32,
    /// As the token says it; a late subscriber is given the last sample only when it is
    /// transient local.
    pub qos: &'static str,
}

impl Entity {
    pub fn transient_local(&self) -> bool {
        self.qos == QOS_TRANSIENT_LOCAL_DEPTH_1
    }
}

/// What steady publishes: the namespace's topics, and the ROS-wide `/tf` and
/// `/diagnostics`.
pub const JOINT_STATES: Entity = Entity {
    topic: topics::JOINT_STATES,
    ros_type: messages::JOINT_STATE,
    id: 1,
    qos: QOS_RELIABLE_DEPTH_10,
};
pub const POSE: Entity = Entity {
    topic: topics::POSE,
    ros_type: messages::POSE_STAMPED,
    id: 2,
    qos: QOS_RELIABLE_DEPTH_10,
};
pub const SET_POINT: Entity = Entity {
    topic: topics::SET_POINT,
    ros_type: messages::POINT_STAMPED,
    id: 3,
    qos: QOS_RELIABLE_DEPTH_10,
};
pub const LEARNED_FORCE: Entity = Entity {
    topic: topics::LEARNED_FORCE,
    ros_type: messages::WRENCH_STAMPED,
    id: 4,
    qos: QOS_RELIABLE_DEPTH_10,
};
pub const TF: Entity = Entity {
    topic: topics::TF,
    ros_type: messages::TF_MESSAGE,
    id: 5,
    qos: QOS_RELIABLE_DEPTH_10,
};
pub const DIAGNOSTICS: Entity = Entity {
    topic: topics::DIAGNOSTICS,
    ros_type: messages::DIAGNOSTIC_ARRAY,
    id: 6,
    qos: QOS_RELIABLE_DEPTH_10,
};
/// The URDF, once: a late subscriber (rviz2's RobotModel) gets it from the cache.
pub const ROBOT_DESCRIPTION: Entity = Entity {
    topic: topics::ROBOT_DESCRIPTION,
    ros_type: messages::STRING,
    id: 7,
    qos: QOS_TRANSIENT_LOCAL_DEPTH_1,
};

/// What an entity is, as its token says (`MP`, `MS`, `SS`).
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    Publisher,
    Subscriber,
    Service,
}

impl Kind {
    fn tag(self) -> &'static str {
        match self {
            Self::Publisher => "MP",
            Self::Subscriber => "MS",
            Self::Service => "SS",
        }
    }
}

pub struct Graph {
    domain: u32,
    /// `/steady`, or `/` for none.
    namespace: String,
    zid: String,
}

/// A ROS namespace, or why not (steady-ros2's rule, which the recorder shares).
pub fn check_namespace(namespace: &str) -> Result<(), RemoteError> {
    Ok(steady_ros2::check_namespace(namespace)?)
}

/// rmw_zenoh's mangling inside a liveliness token: each `/` becomes `%`.
fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

impl Graph {
    pub fn new(domain: u32, namespace: &str, zid: &str) -> Result<Self, RemoteError> {
        check_namespace(namespace)?;
        Ok(Self {
            domain,
            namespace: namespace.to_string(),
            zid: zid.to_string(),
        })
    }

    /// A name's fully qualified form: `/steady/joint_states`, `/tf`.
    pub fn qualified(&self, name: &str) -> String {
        steady_ros2::topics::qualified(&self.namespace, name)
    }

    fn fqn(&self, e: &Entity) -> String {
        self.qualified(e.topic)
    }

    /// `<domain>/<fqn without its leading />/<type>/<hash>`: a topic's or a service's.
    pub fn key(&self, fqn: &str, t: &RosType) -> String {
        format!(
            "{}/{}/{}/{}",
            self.domain,
            fqn.trim_start_matches('/'),
            t.name,
            t.hash
        )
    }

    pub fn data_key(&self, e: &Entity) -> String {
        self.key(&self.fqn(e), &e.ros_type)
    }

    fn node_part(&self) -> String {
        format!("{}/{}/{}", mangle(ENCLAVE), mangle(&self.namespace), NODE)
    }

    /// `@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>`.
    pub fn node_token(&self) -> String {
        format!(
            "@ros2_lv/{}/{}/0/0/NN/{}",
            self.domain,
            self.zid,
            self.node_part()
        )
    }

    /// The publisher's token: the node's, its id, `MP`, then topic, type, hash and QoS.
    pub fn entity_token(&self, e: &Entity) -> String {
        self.token(Kind::Publisher, e.id, &self.fqn(e), &e.ros_type, e.qos)
    }

    /// An entity's token: the node's part, its id and kind, then name, type, hash, QoS.
    pub fn token(&self, kind: Kind, id: u32, fqn: &str, t: &RosType, qos: &str) -> String {
        format!(
            "@ros2_lv/{}/{}/0/{id}/{}/{}/{}/{}/{}/{qos}",
            self.domain,
            self.zid,
            kind.tag(),
            self.node_part(),
            mangle(fqn),
            t.name,
            t.hash,
        )
    }

    /// A stable id of the entity, unique in this session: no receiver checks how it is
    /// made (rmw_zenoh hashes its token).
    pub fn gid(&self, e: &Entity) -> [u8; 16] {
        let mut gid = [0u8; 16];
        for (i, b) in self.zid.bytes().take(12).enumerate() {
            gid[i] = b;
        }
        gid[12..].copy_from_slice(&e.id.to_le_bytes());
        gid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_and_tokens_are_rmw_zenohs() {
        let g = Graph::new(0, "/steady", "8b20917502ee955ac4476e0266340d5c").unwrap();
        let e = JOINT_STATES;
        assert_eq!(
            g.data_key(&e),
            "0/steady/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert_eq!(
            g.node_token(),
            "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%steady/steady"
        );
        assert_eq!(
            g.entity_token(&e),
            "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/1/MP/%/%steady/steady/%steady%joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e/::,10:,:,:,,"
        );
        let root = Graph::new(7, "/", "ab").unwrap();
        assert!(root.data_key(&e).starts_with("7/joint_states/"));
        assert!(root.node_token().ends_with("/NN/%/%/steady"));
        // The ROS-wide topics stay where ROS looks for them, whatever the namespace.
        assert!(
            g.data_key(&TF)
                .starts_with("0/tf/tf2_msgs::msg::dds_::TFMessage_/RIHS01_")
        );
        assert!(g.entity_token(&TF).contains("/MP/%/%steady/steady/%tf/"));
    }

    #[test]
    fn a_service_and_the_latched_description_have_rmw_zenohs_tokens() {
        let g = Graph::new(0, "/steady", "ab").unwrap();
        let fqn = g.qualified("operator/hold");
        assert_eq!(fqn, "/steady/operator/hold");
        let trigger = steady_ros2::services::TRIGGER;
        assert_eq!(
            g.key(&fqn, &trigger),
            format!(
                "0/steady/operator/hold/std_srvs::srv::dds_::Trigger_/{}",
                trigger.hash
            )
        );
        assert_eq!(
            g.token(Kind::Service, 100, &fqn, &trigger, QOS_RELIABLE_DEPTH_10),
            format!(
                "@ros2_lv/0/ab/0/100/SS/%/%steady/steady/%steady%operator%hold/std_srvs::srv::dds_::Trigger_/{}/::,10:,:,:,,",
                trigger.hash
            )
        );
        assert!(ROBOT_DESCRIPTION.transient_local() && !JOINT_STATES.transient_local());
        assert!(
            g.entity_token(&ROBOT_DESCRIPTION)
                .ends_with("/:1:,1:,:,:,,")
        );
        assert!(
            g.data_key(&ROBOT_DESCRIPTION)
                .starts_with("0/robot_description/std_msgs::msg::dds_::String_/")
        );
    }

    #[test]
    fn a_namespace_that_is_not_rosish_is_refused_with_why() {
        for ok in ["/", "/steady", "/lab/arm_1"] {
            assert!(check_namespace(ok).is_ok(), "{ok}");
        }
        for bad in ["steady", "/steady/", "//a", "/1arm", "/a b", "/a-b"] {
            let e = check_namespace(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }
}
