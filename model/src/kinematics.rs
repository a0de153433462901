//! Forward and inverse kinematics in the paper's frame: y up, z toward the user, origin at
//! the end effector when q = 0.

use crate::error::ModelError;
use nalgebra::{Matrix3, Vector3};

/// Sines and cosines of the joint angles, computed once per evaluation.
#[derive(Debug, Clone, Copy)]
pub struct JointTrig {
    pub s1: f64,
    pub c1: f64,
    pub s2: f64,
    pub c2: f64,
    pub s3: f64,
    pub c3: f64,
    /// sin(q2 - q3) and cos(q2 - q3): q3 is absolute, so the elbow angle is their difference.
    pub s23: f64,
    pub c23: f64,
}

impl JointTrig {
    #[inline]
    pub fn new(q: &Vector3<f64>) -> Self {
        let (s1, c1) = q.x.sin_cos();
        let (s2, c2) = q.y.sin_cos();
        let (s3, c3) = q.z.sin_cos();
        Self::from_sin_cos((s1, c1), (s2, c2), (s3, c3))
    }

    #[inline]
    fn from_sin_cos(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> Self {
        let ((s1, c1), (s2, c2), (s3, c3)) = (a, b, c);
        Self {
            s1,
            c1,
            s2,
            c2,
            s3,
            c3,
            s23: s2 * c3 - c2 * s3,
            c23: c2 * c3 + s2 * s3,
        }
    }

    /// The trig of q + delta from that of q, by the angle-addition formulas with a Taylor
    /// series for the small increment. The plant's RK4 stages sit a fraction of a
    /// millisecond's motion away from the step's start, and libm's sin_cos was 40 % of a
    /// simulation's time. Agrees with `new(q + delta)` to a few ulp.
    #[inline]
    pub fn offset_by(&self, delta: &Vector3<f64>) -> Self {
        let add = |s: f64, c: f64, d: f64| {
            let (sd, cd) = small_angle_sin_cos(d);
            (s * cd + c * sd, c * cd - s * sd)
        };
        Self::from_sin_cos(
            add(self.s1, self.c1, delta.x),
            add(self.s2, self.c2, delta.y),
            add(self.s3, self.c3, delta.z),
        )
    }
}

/// sin and cos of an angle that is usually tiny: Taylor to the 5th/6th power below
/// 0.01 rad (truncation under 3e-18), libm above. A stage of a 0.5 ms RK4 sub-step moves
/// a joint by a few milliradians.
#[inline]
fn small_angle_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() > 0.01 {
        return d.sin_cos();
    }
    // Horner form with reciprocal constants: a division per term would cost more than
    // the libm call this replaces.
    let d2 = d * d;
    let sin = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0)));
    let cos = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)));
    (sin, cos)
}

/// Link lengths of the kinematic chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    pub l1_m: f64,
    pub l2_m: f64,
}

impl Kinematics {
    /// Horizontal distance of the end effector from the base axis.
    #[inline]
    fn reach(&self, t: &JointTrig) -> f64 {
        self.l1_m * t.c2 + self.l2_m * t.s3
    }

    #[inline]
    pub fn position(&self, t: &JointTrig) -> Vector3<f64> {
        let r = self.reach(t);
        Vector3::new(
            t.s1 * r,
            self.l2_m - self.l2_m * t.c3 + self.l1_m * t.s2,
            -self.l1_m + t.c1 * r,
        )
    }

    #[inline]
    #[rustfmt::skip]
    pub fn jacobian(&self, t: &JointTrig) -> Matrix3<f64> {
        let (l1, l2) = (self.l1_m, self.l2_m);
        let r = self.reach(t);
        Matrix3::new(
            t.c1 * r, -l1 * t.s1 * t.s2, l2 * t.s1 * t.c3,
            0.0, l1 * t.c2, l2 * t.s3,
            -t.s1 * r, -l1 * t.c1 * t.s2, l2 * t.c1 * t.c3,
        )
    }

