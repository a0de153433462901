//! The PHANTOM with an optional point payload at the end effector.

use crate::dynamics::ArmDynamics;
use crate::error::ModelError;
use crate::kinematics::{JointTrig, Kinematics};
use crate::params::PhantomParams;
use crate::validate::non_negative;
use nalgebra::{Matrix3, Vector3};

/// Everything a controller or integrator needs at one (q, qd), from one set of trig calls.
#[derive(Debug, Clone, Copy)]
pub struct ModelTerms {
    pub x_m: Vector3<f64>,
    pub jacobian: Matrix3<f64>,
    pub jacobian_dot: Matrix3<f64>,
    pub mass: Matrix3<f64>,
    pub coriolis: Matrix3<f64>,
    pub gravity: Vector3<f64>,
    pub singularity_measure: f64,
}

/// The PHANTOM's inertia matrix: the base joint's own inertia, and the symmetric 2x2
/// block of joints 2 and 3. Nothing couples the base with the others (M01 = M02 = 0 for
/// the arm, the payload's m JᵀJ and the rotors alike: the arm is symmetric about the
/// base axis), so the zeros are not stored and a solve is two independent ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecoupledInertia {
    pub m00: f64,
    pub m11: f64,
    pub m12: f64,
    pub m22: f64,
}

impl DecoupledInertia {
    pub fn to_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.m00, 0.0, 0.0, 0.0, self.m11, self.m12, 0.0, self.m12, self.m22,
        )
    }

    pub fn add_diagonal(&mut self, d: &Vector3<f64>) {
        self.m00 += d.x;
        self.m11 += d.y;
        self.m22 += d.z;
    }

    /// Solves M a = rhs for positive definite M: the base by one division, the 2x2 block
    /// by its adjugate. None if M is not positive definite or not finite.
    #[inline]
    pub fn solve(&self, rhs: &Vector3<f64>) -> Option<Vector3<f64>> {
        let (a, d, e, f) = (self.m00, self.m11, self.m12, self.m22);
        let det = d * f - e * e;
        // NaN-safe: a comparison with NaN is false, so a NaN entry is refused too.
        let positive_definite = a > 0.0 && d > 0.0 && det > 0.0;
        if !(positive_definite && a.is_finite() && det.is_finite()) {
            return None;
        }
        let inv = 1.0 / det;
        Some(Vector3::new(
            rhs.x / a,
            (f * rhs.y - e * rhs.z) * inv,
            (d * rhs.z - e * rhs.y) * inv,
        ))
    }
}

/// What the integrator needs at one state: M and the bias C qd + G.
#[derive(Debug, Clone, Copy)]
pub struct ForwardTerms {
    pub mass: DecoupledInertia,
    pub bias: Vector3<f64>,
}

/// The terms that depend on q alone: what a set-point law needs.
#[derive(Debug, Clone, Copy)]
pub struct PoseTerms {
    pub trig: JointTrig,
    pub x_m: Vector3<f64>,
    pub jacobian: Matrix3<f64>,
    pub gravity: Vector3<f64>,
    pub singularity_measure: f64,
}

/// The terms a moving reference adds: M(q), C(q, qd) and Jdot(q, qd).
#[derive(Debug, Clone, Copy)]
pub struct MotionTerms {
    pub mass: Matrix3<f64>,
    pub coriolis: Matrix3<f64>,
    pub jacobian_dot: Matrix3<f64>,
}

/// Kinematics and rigid-body dynamics M(q) qdd + C(q, qd) qd + G(q) = tau, including a
/// point payload of `payload_kg` at the end effector that can change at run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhantomModel {
    kinematics: Kinematics,
    arm: ArmDynamics,
    payload_kg: f64,
}

impl Default for PhantomModel {
    fn default() -> Self {
        Self::new(PhantomParams::default()).expect("the Cavusoglu set is valid")
    }
}

impl PhantomModel {
    pub fn new(params: PhantomParams) -> Result<Self, ModelError> {
        params.validate()?;
        Ok(Self {
            kinematics: Kinematics {
                l1_m: params.l1_m,
                l2_m: params.l2_m,
            },
            arm: ArmDynamics::new(&params),
            payload_kg: 0.0,
        })
    }

    pub fn with_payload(mut self, payload_kg: f64) -> Result<Self, ModelError> {
        self.set_payload_kg(payload_kg)?;
        Ok(self)
    }

    pub fn params(&self) -> &PhantomParams {
        self.arm.params()
    }

    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    pub fn arm(&self) -> &ArmDynamics {
        &self.arm
    }

    pub fn payload_kg(&self) -> f64 {
        self.payload_kg
    }

