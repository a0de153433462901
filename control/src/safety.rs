//! Safety limits checked on every cycle's output, pure like the controller: the output
//! and the time step in, the torque that may be sent (and the fault, if one) out. No IO,
//! no allocation. The daemon latches a fault and ramps the last safe torque to zero.
//!
//! Limits are of two kinds. Saturations shape the torque and are never faults: the peak
//! joint torque and the torque rate. Violations are faults: a non-finite value, the
//! Cartesian force, the workspace box, the end-effector speed and the learned term. How
//! long a joint may carry more than its continuous torque is the motor's heat
//! (`thermal`, stepped by the control cycle with the torque it sends), not a clock.

use crate::ControlOutput;
use crate::thermal::MotorThermal;
use nalgebra::Vector3;
use steady_model::TorqueLimits;
use steady_model::validate::{InvalidValue, finite, positive};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyLimits {
    pub torque: TorqueLimits,
    /// The motors' heat: a winding at its maximum temperature is a fault.
    pub thermal: MotorThermal,
    /// |D(xd_d - xd) + gamma K e + u|, the Cartesian force the law asks for.
    pub force_max_n: f64,
    pub workspace_min_m: Vector3<f64>,
    pub workspace_max_m: Vector3<f64>,
    /// |J qd|.
    pub speed_max_m_per_s: f64,
    /// |u|: a learned term this large is not a tool's weight.
    pub learned_force_max_n: f64,
    /// Per joint; bounds how fast the torque may change.
    pub torque_rate_max_nm_per_s: f64,
}

impl Default for SafetyLimits {
    /// The motors' ratings; the marketed 8.5 N peak force; a box around the working region
    /// (the set-points and the concave square lie well inside); 1 m/s; 6 N, above Git's own 5 N saturation; 100 N m/s (0.1 N m per ms).
    fn default() -> Self {
        Self {
            torque: TorqueLimits::default(),
            thermal: MotorThermal::default(),
            force_max_n: 8.5,
            workspace_min_m: Vector3::new(-0.15, -0.10, -0.10),
            workspace_max_m: Vector3::new(0.15, 0.15, 0.15),
            speed_max_m_per_s: 1.0,
            learned_force_max_n: 6.0,
            torque_rate_max_nm_per_s: 100.0,
        }
    }
}

impl SafetyLimits {
    /// The paper's simulations: an ideal actuator with no ratings, the monitor's limits
    /// far beyond anything the law asks for. Only for reproducing those figures; a run
    /// with the daemon's limits (the default) shows where steadyd would have stopped.
    pub fn ideal_actuator() -> Self {
        const FAR: f64 = 1e9;
        Self {
            torque: TorqueLimits {
                continuous_nm: Vector3::repeat(FAR),
                peak_nm: Vector3::repeat(FAR),
            },
            thermal: MotorThermal::default(),
            force_max_n: FAR,
            workspace_min_m: Vector3::repeat(-FAR),
            workspace_max_m: Vector3::repeat(FAR),
            speed_max_m_per_s: FAR,
            learned_force_max_n: FAR,
            torque_rate_max_nm_per_s: FAR,
        }
    }

    pub fn validate(&self) -> Result<(), InvalidValue> {
        for i in 0..3 {
            positive("torque.continuous_nm", self.torque.continuous_nm[i])?;
            positive("torque.peak_nm", self.torque.peak_nm[i])?;
            if self.torque.peak_nm[i] < self.torque.continuous_nm[i] {
                return Err(InvalidValue::OutOfRange {
                    name: "torque.peak_nm",
                    value: self.torque.peak_nm[i],
                    reason: "must not be below the continuous torque",
                });
            }
            finite("workspace_min_m", self.workspace_min_m[i])?;
            finite("workspace_max_m", self.workspace_max_m[i])?;
            if self.workspace_min_m[i] >= self.workspace_max_m[i] {
                return Err(InvalidValue::OutOfRange {
                    name: "workspace_max_m",
                    value: self.workspace_max_m[i],
                    reason: "must be above workspace_min_m on every axis",
                });
            }
        }
        self.thermal.validate()?;
        positive("force_max_n", self.force_max_n)?;
        positive("speed_max_m_per_s", self.speed_max_m_per_s)?;
        positive("learned_force_max_n", self.learned_force_max_n)?;
        positive("torque_rate_max_nm_per_s", self.torque_rate_max_nm_per_s)?;
        Ok(())
    }
}

