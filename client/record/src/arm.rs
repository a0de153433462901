//! The PHANTOM Premium 1.5A as frames for Foxglove's 3D panel: one transform per link from
//! the measured joint angles, the set-point, and the learned force as an arrow. Pure: a
//! telemetry record in, messages out.
//!
//! The links (the model's kinematics, docs/model.md): the base turns about y (q1); the
//! upper arm of length l1 pitches by q2; the forearm of length l2 hangs at the absolute
//! angle q3 (the PHANTOM's parallel drive), straight down at q3 = 0. The model's frame has
//! y up and its origin at the tool at q = 0, so the shoulder sits at (0, l2, -l1).

use foxglove::messages::{
    ArrowPrimitive, Color, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};
use nalgebra::{UnitQuaternion, Vector3 as V3};
use steady_ipc::Telemetry;

/// The frame the Cartesian channels are in: the PHANTOM's base frame of the model.
pub const FRAME_ID: &str = "phantom_base";
/// Foxglove's frames are z up: this one holds the model's y-up frame.
pub const WORLD: &str = "world";
pub const YAW: &str = "yaw";
pub const UPPER_ARM: &str = "upper_arm";
pub const FOREARM: &str = "forearm";
pub const TOOL: &str = "tool";
pub const SET_POINT: &str = "set_point";
/// Arrow length per newton of learned force: 5 N (Git's bound) is 10 cm.
pub const ARROW_M_PER_N: f64 = 0.02;

/// The link lengths, m.
#[derive(Debug, Clone, Copy)]
pub struct Links {
    pub l1_m: f64,
    pub l2_m: f64,
}

impl Links {
    pub fn of_the_model() -> Self {
        let model = steady_model::PhantomModel::default();
        let kinematics = model.kinematics();
        Self {
            l1_m: kinematics.l1_m,
            l2_m: kinematics.l2_m,
        }
    }
}

/// Each link's frame relative to its parent: (parent, child, translation, rotation).
pub fn link_frames(
    links: &Links,
    q_rad: &[f64; 3],
) -> [(&'static str, &'static str, V3<f64>, UnitQuaternion<f64>); 6] {
    let [q1, q2, q3] = *q_rad;
    let x = V3::x_axis();
    let y = V3::y_axis();
    let zero = V3::zeros();
    [
        (
            WORLD,
            FRAME_ID,
            zero,
            UnitQuaternion::from_axis_angle(&x, std::f64::consts::FRAC_PI_2),
        ),
        (
            FRAME_ID,
            YAW,
            V3::new(0.0, links.l2_m, -links.l1_m),
            UnitQuaternion::from_axis_angle(&y, q1),
        ),
        (
            YAW,
            UPPER_ARM,
            zero,
            UnitQuaternion::from_axis_angle(&x, -q2),
        ),
        (
            UPPER_ARM,
            FOREARM,
            V3::new(0.0, 0.0, links.l1_m),
            UnitQuaternion::from_axis_angle(&x, q2 + std::f64::consts::FRAC_PI_2 - q3),
        ),
        (
            FOREARM,
            TOOL,
            V3::new(0.0, 0.0, links.l2_m),
            UnitQuaternion::identity(),
        ),
        (FRAME_ID, SET_POINT, zero, UnitQuaternion::identity()),
    ]
}

