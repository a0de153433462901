//! Plant-realism extras the control model does not know about: joint friction and the
//! motors' reflected rotor inertia. Both are off unless a plant asks for them.

use crate::error::ModelError;
use crate::validate::{non_negative, positive};
use nalgebra::Vector3;

/// Viscous plus Coulomb friction, with the Coulomb step smoothed by tanh(qd / v_s) so the
/// integrator sees a continuous right-hand side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFriction {
    pub viscous_nm_s_per_rad: Vector3<f64>,
    pub coulomb_nm: Vector3<f64>,
    pub smoothing_rad_per_s: f64,
}

impl Default for JointFriction {
    /// Small values of the order seen on cable-driven haptic arms (a few mN m Coulomb);
    /// not identified on a real PHANTOM 1.5A, so treat them as a realism knob.
    fn default() -> Self {
        Self {
            viscous_nm_s_per_rad: Vector3::repeat(5.0e-4),
            coulomb_nm: Vector3::repeat(5.0e-3),
            smoothing_rad_per_s: 0.01,
        }
    }
}

impl JointFriction {
    pub fn new(
        viscous_nm_s_per_rad: Vector3<f64>,
        coulomb_nm: Vector3<f64>,
        smoothing_rad_per_s: f64,
    ) -> Result<Self, ModelError> {
        for v in viscous_nm_s_per_rad.iter() {
            non_negative("viscous_nm_s_per_rad", *v)?;
        }
        for v in coulomb_nm.iter() {
            non_negative("coulomb_nm", *v)?;
        }
        positive("smoothing_rad_per_s", smoothing_rad_per_s)?;
        Ok(Self {
            viscous_nm_s_per_rad,
            coulomb_nm,
            smoothing_rad_per_s,
        })
    }

    /// Friction torque, acting against the motion (it appears on the left of M qdd + ... = tau).
    #[inline]
    pub fn torque(&self, qd: &Vector3<f64>) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            self.viscous_nm_s_per_rad[i] * qd[i]
                + self.coulomb_nm[i] * (qd[i] / self.smoothing_rad_per_s).tanh()
        })
    }
}

/// Rotor inertia J_m of each motor reflected through its capstan ratio: J_m ratio^2.
pub fn reflected_rotor_inertia(
    rotor_inertia_kg_m2: f64,
    capstan_ratios: &Vector3<f64>,
) -> Result<Vector3<f64>, ModelError> {
    non_negative("rotor_inertia_kg_m2", rotor_inertia_kg_m2)?;
    for r in capstan_ratios.iter() {
        positive("capstan_ratio", *r)?;
    }
    Ok(capstan_ratios.map(|r| rotor_inertia_kg_m2 * r * r))
}
