//! Conversions between the controller's SI quantities and what a board speaks: encoder
//! counts and DAC codes. Numbers from a public PHANTOM Premium 1.5 driver; the 1.5A may
//! differ, which is why they are data here and never constants in the control law.

use crate::error::ModelError;
use crate::validate::{InvalidValue, positive};
use nalgebra::Vector3;

/// Encoder, capstan and amplifier data of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCalibration {
    /// Counts per motor revolution after quadrature decoding (1024 lines, X4 = 4096).
    pub counts_per_motor_rev: f64,
    /// Motor turns per joint turn (capstan drive).
    pub capstan_ratio: f64,
    /// +1 or -1: sign between joint angle and encoder counts, and between joint torque
    /// and DAC code.
    pub direction: i8,
    /// Encoder reading when the joint is at q = 0.
    pub zero_offset_counts: i64,
    /// Motor torque constant, N m per A.
    pub torque_constant_nm_per_a: f64,
}

/// The analog output stage shared by all joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DacSpec {
    /// Signed DAC width: codes run from -(2^(bits-1) - 1) to 2^(bits-1) - 1.
    pub bits: u32,
    pub full_scale_v: f64,
    /// Amplifier transconductance: +-10 V gives +-5.5 A in the reference driver.
    pub amplifier_a_per_v: f64,
}

impl Default for DacSpec {
    fn default() -> Self {
        Self {
            bits: 16,
            full_scale_v: 10.0,
            amplifier_a_per_v: 0.55,
        }
    }
}

/// Calibration of the whole arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    pub joints: [JointCalibration; 3],
    pub dac: DacSpec,
}

impl Default for Calibration {
    fn default() -> Self {
        let joint = |capstan_ratio, direction| JointCalibration {
            counts_per_motor_rev: 4096.0,
            capstan_ratio,
            direction,
            zero_offset_counts: 0,
            torque_constant_nm_per_a: 0.0234,
        };
        Self {
            joints: [joint(13.3, 1), joint(11.2, -1), joint(11.2, -1)],
            dac: DacSpec::default(),
        }
    }
}

/// A DAC command and whether any joint was clipped to full scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DacCodes {
    pub codes: [i32; 3],
    pub saturated: [bool; 3],
}

impl Calibration {
    pub fn validate(&self) -> Result<(), ModelError> {
        for j in &self.joints {
            positive("counts_per_motor_rev", j.counts_per_motor_rev)?;
            positive("capstan_ratio", j.capstan_ratio)?;
            positive("torque_constant_nm_per_a", j.torque_constant_nm_per_a)?;
            if j.direction != 1 && j.direction != -1 {
                return Err(InvalidValue::OutOfRange {
                    name: "direction",
                    value: j.direction as f64,
                    reason: "must be +1 or -1",
                }
                .into());
            }
        }
        if !(2..=32).contains(&self.dac.bits) {
            return Err(InvalidValue::OutOfRange {
                name: "dac_bits",
                value: self.dac.bits as f64,
                reason: "must be between 2 and 32",
            }
            .into());
        }
        positive("dac_full_scale_v", self.dac.full_scale_v)?;
        positive("amplifier_a_per_v", self.dac.amplifier_a_per_v)?;
        Ok(())
    }

    /// Joint angle of one encoder count, rad.
    pub fn encoder_resolution_rad(&self) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            let j = &self.joints[i];
            std::f64::consts::TAU / (j.counts_per_motor_rev * j.capstan_ratio)
        })
    }

    /// The counts an ideal encoder reads at `q` (truncation toward -inf, as a counter does).
    pub fn counts_from_angle(&self, q_rad: &Vector3<f64>) -> [i64; 3] {
        let res = self.encoder_resolution_rad();
        std::array::from_fn(|i| {
            let j = &self.joints[i];
            (q_rad[i] * j.direction as f64 / res[i]).floor() as i64 + j.zero_offset_counts
        })
    }

    /// Joint angle at the centre of the count interval, rad.
    pub fn angle_from_counts(&self, counts: &[i64; 3]) -> Vector3<f64> {
        let res = self.encoder_resolution_rad();
        Vector3::from_fn(|i, _| {
            let j = &self.joints[i];
            ((counts[i] - j.zero_offset_counts) as f64 + 0.5) * res[i] * j.direction as f64
        })
    }

    fn max_code(&self) -> i32 {
        ((1i64 << (self.dac.bits - 1)) - 1) as i32
    }

    /// Joint torque of one DAC code, N m.
    pub fn dac_resolution_nm(&self) -> Vector3<f64> {
        let volts_per_code = self.dac.full_scale_v / self.max_code() as f64;
        Vector3::from_fn(|i, _| {
            let j = &self.joints[i];
            volts_per_code
                * self.dac.amplifier_a_per_v
                * j.torque_constant_nm_per_a
                * j.capstan_ratio
        })
    }

    /// The largest joint torque the output stage can command, N m.
    pub fn dac_full_scale_nm(&self) -> Vector3<f64> {
        self.dac_resolution_nm() * self.max_code() as f64
    }

    /// Joint torque -> DAC code, rounded to nearest and clipped to full scale. A non-finite
    /// torque gives code 0 (no output) and counts as saturated so callers can see it.
    pub fn dac_from_torque(&self, tau_nm: &Vector3<f64>) -> DacCodes {
        let res = self.dac_resolution_nm();
        let max = self.max_code() as f64;
        let mut out = DacCodes {
            codes: [0; 3],
            saturated: [false; 3],
        };
        for i in 0..3 {
            let code = tau_nm[i] * self.joints[i].direction as f64 / res[i];
            if !code.is_finite() {
                out.saturated[i] = true;
                continue;
            }
            let rounded = code.round();
            out.saturated[i] = rounded.abs() > max;
            out.codes[i] = rounded.clamp(-max, max) as i32;
        }
        out
    }

    /// DAC code -> joint torque, with codes beyond full scale clipped as the hardware would.
    pub fn torque_from_dac(&self, codes: &[i32; 3]) -> Vector3<f64> {
        let res = self.dac_resolution_nm();
        let max = self.max_code();
        Vector3::from_fn(|i, _| {
            codes[i].clamp(-max, max) as f64 * res[i] * self.joints[i].direction as f64
        })
    }
}
