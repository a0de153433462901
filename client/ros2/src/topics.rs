//! steady's topics in ROS 2: the namespace's own (`/steady/joint_states`, ...) and the
//! ROS-wide `/tf`, `/diagnostics`, `/robot_description`, as the bridge publishes them.

use crate::Ros2Error;

/// The node's namespace unless one is given.
pub const DEFAULT_NAMESPACE: &str = "/steady";

/// Under the namespace.
pub const JOINT_STATES: &str = "joint_states";
pub const POSE: &str = "pose";
pub const SET_POINT: &str = "set_point";
pub const LEARNED_FORCE: &str = "learned_force";
/// Absolute: one tree, one diagnostics aggregator and one description per ROS graph.
pub const TF: &str = "/tf";
pub const DIAGNOSTICS: &str = "/diagnostics";
pub const ROBOT_DESCRIPTION: &str = "/robot_description";

/// A ROS namespace: `/`, or `/` then names of letters, digits and `_` that do not start
/// with a digit, joined by `/`, no trailing `/`.
pub fn check_namespace(namespace: &str) -> Result<(), Ros2Error> {
    let bad = |reason| Ros2Error::Namespace {
        namespace: namespace.to_string(),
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

/// The topic's fully qualified name: `/steady/joint_states`, `/tf`.
pub fn qualified(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        format!("{}/{topic}", namespace.trim_end_matches('/'))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_are_checked_and_topics_qualified() {
        for ok in ["/", "/steady", "/lab_2/arm_a", "/_x"] {
            assert!(check_namespace(ok).is_ok(), "{ok}");
        }
        for bad in ["steady", "/steady/", "/2arm", "/a//b", "/a-b", ""] {
            let e = check_namespace(bad).unwrap_err().to_string();
            assert!(e.contains(&format!("'{bad}'")), "{e}");
        }
        assert_eq!(qualified("/steady", JOINT_STATES), "/steady/joint_states");
        assert_eq!(qualified("/", POSE), "/pose");
        assert_eq!(qualified("/steady", TF), "/tf");
    }
}
