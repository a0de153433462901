//! The start-up interpolation (12): over the first t1 seconds the desired motion is blended
//! linearly from the pose where the robot was found, so the first torque is no impulse.

use crate::reference::RefSample;
use nalgebra::Vector3;

/// What the desired velocity and acceleration are while (12) runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StartupVelocity {
    /// (12) as printed: xdot_d and xddot_d scaled by t / t1 like x_d. For a set-point that
    /// leaves xdot_d = 0 while x_d moves, so the damping holds the tool back, it lags the
    /// ramp, and Git learns from that lag a force that is not there.
    #[default]
    Scaled,
    /// The derivatives of the interpolated x_d itself: xdot_d = xdot r + (x_d - x0) / t1,
    /// xddot_d = xddot r + 2 xdot / t1 (r = t / t1), so the damping follows the ramp.
    Interpolated,
}

impl StartupVelocity {
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "scaled" => Some(Self::Scaled),
            "interpolated" => Some(Self::Interpolated),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Scaled => "scaled",
            Self::Interpolated => "interpolated",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartupInterpolation {
    anchor_m: Vector3<f64>,
    duration_s: f64,
    velocity: StartupVelocity,
}

impl StartupInterpolation {
    /// `anchor_m` is x0, the measured pose at start; `duration_s` is t1 (0 disables).
    pub fn new(anchor_m: Vector3<f64>, duration_s: f64) -> Self {
        Self {
            anchor_m,
            duration_s,
            velocity: StartupVelocity::Scaled,
        }
    }

    pub fn with_velocity(self, velocity: StartupVelocity) -> Self {
        Self { velocity, ..self }
    }

    pub fn is_active(&self, t_s: f64) -> bool {
        t_s < self.duration_s
    }

    /// (12) with x0 = anchor, xdot_0 = xddot_0 = 0: x_d scaled by t / t1, and its
    /// derivatives as `StartupVelocity` says.
    #[inline]
    pub fn apply(&self, t_s: f64, desired: &RefSample) -> RefSample {
        if !self.is_active(t_s) {
            return *desired;
        }
        let ratio = (t_s / self.duration_s).max(0.0);
        let x_m = self.anchor_m + (desired.x_m - self.anchor_m) * ratio;
        match self.velocity {
            StartupVelocity::Scaled => RefSample {
                x_m,
                v_m_per_s: desired.v_m_per_s * ratio,
                a_m_per_s2: desired.a_m_per_s2 * ratio,
            },
            StartupVelocity::Interpolated => RefSample {
                x_m,
                v_m_per_s: desired.v_m_per_s * ratio
                    + (desired.x_m - self.anchor_m) / self.duration_s,
                a_m_per_s2: desired.a_m_per_s2 * ratio
                    + desired.v_m_per_s * (2.0 / self.duration_s),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolated_velocity_is_the_derivative_of_the_interpolated_position() {
        let anchor = Vector3::new(0.0, 0.0, 0.0);
        // A reference moving at a constant velocity from x = (0.01, 0.04, 0).
        let at = |t: f64| RefSample {
            x_m: Vector3::new(0.01, 0.04, 0.0) + Vector3::new(0.002, -0.001, 0.0) * t,
            v_m_per_s: Vector3::new(0.002, -0.001, 0.0),
            a_m_per_s2: Vector3::zeros(),
        };
        let scaled = StartupInterpolation::new(anchor, 2.0);
        let consistent = scaled.with_velocity(StartupVelocity::Interpolated);
        let h = 1e-6;
        for t in [0.1, 0.7, 1.5, 1.9] {
            let x = |t: f64| consistent.apply(t, &at(t)).x_m;
            let numeric_v = (x(t + h) - x(t - h)) / (2.0 * h);
            let v = consistent.apply(t, &at(t)).v_m_per_s;
            assert!((v - numeric_v).norm() < 1e-8, "t = {t}: {v} vs {numeric_v}");
            let vel = |t: f64| consistent.apply(t, &at(t)).v_m_per_s;
            let numeric_a = (vel(t + h) - vel(t - h)) / (2.0 * h);
            let a = consistent.apply(t, &at(t)).a_m_per_s2;
            assert!((a - numeric_a).norm() < 1e-6, "t = {t}: {a} vs {numeric_a}");
            // The paper's form: x_d the same, xdot_d only scaled.
            let paper = scaled.apply(t, &at(t));
            assert_eq!(paper.x_m, consistent.apply(t, &at(t)).x_m);
            assert_eq!(paper.v_m_per_s, at(t).v_m_per_s * (t / 2.0));
        }
        // A set-point: (12) as printed keeps xdot_d = 0 while x_d moves 20 mm/s.
        let set_point = RefSample {
            x_m: Vector3::new(0.0, 0.04, 0.0),
            v_m_per_s: Vector3::zeros(),
            a_m_per_s2: Vector3::zeros(),
        };
        assert_eq!(scaled.apply(1.0, &set_point).v_m_per_s, Vector3::zeros());
        assert!(
            (consistent.apply(1.0, &set_point).v_m_per_s - Vector3::new(0.0, 0.02, 0.0)).norm()
                < 1e-15
        );
        // After t1 both are the reference itself.
        assert_eq!(consistent.apply(2.5, &at(2.5)), at(2.5));
    }
}
