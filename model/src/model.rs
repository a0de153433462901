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
        self.terms(q, &Vector3::zeros()).mass
    }

    /// C(q, qd) with C qd the Coriolis and centrifugal torque.
    pub fn coriolis_matrix(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
        self.terms(q, qd).coriolis
    }

    pub fn gravity(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.terms(q, &Vector3::zeros()).gravity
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

    /// What forward dynamics needs, and only that: M(q), the bias C(q, qd) qd + G(q),
    /// and J(q) for mapping an external force. Used by the plant integrator, where it runs
    /// 4 times per RK4 step.
    #[inline]
    pub fn forward_dynamics_terms(
        &self,
        q: &Vector3<f64>,
        qd: &Vector3<f64>,
    ) -> (Matrix3<f64>, Vector3<f64>, Matrix3<f64>) {
        self.forward_dynamics_terms_at(&JointTrig::new(q), qd)
    }

    /// [`forward_dynamics_terms`](Self::forward_dynamics_terms) from precomputed trig.
    #[inline]
    pub fn forward_dynamics_terms_at(
        &self,
        t: &JointTrig,
        qd: &Vector3<f64>,
    ) -> (Matrix3<f64>, Vector3<f64>, Matrix3<f64>) {
        let t = *t;
        let jacobian = self.kinematics.jacobian(&t);
        let mut mass = self.arm.mass_matrix(&t);
        let mut bias = self.arm.coriolis_torque(&t, qd) + self.arm.gravity(&t);
        let m = self.payload_kg;
        if m > 0.0 {
            let jt = jacobian.transpose();
            mass += m * jt * jacobian;
            let tip_accel = self.kinematics.jacobian_dot_qdot(&t, qd);
            bias += m * (jt * (tip_accel + Vector3::new(0.0, self.gravity_mps2(), 0.0)));
        }
        (mass, bias, jacobian)
    }

    /// All model terms at (q, qd). The payload adds m J^T J to M, m J^T Jdot to C (a
    /// valid factorisation: Mdot - 2C stays skew) and m g J_y^T to G.
    #[inline]
    pub fn terms(&self, q: &Vector3<f64>, qd: &Vector3<f64>) -> ModelTerms {
        let t = JointTrig::new(q);
        let jacobian = self.kinematics.jacobian(&t);
        let jacobian_dot = self.kinematics.jacobian_dot(&t, qd);
        let mut mass = self.arm.mass_matrix(&t);
        let mut coriolis = self.arm.coriolis_matrix(&t, qd);
        let mut gravity = self.arm.gravity(&t);
        let m = self.payload_kg;
        if m > 0.0 {
            let jt = jacobian.transpose();
            mass += m * jt * jacobian;
            coriolis += m * jt * jacobian_dot;
            gravity += m * self.gravity_mps2() * jacobian.row(1).transpose();
        }
        ModelTerms {
            x_m: self.kinematics.position(&t),
            jacobian,
            jacobian_dot,
            mass,
            coriolis,
            gravity,
            singularity_measure: self.kinematics.singularity_measure(&t),
        }
    }
}