    /// Attaches (or, with 0, detaches) a point mass at the end effector.
    pub fn set_payload_kg(&mut self, payload_kg: f64) -> Result<(), ModelError> {
        self.payload_kg = non_negative("payload_kg", payload_kg)?;
        Ok(())
    }

    pub fn gravity_mps2(&self) -> f64 {
        self.arm.params().gravity_mps2
    }

    pub fn forward_kinematics(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.kinematics.position(&JointTrig::new(q))
    }

    pub fn jacobian(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        self.kinematics.jacobian(&JointTrig::new(q))
    }

    pub fn jacobian_dot(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        self.kinematics.jacobian_dot(&JointTrig::new(q), qd)
    }

    /// Jdot qd, the velocity-product part of the end-effector acceleration.
    pub fn jacobian_dot_qdot(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Vector3<f64> {
        self.jacobian_dot(q, qd) * qd
    }

    pub fn inverse_kinematics(&self, x_m: &Vector3<f64>) -> Result<Vector3<f64>, ModelError> {
        self.kinematics.inverse(x_m)
    }

    pub fn singularity_measure(&self, q: &Vector3<f64>) -> f64 {
        self.kinematics.singularity_measure(&JointTrig::new(q))
    }

    pub fn mass_matrix(&self, q: &Vector3<f64>) -> Matrix3<f64> {
        self.mass_matrix_at(&self.pose_terms(q))
    }

    /// M at the pose of `pose`: the arm's, plus m J^T J for the payload. The same numbers
    /// as [`terms`](Self::terms)' `mass`, without C and Jdot.
    #[inline]
    pub fn mass_matrix_at(&self, pose: &PoseTerms) -> Matrix3<f64> {
        let mut mass = self.arm.mass_matrix(&pose.trig);
        let m = self.payload_kg;
        if m > 0.0 {
            mass += m * pose.jacobian.transpose() * pose.jacobian;
        }
        mass
    }

    /// C(q, qd) with C qd the Coriolis and centrifugal torque.
    pub fn coriolis_matrix(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        self.terms(q, qd).coriolis
    }

    pub fn gravity(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.gravity_at(&JointTrig::new(q))
    }

    /// G from precomputed trig: the arm's, plus the payload's weight through J^T. The same
    /// numbers as [`pose_terms`](Self::pose_terms)' `gravity`.
    #[inline]
    pub fn gravity_at(&self, t: &JointTrig) -> Vector3<f64> {
        self.gravity_with(t, &self.kinematics.jacobian(t))
    }

    /// dG/dq, the diagonal of a diagonal matrix: the payload's weight acts through J's
    /// vertical row [0, l1 c2, l2 s3], which, like the arm's G, has each joint's term in
    /// that joint alone.
    #[inline]
    pub fn gravity_gradient_at(&self, t: &JointTrig) -> Vector3<f64> {
        let weight_n = self.payload_kg * self.gravity_mps2();
        let (l1, l2) = (self.kinematics.l1_m, self.kinematics.l2_m);
        self.arm.gravity_gradient(t) + weight_n * Vector3::new(0.0, -l1 * t.s2, l2 * t.c3)
    }

    #[inline]
    fn gravity_with(&self, t: &JointTrig, jacobian: &Matrix3<f64>) -> Vector3<f64> {
        let mut gravity = self.arm.gravity(t);
        if self.payload_kg > 0.0 {
            gravity += self.payload_kg * self.gravity_mps2() * jacobian.row(1).transpose();
        }
        gravity
    }

    /// Potential energy of the arm and the payload, up to a constant.
    pub fn potential_energy(&self, q: &Vector3<f64>) -> f64 {
        let t = JointTrig::new(q);
        self.arm.potential_energy(&t)
            + self.payload_kg * self.gravity_mps2() * self.kinematics.position(&t).y
    }

    pub fn kinetic_energy(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> f64 {
        0.5 * qd.dot(&(self.mass_matrix(q) * qd))
    }

    /// What forward dynamics needs, and only that: M(q) (packed, symmetric) and the bias
    /// C(q, qd) qd + G(q). The plant runs this 8 times per millisecond, so it is written
    /// out in scalars: nalgebra's general 3x3 products spent most of their time
    /// shuffling registers here.
    #[inline]
    pub fn forward_dynamics_terms(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> ForwardTerms {
        self.forward_dynamics_terms_at(&JointTrig::new(q), qd)
    }

    /// [`forward_dynamics_terms`](Self::forward_dynamics_terms) from precomputed trig.
    ///
    /// The payload's terms use that a rotation about the base axis changes neither
    /// J^T J nor J^T (Jdot qd + g): J^T J = [[r^2, 0, 0], [0, l1^2, -l1 l2 sin(q2 - q3)],
    /// [0, -l1 l2 sin(q2 - q3), l2^2]], with r the reach. No Jacobian is formed.
    #[inline]
    pub fn forward_dynamics_terms_at(&self, t: &JointTrig, qd: &Vector3<f64>) -> ForwardTerms {
        let arm = self.arm.mass_matrix(t);
        let mut mass = DecoupledInertia {
            m00: arm[(0, 0)],
            m11: arm[(1, 1)],
            m12: arm[(1, 2)],
            m22: arm[(2, 2)],
        };
        let mut bias = self.arm.coriolis_torque(t, qd) + self.arm.gravity(t);
        let m = self.payload_kg;
        if m > 0.0 {
            let (l1, l2) = (self.kinematics.l1_m, self.kinematics.l2_m);
            let (w1, w2, w3) = (qd.x, qd.y, qd.z);
            let r = l1 * t.c2 + l2 * t.s3;
            let r_dot = -l1 * t.s2 * w2 + l2 * t.c3 * w3;
            mass.m00 += m * r * r;
            mass.m11 += m * l1 * l1;
            mass.m12 -= m * l1 * l2 * t.s23;
            mass.m22 += m * l2 * l2;
            // Tip acceleration from velocity (Jdot qd) plus gravity, in the arm's vertical
            // plane: a horizontal centripetal part, a vertical part, and a Coriolis part.
            let centripetal = r * w1 * w1 + l1 * t.c2 * w2 * w2 + l2 * t.s3 * w3 * w3;
            let vertical = l2 * t.c3 * w3 * w3 - l1 * t.s2 * w2 * w2 + self.gravity_mps2();
            bias += Vector3::new(
                r * 2.0 * w1 * r_dot,
                l1 * (t.s2 * centripetal + t.c2 * vertical),
                l2 * (t.s3 * vertical - t.c3 * centripetal),
            ) * m;
        }
        ForwardTerms { mass, bias }
    }

    /// Position, J, G and the singularity measure at q.
    #[inline]
    pub fn pose_terms(&self, q: &Vector3<f64>) -> PoseTerms {
        let trig = JointTrig::new(q);
        let jacobian = self.kinematics.jacobian(&trig);
        PoseTerms {
            trig,
            x_m: self.kinematics.position(&trig),
            jacobian,
            gravity: self.gravity_with(&trig, &jacobian),
            singularity_measure: self.kinematics.singularity_measure(&trig),
        }
    }

    /// M, C and Jdot at the pose of `pose` moving with qd. The payload adds m J^T J to M
    /// and m J^T Jdot to C (a valid factorisation: Mdot - 2C stays skew).
    #[inline]
    pub fn motion_terms(&self, pose: &PoseTerms, qd: &Vector3<f64>) -> MotionTerms {
        let t = &pose.trig;
        let jacobian_dot = self.kinematics.jacobian_dot(t, qd);
        let mass = self.mass_matrix_at(pose);
        let mut coriolis = self.arm.coriolis_matrix(t, qd);
        let m = self.payload_kg;
        if m > 0.0 {
            coriolis += m * pose.jacobian.transpose() * jacobian_dot;
        }
        MotionTerms {
            mass,
            coriolis,
            jacobian_dot,
        }
    }

    /// M(q) a + C(q, qd) v without forming M or C: the feed-forward of a moving reference
    /// (a = qdd_d, v = qd_d). `jdot_v` is Jdot(q, qd) v, which the caller has already
    /// formed for the acceleration it needs; the payload's part is m J^T (J a + Jdot v).
    #[inline]
    pub fn mass_coriolis_product(
        &self,
        pose: &PoseTerms,
        qd: &Vector3<f64>,
        v: &Vector3<f64>,
        a: &Vector3<f64>,
        jdot_v: &Vector3<f64>,
    ) -> Vector3<f64> {
        let t = &pose.trig;
        let arm = self.arm.mass_matrix(t);
        let mut out = Vector3::new(
            arm[(0, 0)] * a.x,
            arm[(1, 1)] * a.y + arm[(1, 2)] * a.z,
            arm[(1, 2)] * a.y + arm[(2, 2)] * a.z,
        ) + self.arm.coriolis_product(t, qd, v);
        if self.payload_kg > 0.0 {
            out += pose.jacobian.transpose() * (pose.jacobian * a + jdot_v) * self.payload_kg;
        }
        out
    }

    /// All model terms at (q, qd).
    #[inline]
    pub fn terms(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> ModelTerms {
        let pose = self.pose_terms(q);
        let motion = self.motion_terms(&pose, qd);
        ModelTerms {
            x_m: pose.x_m,
            jacobian: pose.jacobian,
            jacobian_dot: motion.jacobian_dot,
            mass: motion.mass,
            coriolis: motion.coriolis,
            gravity: pose.gravity,
            singularity_measure: pose.singularity_measure,
        }
    }
}