/// Why the monitor stopped the arm; `value` is what it measured, in the limit's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafetyFault {
    NonFinite,
    /// Joint `joint`'s motor winding at its maximum temperature, as the heat model says.
    MotorHot {
        joint: usize,
        winding_c: f64,
        max_c: f64,
    },
    Force {
        force_n: f64,
    },
    /// Axis 0, 1, 2 = x, y, z.
    Workspace {
        axis: usize,
        x_m: f64,
    },
    Speed {
        speed_m_per_s: f64,
    },
    LearnedForce {
        force_n: f64,
    },
}

impl core::fmt::Display for SafetyFault {
    /// Formats without allocating, so the RT thread can write it into a fixed buffer.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        const AXES: [char; 3] = ['x', 'y', 'z'];
        match *self {
            Self::NonFinite => write!(f, "a measurement or a torque was not finite"),
            Self::MotorHot {
                joint,
                winding_c,
                max_c,
            } => write!(
                f,
                "joint {} motor winding at {winding_c:.0} degC, its maximum {max_c:.0} degC: the tool is too heavy to hold this long",
                joint + 1
            ),
            Self::Force { force_n } => write!(f, "Cartesian force {force_n:.2} N above its limit"),
            Self::Workspace { axis, x_m } => write!(
                f,
                "end effector {} = {:.1} mm outside the workspace box",
                AXES[axis.min(2)],
                x_m * 1e3
            ),
            Self::Speed { speed_m_per_s } => {
                write!(
                    f,
                    "end-effector speed {speed_m_per_s:.3} m/s above its limit"
                )
            }
            Self::LearnedForce { force_n } => {
                write!(f, "learned force {force_n:.2} N above its bound")
            }
        }
    }
}

/// What may be sent this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyVerdict {
    /// The torque after the peak and rate saturations.
    pub tau_nm: Vector3<f64>,
    /// A saturation shaped the torque this cycle.
    pub saturated: bool,
    pub fault: Option<SafetyFault>,
}

#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    limits: SafetyLimits,
    last_tau_nm: Vector3<f64>,
}

impl SafetyMonitor {
    pub fn new(limits: SafetyLimits) -> Result<Self, InvalidValue> {
        limits.validate()?;
        Ok(Self {
            limits,
            last_tau_nm: Vector3::zeros(),
        })
    }

    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// Starts again from `tau_nm` (what the amplifiers hold now).
    pub fn reset(&mut self, tau_nm: Vector3<f64>) {
        self.last_tau_nm = tau_nm;
    }

    /// One cycle. On a fault the returned torque is the last one sent, unchanged: the
    /// caller ramps it down.
    pub fn check(&mut self, out: &ControlOutput, dt_s: f64) -> SafetyVerdict {
        let held = SafetyVerdict {
            tau_nm: self.last_tau_nm,
            saturated: false,
            fault: None,
        };
        let fault = |fault| SafetyVerdict {
            fault: Some(fault),
            ..held
        };
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !(finite(&out.tau_nm)
            && finite(&out.x_m)
            && finite(&out.xdot_m_per_s)
            && finite(&out.cartesian_force_n)
            && finite(&out.learned_force_n))
            || out.flags.invalid_measurement
        {
            return fault(SafetyFault::NonFinite);
        }
        let l = &self.limits;
        let learned = out.learned_force_n.norm();
        if learned > l.learned_force_max_n {
            return fault(SafetyFault::LearnedForce { force_n: learned });
        }
        for axis in 0..3 {
            let x = out.x_m[axis];
            if x < l.workspace_min_m[axis] || x > l.workspace_max_m[axis] {
                return fault(SafetyFault::Workspace { axis, x_m: x });
            }
        }
        let speed = out.xdot_m_per_s.norm();
        if speed > l.speed_max_m_per_s {
            return fault(SafetyFault::Speed {
                speed_m_per_s: speed,
            });
        }
        let force = out.cartesian_force_n.norm();
        if force > l.force_max_n {
            return fault(SafetyFault::Force { force_n: force });
        }

        let max_step = l.torque_rate_max_nm_per_s * dt_s;
        let mut tau = out.tau_nm;
        let mut saturated = false;
        for j in 0..3 {
            let peak = l.torque.peak_nm[j];
            let wanted = tau[j].clamp(-peak, peak);
            let last = self.last_tau_nm[j];
            tau[j] = wanted.clamp(last - max_step, last + max_step);
            saturated |= tau[j] != out.tau_nm[j];
        }
        self.last_tau_nm = tau;
        SafetyVerdict {
            tau_nm: tau,
            saturated,
            fault: None,
        }
    }
}
