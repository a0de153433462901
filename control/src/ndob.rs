//! Nonlinear disturbance observer (NDOB), the paper's reference for the lumped
//! disturbance of (2): tau_dist = M qdd + C qd + G - tau.
//!
//! zdot = -L z + L (C qd + G - tau - p), d_hat = z + p, with L = X^-1 M^-1 and p = X^-1 qd,
//! X^-1 = c I. Backward Euler makes the update (M + Ts c I) z_k = M z_(k-1) + Ts c w:
//! stable for any c > 0, and no inverse of M is formed.

use crate::error::ControlError;
use nalgebra::{Matrix3, Vector3};
use steady_model::PhantomModel;
use steady_model::validate::positive;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ndob {
    gain_kg_m2_per_s: f64,
    period_s: f64,
    z: Vector3<f64>,
    started: bool,
    disturbance_nm: Vector3<f64>,
}

impl Ndob {
    /// `gain_kg_m2_per_s` is c = X^-1; the observer's joint bandwidth is about c / M
    /// (c = 0.05 gives 14 to 50 rad/s over the PHANTOM's inertias).
    pub fn new(gain_kg_m2_per_s: f64, period_s: f64) -> Result<Self, ControlError> {
        positive("ndob_gain", gain_kg_m2_per_s)?;
        positive("period_s", period_s)?;
        Ok(Self {
            gain_kg_m2_per_s,
            period_s,
            z: Vector3::zeros(),
            started: false,
            disturbance_nm: Vector3::zeros(),
        })
    }

    /// The estimate of tau_dist in joint space, N m. For a payload at rest it tends to
    /// -m g J_y^T: the payload pulls against the commanded torque.
    pub fn disturbance_nm(&self) -> &Vector3<f64> {
        &self.disturbance_nm
    }

    /// The same estimate as the Cartesian force that would cancel it, -J^-T d_hat, so it
    /// can be set beside Git's learned force u.
    pub fn compensating_force_n(&self, jacobian: &Matrix3<f64>) -> Vector3<f64> {
        jacobian
            .transpose()
            .try_inverse()
            .map(|jt_inv| -(jt_inv * self.disturbance_nm))
            .unwrap_or_else(Vector3::zeros)
    }

    /// One sample: q and qd measured now, `tau_nm` the torque applied over the last period.
    #[inline]
    pub fn update(
        &mut self,
        estimated_model: &PhantomModel,
        q_rad: &Vector3<f64>,
        qd_rad_per_s: &Vector3<f64>,
        tau_nm: &Vector3<f64>,
    ) -> Vector3<f64> {
        let c = self.gain_kg_m2_per_s;
        let p = qd_rad_per_s * c;
        if !self.started {
            self.z = -p;
            self.started = true;
        } else {
            let terms = estimated_model.terms(q_rad, qd_rad_per_s);
            let w = terms.coriolis * qd_rad_per_s + terms.gravity - tau_nm - p;
            let lhs = terms.mass + Matrix3::identity() * (self.period_s * c);
            let rhs = terms.mass * self.z + w * (self.period_s * c);
            if let Some(chol) = lhs.cholesky() {
                self.z = chol.solve(&rhs);
            }
        }
        self.disturbance_nm = self.z + p;
        self.disturbance_nm
    }
}
