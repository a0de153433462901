//! The Cartesian impedance law (7), with the learned term of (9): a pure function of the
//! model terms at the measured state and the desired motion.

use crate::error::ControlError;
use crate::gains::ImpedanceGains;
use crate::git::GravityCompensation;
use crate::reference::RefSample;
use nalgebra::{Matrix3, Vector3};
use steady_model::validate::positive;
use steady_model::{PhantomModel, PoseTerms};

/// How J^-1 is formed near a singularity: exact above `damping_start`, damped least
/// squares J^T (J J^T + lambda^2 I)^-1 below it, lambda growing to `max_damping` as the
/// singularity measure falls to zero. Set-points never need J^-1, so they are unaffected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularityGuard {
    pub damping_start: f64,
    pub max_damping: f64,
}

impl Default for SingularityGuard {
    fn default() -> Self {
        // The paper's workspace sits at a measure of about 0.5; 0.05 is far outside it.
        Self {
            damping_start: 0.05,
            max_damping: 0.02,
        }
    }
}

impl SingularityGuard {
    pub fn validate(&self) -> Result<(), ControlError> {
        positive("damping_start", self.damping_start)?;
        positive("max_damping", self.max_damping)?;
        Ok(())
    }

    /// J^-1 (or its damped form) and whether damping was needed.
    #[inline]
    pub fn inverse(&self, jacobian: &Matrix3<f64>, measure: f64) -> (Matrix3<f64>, bool) {
        if measure >= self.damping_start
            && let Some(inv) = jacobian.try_inverse()
        {
            return (inv, false);
        }
        let closeness = (1.0 - measure / self.damping_start).clamp(0.0, 1.0);
        let lambda = self.max_damping * closeness.max(0.1);
        let jjt = jacobian * jacobian.transpose() + Matrix3::identity() * (lambda * lambda);
        let inv = jjt
            .try_inverse()
            .map(|m| jacobian.transpose() * m)
            .unwrap_or_else(Matrix3::zeros);
        (inv, true)
    }
}

/// One evaluation of the law, with the pieces telemetry wants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceTorque {
    pub tau_nm: Vector3<f64>,
    /// Cartesian force of the impedance and learned terms, D(xd_d - xd) + gamma K e + u.
    pub cartesian_force_n: Vector3<f64>,
    pub jacobian_damped: bool,
}

/// The law's parameters: gains, the learning gain gamma of (9), what G is, and the guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceLaw {
    pub gains: ImpedanceGains,
    pub gamma: f64,
    pub compensation: GravityCompensation,
    pub guard: SingularityGuard,
}

impl ImpedanceLaw {
    /// tau = M J^-1 (xdd_d - Jdot J^-1 xd_d) + C J^-1 xd_d [+ G]
    ///       + J^T [Dm (xd_d - xd) + gamma Km (x_d - x)] + J^T u
    ///
    /// `pose` comes from the controller's estimated `model` at the measured q, `qd` is
    /// the estimated velocity. M, C and Jdot are evaluated only for a moving reference.
    /// G is included with [`GravityCompensation::ModelPlusLearned`]. For a set-point
    /// (xd_d = xdd_d = 0) this reduces to (8), or to (10) with learning.
    #[inline]
    pub fn torque(
        &self,
        model: &PhantomModel,
        pose: &PoseTerms,
        qd_rad_per_s: &Vector3<f64>,
        desired: &RefSample,
        learned_force_n: &Vector3<f64>,
    ) -> ImpedanceTorque {
        let j = &pose.jacobian;
        let xd = j * qd_rad_per_s;
        let force = self
            .gains
            .damping_n_s_per_m()
            .component_mul(&(desired.v_m_per_s - xd))
            + self
                .gains
                .stiffness_n_per_m()
                .component_mul(&(desired.x_m - pose.x_m))
                * self.gamma
            + learned_force_n;
        let mut tau = j.transpose() * force;
        let mut jacobian_damped = false;
        let moving =
            desired.v_m_per_s != Vector3::zeros() || desired.a_m_per_s2 != Vector3::zeros();
        if moving {
            let (j_inv, damped) = self.guard.inverse(j, pose.singularity_measure);
            let qd_d = j_inv * desired.v_m_per_s;
            let jdot_qd_d = model.kinematics().jacobian_dot(&pose.trig, qd_rad_per_s) * qd_d;
            let qdd_d = j_inv * (desired.a_m_per_s2 - jdot_qd_d);
            tau += model.mass_coriolis_product(pose, qd_rad_per_s, &qd_d, &qdd_d, &jdot_qd_d);
            jacobian_damped = damped;
        }
        if self.compensation == GravityCompensation::ModelPlusLearned {
            tau += pose.gravity;
        }
        ImpedanceTorque {
            tau_nm: tau,
            cartesian_force_n: force,
            jacobian_damped,
        }
    }
}
