//! Conversions between the controller's SI quantities and what a board speaks: encoder
//! counts and DAC codes. Numbers from a public PHANTOM Premium 1.5 driver; the 1.5A may
//! differ, which is why they are data here and never constants in the control law.

use crate::validate::{InvalidValue, positive};
use nalgebra::Vector3;
use thiserror::Error;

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

impl DacSpec {
    /// 2^(bits-1) - 1; `bits` out of 2..=32 is clamped to it (validation refuses it).
    pub fn max_code(&self) -> i32 {
        ((1i64 << (self.bits.clamp(2, 32) - 1)) - 1) as i32
    }

    /// The output voltage of a code, clipped to full scale as the hardware would; the
    /// largest code is exactly `full_scale_v`.
    pub fn volts_from_code(&self, code: i32) -> f64 {
        let max = self.max_code();
        code.clamp(-max, max) as f64 / max as f64 * self.full_scale_v
    }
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

/// Why a calibration was refused: the field (with its joint, 1 to 3, for a joint's
/// field), its value and the reason. A calibration can come from another process (the
/// plant's PlantInfo), so every bit pattern gets an answer here and none a panic.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    #[error("calibration of joint {joint}: {source}")]
    Joint { joint: usize, source: InvalidValue },
    #[error("calibration: {0}")]
    Dac(InvalidValue),
}

/// Zero offsets beyond this are refused: counts minus offset must stay exact as an f64.
pub const MAX_ZERO_OFFSET_COUNTS: i64 = 1 << 53;

/// FNV-1a, 64 bits (offset basis and prime of the FNV reference).
const FNV_OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

impl Calibration {
    /// Checks every field and the resolutions they make: finite and positive encoder,
    /// capstan, torque constant, full scale and amplifier; direction +1 or -1; 2 to 32
    /// DAC bits; zero offsets within +-2^53 counts; an encoder and a DAC resolution that
    /// are finite and above zero (a product of huge factors can overflow).
    pub fn validate(&self) -> Result<(), CalibrationError> {
        if !(2..=32).contains(&self.dac.bits) {
            return Err(CalibrationError::Dac(InvalidValue::OutOfRange {
                name: "dac_bits",
                value: self.dac.bits as f64,
                reason: "must be between 2 and 32",
            }));
        }
        positive("dac_full_scale_v", self.dac.full_scale_v).map_err(CalibrationError::Dac)?;
        positive("amplifier_a_per_v", self.dac.amplifier_a_per_v).map_err(CalibrationError::Dac)?;
        for (i, j) in self.joints.iter().enumerate() {
            let joint = |source| CalibrationError::Joint {
                joint: i + 1,
                source,
            };
            positive("counts_per_motor_rev", j.counts_per_motor_rev).map_err(joint)?;
            positive("capstan_ratio", j.capstan_ratio).map_err(joint)?;
            positive("torque_constant_nm_per_a", j.torque_constant_nm_per_a).map_err(joint)?;
            if j.direction != 1 && j.direction != -1 {
                return Err(joint(InvalidValue::OutOfRange {
                    name: "direction",
                    value: j.direction as f64,
                    reason: "must be +1 or -1",
                }));
            }
            if j.zero_offset_counts.unsigned_abs() > MAX_ZERO_OFFSET_COUNTS as u64 {
                return Err(joint(InvalidValue::OutOfRange {
                    name: "zero_offset_counts",
                    value: j.zero_offset_counts as f64,
                    reason: "must be within +-2^53 counts",
                }));
            }
            positive("encoder_resolution_rad", self.encoder_resolution_rad()[i]).map_err(joint)?;
            positive("dac_resolution_nm", self.dac_resolution_nm()[i]).map_err(joint)?;
        }
        Ok(())
    }

    /// A stable 64-bit identity of this calibration, the same in every process and on
    /// every run: FNV-1a (64-bit offset basis 0xcbf29ce484222325, prime 0x100000001b3)
    /// over 18 words of 8 bytes each, little-endian, in this order: for joint 1, 2, 3 its
    /// `counts_per_motor_rev`, `capstan_ratio` (f64 bits, `f64::to_bits`), `direction`
    /// (sign-extended to i64), `zero_offset_counts` (i64), `torque_constant_nm_per_a`
    /// (f64 bits); then `dac.bits` (u32 widened to u64), `dac.full_scale_v`,
    /// `dac.amplifier_a_per_v` (f64 bits). Equal calibrations have equal fingerprints
    /// (it hashes bits, and a valid calibration has no NaN and no -0.0), and a change of
    /// any bit of any field changes it, barring a 64-bit collision.
    pub fn fingerprint(&self) -> u64 {
        let mut words = [0u64; 18];
        for (i, j) in self.joints.iter().enumerate() {
            words[i * 5..i * 5 + 5].copy_from_slice(&[
                j.counts_per_motor_rev.to_bits(),
                j.capstan_ratio.to_bits(),
                i64::from(j.direction) as u64,
                j.zero_offset_counts as u64,
                j.torque_constant_nm_per_a.to_bits(),
            ]);
        }
        words[15] = u64::from(self.dac.bits);
        words[16] = self.dac.full_scale_v.to_bits();
        words[17] = self.dac.amplifier_a_per_v.to_bits();
        words
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .fold(FNV_OFFSET_BASIS, |h, byte| {
                (h ^ u64::from(byte)).wrapping_mul(FNV_PRIME)
            })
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
        counts_from_angle(&self.joints, &self.encoder_resolution_rad(), q_rad)
    }

