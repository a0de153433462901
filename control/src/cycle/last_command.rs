//! What the cycle last sent the plant, and the last torque the monitor passed: a fault or
//! a stop fades from that one, and a lockstep plant that lost a command gets it again.

use nalgebra::Vector3;

#[derive(Debug, Clone, Copy, Default)]
pub(super) struct LastCommand {
    /// The last torque the safety monitor passed while driving.
    passed_nm: Vector3<f64>,
    /// The last command as sent: its DAC codes and the torque they were computed from.
    dac_codes: [i32; 3],
    tau_nm: Vector3<f64>,
}

impl LastCommand {
    pub(super) fn passed(&mut self, tau_nm: Vector3<f64>) {
        self.passed_nm = tau_nm;
    }

    /// The last passed torque scaled by the ramp's level.
    pub(super) fn faded_nm(&self, level: f64) -> Vector3<f64> {
        self.passed_nm * level
    }

    pub(super) fn sent(&mut self, dac_codes: [i32; 3], tau_nm: Vector3<f64>) {
        self.dac_codes = dac_codes;
        self.tau_nm = tau_nm;
    }

    pub(super) fn dac_codes(&self) -> [i32; 3] {
        self.dac_codes
    }

    pub(super) fn tau_nm(&self) -> Vector3<f64> {
        self.tau_nm
    }
}
