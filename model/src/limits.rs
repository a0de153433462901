//! Joint-range and actuator limits of the PHANTOM Premium 1.5 (CAD data and motor ratings).

use nalgebra::Vector3;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A reason why a joint configuration is outside the mechanism's range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointLimitViolation {
    /// Joint `joint` (0-based) is at `q_rad`, outside [min, max].
    Range {
        joint: usize,
        q_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    /// The parallelogram's coupling q2 - q3 is outside its range.
    Coupling {
        q2_minus_q3_rad: f64,
        min_rad: f64,
        max_rad: f64,
    },
    NonFinite {
        joint: usize,
    },
}

impl std::fmt::Display for JointLimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let deg = |rad: f64| rad / DEG;
        match *self {
            Self::Range {
                joint,
                q_rad,
                min_rad,
                max_rad,
            } => write!(
                f,
                "q{} = {:.1} deg is outside [{:.0}, {:.0}] deg",
                joint + 1,
                deg(q_rad),
                deg(min_rad),
                deg(max_rad)
            ),
            Self::Coupling {
                q2_minus_q3_rad,
                min_rad,
                max_rad,
            } => write!(
                f,
                "q2 - q3 = {:.1} deg is outside [{:.0}, {:.0}] deg",
                deg(q2_minus_q3_rad),
                deg(min_rad),
                deg(max_rad)
            ),
            Self::NonFinite { joint } => write!(f, "q{} is not a finite number", joint + 1),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub min_rad: Vector3<f64>,
    pub max_rad: Vector3<f64>,
    /// Bounds on q2 - q3 (the elbow angle): -55 deg .. 65 deg.
    pub q2_minus_q3_min_rad: f64,
    pub q2_minus_q3_max_rad: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            min_rad: Vector3::new(-90.0 * DEG, -124.0 * DEG, -29.0 * DEG),
            max_rad: Vector3::new(90.0 * DEG, 119.0 * DEG, 214.0 * DEG),
            q2_minus_q3_min_rad: -55.0 * DEG,
            q2_minus_q3_max_rad: 65.0 * DEG,
        }
    }
}

impl JointLimits {
    /// The first limit `q` violates, if any.
    pub fn violation(&self, q: &Vector3<f64>) -> Option<JointLimitViolation> {
        for joint in 0..3 {
            if !q[joint].is_finite() {
                return Some(JointLimitViolation::NonFinite { joint });
            }
            let (min_rad, max_rad) = (self.min_rad[joint], self.max_rad[joint]);
            if q[joint] < min_rad || q[joint] > max_rad {
                return Some(JointLimitViolation::Range {
                    joint,
                    q_rad: q[joint],
                    min_rad,
                    max_rad,
                });
            }
        }
        let d = q.y - q.z;
        if d < self.q2_minus_q3_min_rad || d > self.q2_minus_q3_max_rad {
            return Some(JointLimitViolation::Coupling {
                q2_minus_q3_rad: d,
                min_rad: self.q2_minus_q3_min_rad,
                max_rad: self.q2_minus_q3_max_rad,
            });
        }
        None
    }

    pub fn contains(&self, q: &Vector3<f64>) -> bool {
        self.violation(q).is_none()
    }
}

/// Joint torque ratings derived from the motors (Maxon RE 25) through the capstan ratios.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLimits {
    pub continuous_nm: Vector3<f64>,
    pub peak_nm: Vector3<f64>,
}

impl Default for TorqueLimits {
    fn default() -> Self {
        Self {
            continuous_nm: Vector3::new(0.380, 0.320, 0.320),
            peak_nm: Vector3::new(1.72, 1.45, 1.45),
        }
    }
}
