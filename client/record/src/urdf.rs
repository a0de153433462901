//! A URDF of the PHANTOM Premium 1.5A from the model's link lengths, in simple shapes: a
//! base, the upper arm and forearm as rods, and the arthroscope as a thin rod at the tool.
//! Its links are named as the frames of `/tf` (arm.rs), which place them live and on
//! replay. Written on `/robot_description` (channels.rs), in recordings and live, and
//! served by the live server as the asset `package://steady/phantom.urdf` too.

use crate::arm::{FOREARM, FRAME_ID, Links, TOOL, UPPER_ARM, YAW};

/// The asset URL the live server answers with the URDF.
pub const URL: &str = "package://steady/phantom.urdf";

fn rod(name: &str, length_m: f64, radius_m: f64, rgba: &str) -> String {
    format!(
        r#"  <link name="{name}">
    <visual>
      <origin xyz="0 0 {half}" rpy="0 0 0"/>
      <geometry><cylinder radius="{radius_m}" length="{length_m}"/></geometry>
      <material name="{name}_colour"><color rgba="{rgba}"/></material>
    </visual>
  </link>
"#,
        half = length_m / 2.0
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, xyz: [f64; 3], axis: &str) -> String {
    let [x, y, z] = xyz;
    let axis = if kind == "fixed" {
        String::new()
    } else {
        format!("\n    <axis xyz=\"{axis}\"/>")
    };
    format!(
        r#"  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{x} {y} {z}" rpy="0 0 0"/>{axis}
  </joint>
"#
    )
}

/// The URDF text. Joint origins are the arm at q = 0; Foxglove places each link by its
/// frame in `/tf`.
pub fn phantom(links: &Links) -> String {
    let (l1, l2) = (links.l1_m, links.l2_m);
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<!-- steady: the PHANTOM Premium 1.5A, from the model's link lengths (client/record/src/urdf.rs) -->\n<robot name=\"phantom_premium_1_5a\">\n",
    );
    text += &format!(
        r#"  <link name="{FRAME_ID}">
    <visual>
      <origin xyz="0 {y} {z}" rpy="0 0 0"/>
      <geometry><box size="0.12 0.02 0.12"/></geometry>
      <material name="base_colour"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
  </link>
"#,
        y = l2 - 0.02,
        z = -l1
    );
    text += &format!(
        r#"  <link name="{YAW}">
    <visual>
      <geometry><cylinder radius="0.03" length="0.03"/></geometry>
      <material name="yaw_colour"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
  </link>
"#
    );
    text += &rod(UPPER_ARM, l1, 0.006, "0.75 0.75 0.8 1");
    text += &rod(FOREARM, l2, 0.005, "0.75 0.75 0.8 1");
    text += &rod(TOOL, 0.1, 0.0025, "0.2 0.4 0.9 1");
    text += &joint(
        "joint_1",
        "revolute",
        FRAME_ID,
        YAW,
        [0.0, l2, -l1],
        "0 1 0",
    );
    text += &joint("joint_2", "revolute", YAW, UPPER_ARM, [0.0; 3], "1 0 0");
    text += &joint(
        "joint_3",
        "revolute",
        UPPER_ARM,
        FOREARM,
        [0.0, 0.0, l1],
        "1 0 0",
    );
    text += &joint("tool_mount", "fixed", FOREARM, TOOL, [0.0, 0.0, l2], "");
    text += "</robot>\n";
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_urdf_has_the_models_lengths_and_every_frame_as_a_link() {
        let text = phantom(&Links::of_the_model());
        for link in [FRAME_ID, YAW, UPPER_ARM, FOREARM, TOOL] {
            assert!(text.contains(&format!("<link name=\"{link}\">")), "{link}");
        }
        assert!(text.contains("<cylinder radius=\"0.006\" length=\"0.215\"/>"));
        assert!(text.contains("<cylinder radius=\"0.005\" length=\"0.17\"/>"));
        assert!(text.contains("<origin xyz=\"0 0.17 -0.215\" rpy=\"0 0 0\"/>"));
        assert_eq!(text.matches("<joint ").count(), 4);
        assert_eq!(text.matches("<link ").count(), 5);
    }
}