fn vector(v: &V3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// `/tf`: every link's frame, and the set-point's, at the cycle's time.
pub fn transforms(links: &Links, t: &Telemetry, at: Timestamp) -> FrameTransforms {
    let transforms = link_frames(links, &t.q_rad)
        .into_iter()
        .map(|(parent, child, translation, rotation)| {
            let translation = if child == SET_POINT {
                V3::from(t.x_d_m)
            } else {
                translation
            };
            FrameTransform {
                timestamp: Some(at),
                parent_frame_id: parent.into(),
                child_frame_id: child.into(),
                translation: Some(vector(&translation)),
                rotation: Some(quaternion(&rotation)),
            }
        })
        .collect();
    FrameTransforms { transforms }
}

/// `/scene`: the learned force as an arrow from the tool, and the set-point as a sphere,
/// in the model's frame.
pub fn scene(t: &Telemetry, at: Timestamp) -> SceneUpdate {
    let force = V3::from(t.learned_force_n);
    // An arrow points along its pose's x axis.
    let turn = UnitQuaternion::rotation_between(&V3::x(), &force).unwrap_or_else(|| {
        // Opposite to x (or zero): half a turn about z.
        UnitQuaternion::from_axis_angle(&V3::z_axis(), std::f64::consts::PI)
    });
    let length_m = force.norm() * ARROW_M_PER_N;
    let arrow = ArrowPrimitive {
        pose: Some(Pose {
            position: Some(vector(&V3::from(t.x_m))),
            orientation: Some(quaternion(&turn)),
        }),
        shaft_length: length_m * 0.8,
        shaft_diameter: 0.003,
        head_length: length_m * 0.2,
        head_diameter: 0.008,
        color: Some(Color {
            r: 1.0,
            g: 0.45,
            b: 0.0,
            a: 1.0,
        }),
    };
    let set_point = SpherePrimitive {
        pose: Some(Pose {
            position: Some(vector(&V3::from(t.x_d_m))),
            orientation: Some(quaternion(&UnitQuaternion::identity())),
        }),
        size: Some(Vector3 {
            x: 0.008,
            y: 0.008,
            z: 0.008,
        }),
        color: Some(Color {
            r: 0.1,
            g: 0.8,
            b: 0.2,
            a: 0.8,
        }),
    };
    let entity = |id: &str| SceneEntity {
        timestamp: Some(at),
        frame_id: FRAME_ID.into(),
        id: id.into(),
        ..Default::default()
    };
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![
            SceneEntity {
                // Always one arrow (of zero length for no force): every message has the
                // same fields, so the CSV export's columns hold.
                arrows: vec![arrow],
                ..entity("learned_force")
            },
            SceneEntity {
                spheres: vec![set_point],
                ..entity("set_point")
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use steady_model::PhantomModel;

    /// The tool's frame, composed from the base, in the model's frame.
    fn tool_in_base(links: &Links, q: &[f64; 3]) -> Isometry3<f64> {
        let mut pose = Isometry3::identity();
        for (_, child, translation, rotation) in link_frames(links, q).into_iter().skip(1) {
            if child == SET_POINT {
                continue;
            }
            pose *= Isometry3::from_parts(translation.into(), rotation);
        }
        pose
    }

    #[test]
    fn the_tool_frame_is_where_the_model_puts_the_end_effector() {
        let links = Links::of_the_model();
        let model = PhantomModel::default();
        for q in [
            [0.0, 0.0, 0.0],
            [0.3, -0.4, 0.9],
            [-1.2, 0.7, 2.5],
            [0.9, 1.5, -0.3],
        ] {
            let expected = model.forward_kinematics(&q.into());
            let got = tool_in_base(&links, &q).translation.vector;
            assert!(
                (got - expected).norm() < 1e-12,
                "q = {q:?}: frames give {got:?}, the model {expected:?}"
            );
        }
        // At q = 0 the tool is the model's origin.
        assert!(tool_in_base(&links, &[0.0; 3]).translation.vector.norm() < 1e-15);
    }

    #[test]
    fn the_world_frame_is_z_up() {
        let (_, _, _, rotation) = link_frames(&Links::of_the_model(), &[0.0; 3])[0];
        let up = rotation * V3::y();
        assert!((up - V3::z()).norm() < 1e-15, "{up:?}");
    }

    #[test]
    fn the_arrow_points_along_the_learned_force_and_scales_with_it() {
        let t = Telemetry {
            learned_force_n: [0.0, 2.5, 0.0],
            x_m: [0.01, 0.02, 0.03],
            ..Telemetry::default()
        };
        let update = scene(&t, Timestamp::new(1, 0));
        let arrow = &update.entities[0].arrows[0];
        let o = arrow.pose.as_ref().unwrap().orientation.as_ref().unwrap();
        let turn = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
        assert!((turn * V3::x() - V3::y()).norm() < 1e-12);
        assert!((arrow.shaft_length + arrow.head_length - 2.5 * ARROW_M_PER_N).abs() < 1e-12);
        // No force: an arrow of no length.
        let none = scene(&Telemetry::default(), Timestamp::new(1, 0));
        let arrow = &none.entities[0].arrows[0];
        assert_eq!(arrow.shaft_length + arrow.head_length, 0.0);
    }
}
