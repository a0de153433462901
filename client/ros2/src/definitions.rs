//! The ros2msg schema of each type a ROS 2 bag holds, as rosbag2 writes it: the type's
//! .msg text, then each type it uses (depth first, each once) after a line of 80 `=` and
//! `MSG: pkg/Name`. The field lines are the standard Jazzy definitions' (comments left
//! out); a reader decodes the bag's CDR from this text alone.

/// One .msg definition and the non-builtin types its fields use.
pub struct Msg {
    /// `sensor_msgs/msg/JointState`: the schema name, and the type's name in ROS 2.
    pub name: &'static str,
    /// Its field and constant lines.
    pub fields: &'static str,
    pub uses: &'static [&'static Msg],
}

pub const TIME: Msg = Msg {
    name: "builtin_interfaces/msg/Time",
    fields: "int32 sec\nuint32 nanosec\n",
    uses: &[],
};
pub const HEADER: Msg = Msg {
    name: "std_msgs/msg/Header",
    fields: "builtin_interfaces/Time stamp\nstring frame_id\n",
    uses: &[&TIME],
};
pub const STRING: Msg = Msg {
    name: "std_msgs/msg/String",
    fields: "string data\n",
    uses: &[],
};
pub const JOINT_STATE: Msg = Msg {
    name: "sensor_msgs/msg/JointState",
    fields: "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    uses: &[&HEADER],
};
pub const POINT: Msg = Msg {
    name: "geometry_msgs/msg/Point",
    fields: "float64 x\nfloat64 y\nfloat64 z\n",
    uses: &[],
};
pub const VECTOR3: Msg = Msg {
    name: "geometry_msgs/msg/Vector3",
    fields: "float64 x\nfloat64 y\nfloat64 z\n",
    uses: &[],
};
/// With the defaults of its Jazzy definition: the identity.
pub const QUATERNION: Msg = Msg {
    name: "geometry_msgs/msg/Quaternion",
    fields: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    uses: &[],
};
pub const POSE: Msg = Msg {
    name: "geometry_msgs/msg/Pose",
    fields: "Point position\nQuaternion orientation\n",
    uses: &[&POINT, &QUATERNION],
};
pub const POSE_STAMPED: Msg = Msg {
    name: "geometry_msgs/msg/PoseStamped",
    fields: "std_msgs/Header header\nPose pose\n",
    uses: &[&HEADER, &POSE],
};
pub const POINT_STAMPED: Msg = Msg {
    name: "geometry_msgs/msg/PointStamped",
    fields: "std_msgs/Header header\nPoint point\n",
    uses: &[&HEADER, &POINT],
};
pub const WRENCH: Msg = Msg {
    name: "geometry_msgs/msg/Wrench",
    fields: "Vector3 force\nVector3 torque\n",
    uses: &[&VECTOR3],
};
pub const WRENCH_STAMPED: Msg = Msg {
    name: "geometry_msgs/msg/WrenchStamped",
    fields: "std_msgs/Header header\nWrench wrench\n",
    uses: &[&HEADER, &WRENCH],
};
pub const TRANSFORM: Msg = Msg {
    name: "geometry_msgs/msg/Transform",
    fields: "Vector3 translation\nQuaternion rotation\n",
    uses: &[&VECTOR3, &QUATERNION],
};
pub const TRANSFORM_STAMPED: Msg = Msg {
    name: "geometry_msgs/msg/TransformStamped",
    fields: "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    uses: &[&HEADER, &TRANSFORM],
};
pub const TF_MESSAGE: Msg = Msg {
    name: "tf2_msgs/msg/TFMessage",
    fields: "geometry_msgs/TransformStamped[] transforms\n",
    uses: &[&TRANSFORM_STAMPED],
};
pub const KEY_VALUE: Msg = Msg {
    name: "diagnostic_msgs/msg/KeyValue",
    fields: "string key\nstring value\n",
    uses: &[],
};
pub const DIAGNOSTIC_STATUS: Msg = Msg {
    name: "diagnostic_msgs/msg/DiagnosticStatus",
    fields: "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\
             byte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
    uses: &[&KEY_VALUE],
};
pub const DIAGNOSTIC_ARRAY: Msg = Msg {
    name: "diagnostic_msgs/msg/DiagnosticArray",
    fields: "std_msgs/Header header\nDiagnosticStatus[] status\n",
    uses: &[&HEADER, &DIAGNOSTIC_STATUS],
};

/// The line before each dependency's text.
pub const SEPARATOR: &str =
    "================================================================================";

impl Msg {
    /// `std_msgs/Header`: the name a dependency goes by after `MSG:`.
    pub fn short_name(&self) -> String {
        self.name.replacen("/msg/", "/", 1)
    }

    /// The schema data: this type's fields, then every type it uses.
    pub fn schema(&self) -> String {
        let mut text = self.fields.to_string();
        let mut written = vec![self.name];
        self.append_uses(&mut text, &mut written);
        text
    }

