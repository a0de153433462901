//! Desired motions. A reference is any function of time returning position, velocity and
//! acceleration; the set-point, the paper's concave square (33) and a smooth transition
//! between two set-points are provided.

use crate::error::ControlError;
use nalgebra::Vector3;
use std::f64::consts::TAU;
use steady_model::validate::{finite_vector, positive};

/// Desired x_d, xdot_d, xddot_d in the paper's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefSample {
    pub x_m: Vector3<f64>,
    pub v_m_per_s: Vector3<f64>,
    pub a_m_per_s2: Vector3<f64>,
}

impl RefSample {
    pub fn at_rest(x_m: Vector3<f64>) -> Self {
        Self {
            x_m,
            v_m_per_s: Vector3::zeros(),
            a_m_per_s2: Vector3::zeros(),
        }
    }
}

/// A desired motion as a function of the time since it started.
pub trait Reference {
    fn sample(&self, t_s: f64) -> RefSample;
}

impl<F: Fn(f64) -> RefSample> Reference for F {
    fn sample(&self, t_s: f64) -> RefSample {
        self(t_s)
    }
}

/// Hold a fixed point: x_d constant, xdot_d = xddot_d = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint(pub Vector3<f64>);

impl Reference for SetPoint {
    fn sample(&self, _t_s: f64) -> RefSample {
        RefSample::at_rest(self.0)
    }
}

/// The concave square (33): x = R cos^3 theta, y = R sin^3 theta + R, z = 0, with
/// theta = 2 pi t / period. The paper uses R = 0.02 m and theta = t (period 2 pi s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConcaveSquare {
    radius_m: f64,
    period_s: f64,
    origin_m: Vector3<f64>,
}

impl ConcaveSquare {
    pub fn new(radius_m: f64, period_s: f64, origin_m: Vector3<f64>) -> Result<Self, ControlError> {
        positive("radius_m", radius_m)?;
        positive("period_s", period_s)?;
        finite_vector("origin_m", &origin_m)?;
        Ok(Self {
            radius_m,
            period_s,
            origin_m,
        })
    }

    /// R = 0.02 m, theta = t, centred as in (33).
    pub fn paper() -> Self {
        Self {
            radius_m: 0.02,
            period_s: TAU,
            origin_m: Vector3::zeros(),
        }
    }

    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }
}

impl Reference for ConcaveSquare {
    fn sample(&self, t_s: f64) -> RefSample {
        let (r, w) = (self.radius_m, TAU / self.period_s);
        let (s, c) = (w * t_s).sin_cos();
        let x = Vector3::new(r * c * c * c, r * s * s * s + r, 0.0);
        let v = Vector3::new(-3.0 * r * w * c * c * s, 3.0 * r * w * s * s * c, 0.0);
        let a = Vector3::new(
            r * w * w * (6.0 * c * s * s - 3.0 * c * c * c),
            r * w * w * (6.0 * s * c * c - 3.0 * s * s * s),
            0.0,
        );
        RefSample {
            x_m: x + self.origin_m,
            v_m_per_s: v,
            a_m_per_s2: a,
        }
    }
}

/// From one set-point to another along a quintic (minimum-jerk) blend over `duration_s`:
/// velocity and acceleration are zero at both ends, so the move starts and stops smoothly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    from_m: Vector3<f64>,
    to_m: Vector3<f64>,
    duration_s: f64,
}

impl Transition {
    pub fn new(
        from_m: Vector3<f64>,
        to_m: Vector3<f64>,
        duration_s: f64,
    ) -> Result<Self, ControlError> {
        finite_vector("from_m", &from_m)?;
        finite_vector("to_m", &to_m)?;
        positive("duration_s", duration_s)?;
        Ok(Self {
            from_m,
            to_m,
            duration_s,
        })
    }

    pub fn target_m(&self) -> Vector3<f64> {
        self.to_m
    }
}

impl Reference for Transition {
    fn sample(&self, t_s: f64) -> RefSample {
        let tau = (t_s / self.duration_s).clamp(0.0, 1.0);
        let d = self.to_m - self.from_m;
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / self.duration_s;
        let dds =
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (self.duration_s * self.duration_s);
        RefSample {
            x_m: self.from_m + d * s,
            v_m_per_s: d * ds,
            a_m_per_s2: d * dds,
        }
    }
}

/// The references the daemon can switch between at run time without allocating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StandardReference {
    SetPoint(SetPoint),
    ConcaveSquare(ConcaveSquare),
    Transition(Transition),
}

impl Reference for StandardReference {
    fn sample(&self, t_s: f64) -> RefSample {
        match self {
            Self::SetPoint(r) => r.sample(t_s),
            Self::ConcaveSquare(r) => r.sample(t_s),
            Self::Transition(r) => r.sample(t_s),
        }
    }
}
