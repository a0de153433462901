//! The start-up interpolation (12): over the first t1 seconds the desired motion is blended
//! linearly from the pose where the robot was found, so the first torque is no impulse.

use crate::reference::RefSample;
use nalgebra::Vector3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartupInterpolation {
    anchor_m: Vector3<f64>,
    duration_s: f64,
}

impl StartupInterpolation {
    /// `anchor_m` is x0, the measured pose at start; `duration_s` is t1 (0 disables).
    pub fn new(anchor_m: Vector3<f64>, duration_s: f64) -> Self {
        Self {
            anchor_m,
            duration_s,
        }
    }

    pub fn is_active(&self, t_s: f64) -> bool {
        t_s < self.duration_s
    }

    /// (12) with x0 = anchor, xdot_0 = xddot_0 = 0: every term is scaled by t / t1.
    #[inline]
    pub fn apply(&self, t_s: f64, desired: &RefSample) -> RefSample {
        if !self.is_active(t_s) {
            return *desired;
        }
        let ratio = (t_s / self.duration_s).max(0.0);
        RefSample {
            x_m: self.anchor_m + (desired.x_m - self.anchor_m) * ratio,
            v_m_per_s: desired.v_m_per_s * ratio,
            a_m_per_s2: desired.a_m_per_s2 * ratio,
        }
    }
}