    fn append_uses(&self, text: &mut String, written: &mut Vec<&'static str>) {
        for used in self.uses {
            if written.contains(&used.name) {
                continue;
            }
            written.push(used.name);
            text.push_str(&format!(
                "{SEPARATOR}\nMSG: {}\n{}",
                used.short_name(),
                used.fields
            ));
            used.append_uses(text, written);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One type's lines: `(type, name)` for each field, `(type, NAME=value)` for each
    /// constant.
    type Parsed = Vec<(String, String)>;

    /// The schema text split into its types, as a ros2msg reader does: the first part is
    /// the type itself, each after a separator starts with `MSG: pkg/Name`.
    fn parse(schema: &str) -> Vec<(String, Parsed)> {
        schema
            .split(&format!("{SEPARATOR}\n"))
            .enumerate()
            .map(|(i, part)| {
                let (name, body) = if i == 0 {
                    ("(self)".to_string(), part)
                } else {
                    let (first, body) = part.split_once('\n').unwrap();
                    (first.strip_prefix("MSG: ").unwrap().to_string(), body)
                };
                let lines = body
                    .lines()
                    .filter(|l| !l.trim().is_empty())
                    .map(|l| {
                        let mut words = l.split_whitespace();
                        let (ty, rest) = (words.next().unwrap(), words.next().unwrap());
                        (ty.to_string(), rest.to_string())
                    })
                    .collect();
                (name, lines)
            })
            .collect()
    }

    const BUILTIN: [&str; 5] = ["int32", "uint32", "float64", "string", "byte"];

    /// Every field's type is a builtin or a type the text defines (a bare name is of
    /// its own package), each defined once.
    fn check_closed(msg: &Msg) -> Vec<String> {
        let parts = parse(&msg.schema());
        let defined: Vec<String> = parts.iter().skip(1).map(|(n, _)| n.clone()).collect();
        let mut unique = defined.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), defined.len(), "{}", msg.name);
        for (i, (name, lines)) in parts.iter().enumerate() {
            let package = if i == 0 {
                msg.name.split('/').next().unwrap()
            } else {
                name.split('/').next().unwrap()
            };
            for (ty, _) in lines {
                let base = ty.trim_end_matches("[]");
                if BUILTIN.contains(&base) {
                    continue;
                }
                let full = if base.contains('/') {
                    base.to_string()
                } else {
                    format!("{package}/{base}")
                };
                assert!(defined.contains(&full), "{}: {full} undefined", msg.name);
            }
        }
        defined
    }

    #[test]
    fn a_joint_state_is_its_fields_then_header_then_time() {
        let text = JOINT_STATE.schema();
        assert!(text.starts_with("std_msgs/Header header\nstring[] name\n"));
        let parts = parse(&text);
        let fields: Vec<_> = parts[0].1.iter().map(|(t, n)| format!("{t} {n}")).collect();
        assert_eq!(
            fields,
            [
                "std_msgs/Header header",
                "string[] name",
                "float64[] position",
                "float64[] velocity",
                "float64[] effort"
            ]
        );
        assert_eq!(
            check_closed(&JOINT_STATE),
            ["std_msgs/Header", "builtin_interfaces/Time"]
        );
        assert_eq!(SEPARATOR.len(), 80);
        assert!(text.contains(&format!("\n{SEPARATOR}\nMSG: std_msgs/Header\n")));
    }

    #[test]
    fn every_type_is_closed_and_each_dependency_written_once() {
        let expect: [(&Msg, &[&str]); 7] = [
            (&STRING, &[]),
            (
                &POSE_STAMPED,
                &[
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                    "geometry_msgs/Pose",
                    "geometry_msgs/Point",
                    "geometry_msgs/Quaternion",
                ],
            ),
            (
                &POINT_STAMPED,
                &[
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                    "geometry_msgs/Point",
                ],
            ),
            (
                &WRENCH_STAMPED,
                &[
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                    "geometry_msgs/Wrench",
                    "geometry_msgs/Vector3",
                ],
            ),
            (
                &TF_MESSAGE,
                &[
                    "geometry_msgs/TransformStamped",
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                    "geometry_msgs/Transform",
                    "geometry_msgs/Vector3",
                    "geometry_msgs/Quaternion",
                ],
            ),
            (
                &DIAGNOSTIC_ARRAY,
                &[
                    "std_msgs/Header",
                    "builtin_interfaces/Time",
                    "diagnostic_msgs/DiagnosticStatus",
                    "diagnostic_msgs/KeyValue",
                ],
            ),
            (
                &JOINT_STATE,
                &["std_msgs/Header", "builtin_interfaces/Time"],
            ),
        ];
        for (msg, deps) in expect {
            assert_eq!(check_closed(msg), deps, "{}", msg.name);
        }
    }

    #[test]
    fn diagnostic_status_has_its_byte_constants_and_the_quaternion_its_defaults() {
        let parts = parse(&DIAGNOSTIC_ARRAY.schema());
        let (_, status) = parts
            .iter()
            .find(|(n, _)| n == "diagnostic_msgs/DiagnosticStatus")
            .unwrap();
        let lines: Vec<_> = status.iter().map(|(t, n)| format!("{t} {n}")).collect();
        assert_eq!(
            lines,
            [
                "byte OK=0",
                "byte WARN=1",
                "byte ERROR=2",
                "byte STALE=3",
                "byte level",
                "string name",
                "string message",
                "string hardware_id",
                "KeyValue[] values"
            ]
        );
        assert!(QUATERNION.fields.contains("float64 w 1\n"));
    }
}
