//! rmw_zenoh's names: the key expression a topic's samples go on, and the liveliness
//! tokens that put the node and its publishers in the ROS graph (rmw_zenoh's
//! docs/design.md, "Topic and Service name mapping" and "Graph Cache").

use crate::RemoteError;
use steady_ros2::messages::{self, RosType};

/// The node's name in the graph.
const NODE: &str = "steady";
/// rcl's default enclave, `/`.
const ENCLAVE: &str = "/";
/// RELIABLE, VOLATILE, KEEP_LAST 10, the rest rmw_zenoh's defaults (each field left empty
/// when it is rmw_zenoh's default, as it writes them).
const QOS_RELIABLE_DEPTH_10: &str = "::,10:,:,:,,";

/// A publisher of the node.
#[derive(Debug, Clone, Copy)]
pub struct Entity {
    /// Under the namespace (`joint_states`), or absolute (`/tf`).
    pub topic: &'static str,
    pub ros_type: RosType,
    /// Distinct from the node's (0) and every other entity's.
    pub id: u32,
}

/// What steady publishes: the namespace's topics, and the ROS-wide `/tf` and
/// `/diagnostics`.
pub const JOINT_STATES: Entity = Entity {
    topic: "joint_states",
    ros_type: messages::JOINT_STATE,
    id: 1,
};
pub const POSE: Entity = Entity {
    topic: "pose",
    ros_type: messages::POSE_STAMPED,
    id: 2,
};
pub const SET_POINT: Entity = Entity {
    topic: "set_point",
    ros_type: messages::POINT_STAMPED,
    id: 3,
};
pub const LEARNED_FORCE: Entity = Entity {
    topic: "learned_force",
    ros_type: messages::WRENCH_STAMPED,
    id: 4,
};
pub const TF: Entity = Entity {
    topic: "/tf",
    ros_type: messages::TF_MESSAGE,
    id: 5,
};
pub const DIAGNOSTICS: Entity = Entity {
    topic: "/diagnostics",
    ros_type: messages::DIAGNOSTIC_ARRAY,
    id: 6,
};

pub struct Graph {
    domain: u32,
    /// `/steady`, or `/` for none.
    namespace: String,
    zid: String,
}

/// A ROS namespace: `/`, or `/` then names of letters, digits and `_` that do not start
/// with a digit, joined by `/`, no trailing `/`.
pub fn check_namespace(namespace: &str) -> Result<(), RemoteError> {
    let bad = |reason| RemoteError::Name {
        name: namespace.to_string(),
        reason,
    };
    let Some(rest) = namespace.strip_prefix('/') else {
        return Err(bad("a ROS namespace starts with /"));
    };
    if rest.is_empty() {
        return Ok(());
    }
    for part in rest.split('/') {
        let first_ok = part
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
        if !first_ok || !part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(
                "each name in a ROS namespace is letters, digits and _, not starting with a digit, and none is empty",
            ));
        }
    }
    Ok(())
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

    /// The topic's fully qualified name: `/steady/joint_states`, `/tf`.
    fn fqn(&self, e: &Entity) -> String {
        if e.topic.starts_with('/') {
            e.topic.to_string()
        } else {
            format!("{}/{}", self.namespace.trim_end_matches('/'), e.topic)
        }
    }

    /// `<domain>/<fqn without its leading />/<type>/<hash>`.
    pub fn data_key(&self, e: &Entity) -> String {
        format!(
            "{}/{}/{}/{}",
            self.domain,
            self.fqn(e).trim_start_matches('/'),
            e.ros_type.name,
            e.ros_type.hash
        )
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
        format!(
            "@ros2_lv/{}/{}/0/{}/MP/{}/{}/{}/{}/{}",
            self.domain,
            self.zid,
            e.id,
            self.node_part(),
            mangle(&self.fqn(e)),
            e.ros_type.name,
            e.ros_type.hash,
            QOS_RELIABLE_DEPTH_10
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
