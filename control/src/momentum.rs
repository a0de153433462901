//! Generalized momentum observer (De Luca, Haddadin): r = K_O (p - integral of
//! (tau + C^T qd - G + r) - p0) with p = M qd. Needs no joint acceleration and no M^-1;
//! r tends to the external (lumped) joint torque with first-order dynamics of gain K_O.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::PhantomModel;
use steady_model::validate::{InvalidValue, positive};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentumObserver {
    gain_per_s: f64,
    period_s: f64,
    integral: Vector3<f64>,
    initial_momentum: Option<Vector3<f64>>,
    residual_nm: Vector3<f64>,
}

impl MomentumObserver {
    /// `gain_per_s` is K_O = k I: the residual's bandwidth in rad/s. The forward-Euler
    /// update r_k = r_(k-1) + k Ts (tau_ext - r_(k-1)) converges without ringing only for
    /// k Ts < 1, so larger gains are refused.
    pub fn new(gain_per_s: f64, period_s: f64) -> Result<Self, ControlError> {
        positive("momentum_observer_gain", gain_per_s)?;
        positive("period_s", period_s)?;
        if gain_per_s * period_s >= 1.0 {
            return Err(InvalidValue::OutOfRange {
                name: "momentum_observer_gain",
                value: gain_per_s,
                reason: "gain times period must stay below 1",
            }
            .into());
        }
        Ok(Self {
            gain_per_s,
            period_s,
            integral: Vector3::zeros(),
            initial_momentum: None,
            residual_nm: Vector3::zeros(),
        })
    }

    /// The estimate of tau_ext (the same sign as the NDOB's tau_dist): -m g J_y^T for a
    /// payload at rest.
    pub fn residual_nm(&self) -> &Vector3<f64> {
        &self.residual_nm
    }

    /// One sample: q and qd now, `tau_nm` the torque applied over the last period.
    #[inline]
    pub fn update(
        &mut self,
        estimated_model: &PhantomModel,
        q_rad: &Vector3<f64>,
        qd_rad_per_s: &Vector3<f64>,
        tau_nm: &Vector3<f64>,
    ) -> Vector3<f64> {
        let terms = estimated_model.terms(q_rad, qd_rad_per_s);
        let momentum = terms.mass * qd_rad_per_s;
        let p0 = *self.initial_momentum.get_or_insert(momentum);
        let rate =
            tau_nm + terms.coriolis.transpose() * qd_rad_per_s - terms.gravity + self.residual_nm;
        self.integral += rate * self.period_s;
        self.residual_nm = (momentum - self.integral - p0) * self.gain_per_s;
        self.residual_nm
    }
}