    /// Joint angle at the centre of the count interval, rad.
    pub fn angle_from_counts(&self, counts: &[i64; 3]) -> Vector3<f64> {
        angle_from_counts(&self.joints, &self.encoder_resolution_rad(), counts)
    }

    /// The largest DAC code, 2^(bits-1) - 1: full scale. Codes at or beyond it (either
    /// sign) are saturated.
    pub fn dac_max_code(&self) -> i32 {
        self.dac.max_code()
    }

    /// Joint torque of one DAC code, N m.
    pub fn dac_resolution_nm(&self) -> Vector3<f64> {
        let volts_per_code = self.dac.full_scale_v / self.dac_max_code() as f64;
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
        self.dac_resolution_nm() * self.dac_max_code() as f64
    }

    /// Joint torque -> DAC code, rounded to nearest and clipped to full scale. A non-finite
    /// torque gives code 0 (no output) and counts as saturated so callers can see it.
    pub fn dac_from_torque(&self, tau_nm: &Vector3<f64>) -> DacCodes {
        dac_from_torque(
            &self.joints,
            &self.dac_resolution_nm(),
            self.dac_max_code(),
            tau_nm,
        )
    }

    /// DAC code -> joint torque, with codes beyond full scale clipped as the hardware would.
    pub fn torque_from_dac(&self, codes: &[i32; 3]) -> Vector3<f64> {
        torque_from_dac(
            &self.joints,
            &self.dac_resolution_nm(),
            self.dac_max_code(),
            codes,
        )
    }

    /// The four conversions with this calibration's resolutions computed once, for a
    /// loop that converts every period.
    pub fn conversions(&self) -> Conversions {
        Conversions::new(self)
    }
}

/// A calibration with its encoder and DAC resolutions computed once: the conversions a
/// control loop makes every period, giving the same numbers as [`Calibration`]'s methods
/// (the same operations on the same values) without recomputing the resolutions, their
/// divisions and products, at each call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversions {
    calibration: Calibration,
    encoder_resolution_rad: Vector3<f64>,
    dac_resolution_nm: Vector3<f64>,
    dac_max_code: i32,
}

impl Conversions {
    pub fn new(calibration: &Calibration) -> Self {
        Self {
            calibration: *calibration,
            encoder_resolution_rad: calibration.encoder_resolution_rad(),
            dac_resolution_nm: calibration.dac_resolution_nm(),
            dac_max_code: calibration.dac_max_code(),
        }
    }

    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// [`Calibration::counts_from_angle`].
    #[inline]
    pub fn counts_from_angle(&self, q_rad: &Vector3<f64>) -> [i64; 3] {
        counts_from_angle(
            &self.calibration.joints,
            &self.encoder_resolution_rad,
            q_rad,
        )
    }

    /// [`Calibration::angle_from_counts`].
    #[inline]
    pub fn angle_from_counts(&self, counts: &[i64; 3]) -> Vector3<f64> {
        angle_from_counts(
            &self.calibration.joints,
            &self.encoder_resolution_rad,
            counts,
        )
    }

    /// [`Calibration::dac_from_torque`].
    #[inline]
    pub fn dac_from_torque(&self, tau_nm: &Vector3<f64>) -> DacCodes {
        dac_from_torque(
            &self.calibration.joints,
            &self.dac_resolution_nm,
            self.dac_max_code,
            tau_nm,
        )
    }

    /// [`Calibration::torque_from_dac`].
    #[inline]
    pub fn torque_from_dac(&self, codes: &[i32; 3]) -> Vector3<f64> {
        torque_from_dac(
            &self.calibration.joints,
            &self.dac_resolution_nm,
            self.dac_max_code,
            codes,
        )
    }
}

#[inline]
fn counts_from_angle(
    joints: &[JointCalibration; 3],
    res: &Vector3<f64>,
    q_rad: &Vector3<f64>,
) -> [i64; 3] {
    std::array::from_fn(|i| {
        let j = &joints[i];
        // `as` saturates; so does the sum: no overflow whatever the angle.
        ((q_rad[i] * j.direction as f64 / res[i]).floor() as i64)
            .saturating_add(j.zero_offset_counts)
    })
}

#[inline]
fn angle_from_counts(
    joints: &[JointCalibration; 3],
    res: &Vector3<f64>,
    counts: &[i64; 3],
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let j = &joints[i];
        (counts[i].saturating_sub(j.zero_offset_counts) as f64 + 0.5) * res[i] * j.direction as f64
    })
}

#[inline]
fn dac_from_torque(
    joints: &[JointCalibration; 3],
    res: &Vector3<f64>,
    max_code: i32,
    tau_nm: &Vector3<f64>,
) -> DacCodes {
    let max = max_code as f64;
    let mut out = DacCodes {
        codes: [0; 3],
        saturated: [false; 3],
    };
    for i in 0..3 {
        let code = tau_nm[i] * joints[i].direction as f64 / res[i];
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

#[inline]
fn torque_from_dac(
    joints: &[JointCalibration; 3],
    res: &Vector3<f64>,
    max_code: i32,
    codes: &[i32; 3],
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        codes[i].clamp(-max_code, max_code) as f64 * res[i] * joints[i].direction as f64
    })
}
