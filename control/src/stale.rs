//! Stale tolerance by time, not by count: the live loop's rule for a cycle without a new
//! encoder sample. A missed sample holds the last torque and leaves the controller
//! untouched (learning frozen, the reference not advanced); a fault is due once no sample
//! has come for `timeout_ns`. Times are given, never read: this stays a pure function.

use crate::controller::{ControlOutput, GitImpedanceController, Measurement};
use crate::reference::Reference;
use nalgebra::Vector3;

#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StaleError {
    #[error("stale timeout {timeout_ns} ns must be at least one period ({period_ns} ns)")]
    Timeout { timeout_ns: i64, period_ns: i64 },
}

/// A cycle without a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Miss {
    /// Within the timeout: the last torque again, nothing learned.
    Held {
        tau_nm: Vector3<f64>,
        silent_ns: i64,
    },
    /// No sample for the whole timeout: the caller latches a fault (the torque is the
    /// last one, for the caller's ramp).
    TimedOut {
        tau_nm: Vector3<f64>,
        silent_ns: i64,
    },
}

/// The last sample's time and the last torque, between cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaleHold {
    timeout_ns: i64,
    last_sample_ns: Option<i64>,
    last_tau_nm: Vector3<f64>,
}

impl StaleHold {
    pub fn new(timeout_ns: i64, period_ns: i64) -> Result<Self, StaleError> {
        if timeout_ns < period_ns || period_ns <= 0 {
            return Err(StaleError::Timeout {
                timeout_ns,
                period_ns,
            });
        }
        Ok(Self {
            timeout_ns,
            last_sample_ns: None,
            last_tau_nm: Vector3::zeros(),
        })
    }

    pub fn timeout_ns(&self) -> i64 {
        self.timeout_ns
    }

    /// Time since the last sample at `now_ns` (0 before the first).
    pub fn silent_ns(&self, now_ns: i64) -> i64 {
        self.last_sample_ns.map_or(0, |t| now_ns - t)
    }

    /// Replaces the torque held on the next missed sample (a ramp scaling it down).
    pub fn set_held_torque(&mut self, tau_nm: Vector3<f64>) {
        self.last_tau_nm = tau_nm;
    }

    /// A cycle with a fresh sample at `now_ns`: the controller steps.
    pub fn step<R: Reference>(
        &mut self,
        controller: &mut GitImpedanceController<R>,
        measurement: &Measurement,
        now_ns: i64,
    ) -> ControlOutput {
        let out = controller.step(measurement);
        self.last_sample_ns = Some(now_ns);
        self.last_tau_nm = out.tau_nm;
        out
    }

    /// A cycle without a sample at `now_ns`: the controller is not touched. Before the
    /// first sample there is nothing to time out (the loop is still waiting).
    pub fn miss(&self, now_ns: i64) -> Miss {
        let silent_ns = self.silent_ns(now_ns);
        let tau_nm = self.last_tau_nm;
        if self.last_sample_ns.is_some() && silent_ns >= self.timeout_ns {
            Miss::TimedOut { tau_nm, silent_ns }
        } else {
            Miss::Held { tau_nm, silent_ns }
        }
    }
}
