//! Joint velocity from quantised joint angles: a backward difference smoothed by a
//! first-order low-pass, because the plant speaks encoder counts and has no tachometer.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, positive};

/// One encoder count on joint 1 at 1 kHz is a raw velocity step of 0.115 rad/s; the
/// filter trades that noise against phase lag. The default cutoff of 100 Hz lags by
/// about 1.6 ms, well inside the 38 Hz damping pole of Dm = 12.4 on the lightest axis.
pub const DEFAULT_VELOCITY_CUTOFF_HZ: f64 = 100.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityFilter {
    /// Exact discretisation of the first-order lag: alpha = 1 - exp(-2 pi fc Ts).
    alpha: f64,
    period_s: f64,
    last_q_rad: Option<Vector3<f64>>,
    qd_rad_per_s: Vector3<f64>,
}

impl VelocityFilter {
    pub fn new(cutoff_hz: f64, period_s: f64) -> Result<Self, ControlError> {
        positive("velocity_cutoff_hz", cutoff_hz)?;
        positive("period_s", period_s)?;
        if cutoff_hz * period_s >= 0.5 {
            return Err(InvalidValue::OutOfRange {
                name: "velocity_cutoff_hz",
                value: cutoff_hz,
                reason: "must be below the Nyquist frequency 1 / (2 period_s)",
            }
            .into());
        }
        let alpha = 1.0 - (-std::f64::consts::TAU * cutoff_hz * period_s).exp();
        Ok(Self {
            alpha,
            period_s,
            last_q_rad: None,
            qd_rad_per_s: Vector3::zeros(),
        })
    }

    /// Feeds one sample; the first sample after a reset reads as zero velocity.
    #[inline]
    pub fn update(&mut self, q_rad: &Vector3<f64>) -> Vector3<f64> {
        if let Some(last) = self.last_q_rad {
            let raw = (q_rad - last) / self.period_s;
            self.qd_rad_per_s += (raw - self.qd_rad_per_s) * self.alpha;
        }
        self.last_q_rad = Some(*q_rad);
        self.qd_rad_per_s
    }

    pub fn reset(&mut self) {
        self.last_q_rad = None;
        self.qd_rad_per_s = Vector3::zeros();
    }

    pub fn velocity(&self) -> &Vector3<f64> {
        &self.qd_rad_per_s
    }
}
