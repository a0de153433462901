//! Joint velocity from quantised joint angles: a backward difference smoothed by a
//! first-order low-pass, because the plant speaks encoder counts and has no tachometer.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, positive};

/// One encoder count on joint 1 at 1 kHz is a raw velocity step of 0.115 rad/s; the
/// filter trades that noise against phase lag. The default cutoff of 100 Hz lags by
/// about 1.6 ms, well inside the 38 Hz damping pole of Dm = 12.4 on the lightest axis.
pub const DEFAULT_VELOCITY_CUTOFF_HZ: f64 = 100.0;

/// Past this many periods the gap is treated as this long: the estimate is stale anyway.
const MAX_PERIODS: u32 = 1000;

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

    /// Feeds one sample taken `periods` periods after the previous one (1 unless samples
    /// were missed); the first sample after a reset reads as zero velocity. The difference
    /// is divided by the real interval: a sample that arrives after a missed one spans two
    /// periods, and dividing by one would double the velocity the damping acts on.
    #[inline]
    pub fn update(&mut self, q_rad: &Vector3<f64>, periods: u32) -> Vector3<f64> {
        if let Some(last) = self.last_q_rad {
            let (interval_s, alpha) = if periods <= 1 {
                (self.period_s, self.alpha)
            } else {
                // The same lag over n periods: 1 - (1 - alpha)^n.
                let n = periods.min(MAX_PERIODS);
                (
                    self.period_s * n as f64,
                    1.0 - (1.0 - self.alpha).powi(n as i32),
                )
            };
            let raw = (q_rad - last) / interval_s;
            self.qd_rad_per_s += (raw - self.qd_rad_per_s) * alpha;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A ramp at 0.5 rad/s sampled at 1 kHz, with every third sample missed as a
    /// free-running plant's clock slipping past the loop's can make it.
    #[test]
    fn a_missed_sample_does_not_inflate_the_velocity() {
        let (period_s, rate) = (0.001, 0.5);
        let mut skipping = VelocityFilter::new(DEFAULT_VELOCITY_CUTOFF_HZ, period_s).unwrap();
        let mut every = skipping;
        let mut last_taken = 0u32;
        for k in 0..=600u32 {
            let q = Vector3::repeat(rate * period_s * k as f64);
            every.update(&q, 1);
            if k % 3 != 2 {
                skipping.update(&q, (k - last_taken).max(1));
                last_taken = k;
            }
        }
        // Both settle on the true rate; dividing by one period would read about 0.75.
        assert!(
            (every.velocity().x - rate).abs() < 1e-9,
            "{}",
            every.velocity().x
        );
        assert!(
            (skipping.velocity().x - rate).abs() < 1e-9,
            "{}",
            skipping.velocity().x
        );
    }

    #[test]
    fn one_period_is_the_plain_backward_difference_bit_for_bit() {
        let mut f = VelocityFilter::new(DEFAULT_VELOCITY_CUTOFF_HZ, 0.001).unwrap();
        f.update(&Vector3::zeros(), 1);
        let q = Vector3::new(1e-4, -2e-4, 3e-4);
        let got = f.update(&q, 1);
        let want = (q / 0.001) * f.alpha;
        assert_eq!(got, want);
    }

    #[test]
    fn two_periods_apply_the_lag_of_two_periods() {
        let a = VelocityFilter::new(DEFAULT_VELOCITY_CUTOFF_HZ, 0.001).unwrap();
        let (mut once, mut twice) = (a, a);
        for f in [&mut once, &mut twice] {
            f.update(&Vector3::zeros(), 1);
        }
        // A step to a constant velocity of 1 rad/s held over two periods.
        once.update(&Vector3::repeat(0.002), 2);
        twice.update(&Vector3::repeat(0.001), 1);
        twice.update(&Vector3::repeat(0.002), 1);
        assert!((once.velocity().x - twice.velocity().x).abs() < 1e-12);
    }
}