    /// Time derivative of the Jacobian along the joint velocity `qd`.
    #[inline]
    pub fn jacobian_dot(&self, t: &JointTrig, qd: &Vector3<f64>) -> Matrix3<f64> {
        let (l1, l2) = (self.l1_m, self.l2_m);
        let (w1, w2, w3) = (qd.x, qd.y, qd.z);
        let r = self.reach(t);
        let r_dot = -l1 * t.s2 * w2 + l2 * t.c3 * w3;
        Matrix3::new(
            -t.s1 * w1 * r + t.c1 * r_dot,
            -l1 * (t.c1 * w1 * t.s2 + t.s1 * t.c2 * w2),
            l2 * (t.c1 * w1 * t.c3 - t.s1 * t.s3 * w3),
            0.0,
            -l1 * t.s2 * w2,
            l2 * t.c3 * w3,
            -(t.c1 * w1 * r + t.s1 * r_dot),
            l1 * (t.s1 * w1 * t.s2 - t.c1 * t.c2 * w2),
            -l2 * (t.s1 * w1 * t.c3 + t.c1 * t.s3 * w3),
        )
    }

    /// Jdot qd without forming Jdot: the centripetal and Coriolis part of the tip's
    /// acceleration.
    #[inline]
    pub fn jacobian_dot_qdot(&self, t: &JointTrig, qd: &Vector3<f64>) -> Vector3<f64> {
        let (l1, l2) = (self.l1_m, self.l2_m);
        let (w1, w2, w3) = (qd.x, qd.y, qd.z);
        let r_dot = -l1 * t.s2 * w2 + l2 * t.c3 * w3;
        // Rows x and z share a centripetal part a and a Coriolis part b.
        let a = self.reach(t) * w1 * w1 + l1 * t.c2 * w2 * w2 + l2 * t.s3 * w3 * w3;
        let b = 2.0 * w1 * r_dot;
        Vector3::new(
            -t.s1 * a + t.c1 * b,
            l2 * t.c3 * w3 * w3 - l1 * t.s2 * w2 * w2,
            -t.c1 * a - t.s1 * b,
        )
    }

    /// |det J| / (l1 l2 (l1 + l2)): 0 at a singularity (reach r = 0 or q2 - q3 = +-pi/2),
    /// about 0.56 at q = 0, never above 1.
    #[inline]
    pub fn singularity_measure(&self, t: &JointTrig) -> f64 {
        (self.reach(t) * t.c23).abs() / (self.l1_m + self.l2_m)
    }

    /// Joint angles that put the end effector at `x` (the elbow-up branch the PHANTOM
    /// mechanism allows, with q1 in (-pi/2, pi/2)).
    pub fn inverse(&self, x: &Vector3<f64>) -> Result<Vector3<f64>, ModelError> {
        let unreachable = |reason| ModelError::Unreachable {
            x: x.x,
            y: x.y,
            z: x.z,
            reason,
        };
        if !x.iter().all(|v| v.is_finite()) {
            return Err(unreachable("a coordinate is not finite"));
        }
        let (l1, l2) = (self.l1_m, self.l2_m);
        let zb = x.z + l1;
        let horizontal = x.x.hypot(zb);
        if horizontal < 1e-9 {
            return Err(unreachable("on the base axis, where q1 is undefined"));
        }
        let yb = x.y - l2;
        let rho = (horizontal * horizontal + yb * yb).sqrt();
        let cos_shoulder = (l1 * l1 + rho * rho - l2 * l2) / (2.0 * l1 * rho);
        let cos_elbow = (l1 * l1 + l2 * l2 - rho * rho) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&cos_shoulder) || !(-1.0..=1.0).contains(&cos_elbow) {
            return Err(unreachable("farther than l1 + l2 or nearer than |l1 - l2|"));
        }
        let q1 = x.x.atan2(zb);
        let q2 = cos_shoulder.acos() + yb.atan2(horizontal);
        let q3 = q2 + cos_elbow.acos() - std::f64::consts::FRAC_PI_2;
        Ok(Vector3::new(q1, q2, q3))
    }
}
