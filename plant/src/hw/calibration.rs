//! How a real PHANTOM is wired to its board, read from TOML: per joint the encoder and DAC
//! channels and directions, the encoder's counts per joint turn (counts per motor turn
//! times the capstan ratio), the amplifier and motor constants, and the joint angles of
//! the reset (home) pose. From it comes the arm's `steady_model::Calibration`, the one
//! definition of counts <-> rad and torque <-> DAC code: the plant publishes the board's
//! counts since home as they are, that calibration reads them (its zero offset is the home
//! pose), and the daemon's codes in it become volts through its DacSpec, on the wiring's
//! channels, with the wiring's DAC signs.

use serde::Deserialize;
use std::f64::consts::TAU;
use std::path::Path;
use steady_model::{Calibration, DacSpec, JointCalibration};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum CalibrationError {
    #[error("cannot read {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: {reason}")]
    Parse { path: String, reason: String },
    #[error("joint {joint}: {field} = {value} {reason}")]
    Invalid {
        joint: usize,
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("{field} = {value} {reason}")]
    InvalidBoard {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The calibration the wiring makes is not valid (e.g. a product of the constants
    /// overflows).
    #[error("the wiring's {0}")]
    Calibration(#[from] steady_model::CalibrationError),
}

/// One joint's wiring and constants.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointWiring {
    pub encoder_channel: u32,
    /// +1 or -1: sign between the joint angle and the board's count.
    pub encoder_direction: i8,
    /// After quadrature decoding (1024 lines, X4: 4096).
    pub counts_per_motor_rev: f64,
    /// Motor turns per joint turn.
    pub capstan_ratio: f64,
    pub dac_channel: u32,
    /// +1 or -1: sign between the joint torque and the output voltage.
    pub dac_direction: i8,
    /// The amplifier's command per output current, V/A (10 V for 5.5 A: 1.818). The same
    /// on the three joints: the arm's calibration has one amplifier gain.
    pub amplifier_v_per_a: f64,
    pub torque_constant_nm_per_a: f64,
    /// The joint angle at the reset (home) pose, where `--home` zeroes the count; within
    /// one turn (+-2 pi).
    pub home_rad: f64,
}

impl JointWiring {
    pub fn counts_per_joint_rev(&self) -> f64 {
        self.counts_per_motor_rev * self.capstan_ratio
    }
}

/// The shortest board watchdog: two 1 ms periods.
pub const BOARD_WATCHDOG_MIN_S: f64 = 0.002;
/// The longest: what the board holds after the plant stops is the last torque, which at
/// the limit drives the tool on; 0.1 s is 2.5 times the general profile's 40 ms.
pub const BOARD_WATCHDOG_MAX_S: f64 = 0.1;

/// The board side: counter width, output range, the watchdog.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardLimits {
    /// Counter width in bits (Q8-USB: 24); readings wrap at 2^bits.
    pub encoder_bits: u32,
    /// Outputs are clipped to +-this, V: the full scale of the DAC codes.
    pub output_limit_v: f64,
    /// The board forces its outputs to 0 V if not reloaded within this, s.
    pub watchdog_s: f64,
    /// Width of the DAC codes steadyd sends (16 unless set): codes run from
    /// -(2^(bits-1) - 1) to 2^(bits-1) - 1 for -output_limit_v to +output_limit_v.
    #[serde(default = "default_dac_bits")]
    pub dac_bits: u32,
}

impl BoardLimits {
    fn validate(&self) -> Result<(), CalibrationError> {
        for (field, bits) in [
            ("encoder_bits", self.encoder_bits),
            ("dac_bits", self.dac_bits),
        ] {
            if !(2..=32).contains(&bits) {
                return Err(CalibrationError::InvalidBoard {
                    field,
                    value: bits as f64,
                    reason: "must be 2 to 32",
                });
            }
        }
        if !(self.output_limit_v.is_finite() && self.output_limit_v > 0.0) {
            return Err(CalibrationError::InvalidBoard {
                field: "output_limit_v",
                value: self.output_limit_v,
                reason: "must be finite and above 0",
            });
        }
        if !(BOARD_WATCHDOG_MIN_S..=BOARD_WATCHDOG_MAX_S).contains(&self.watchdog_s) {
            return Err(CalibrationError::InvalidBoard {
                field: "watchdog_s",
                value: self.watchdog_s,
                reason: "must be 0.002 to 0.1 s: two periods, so that one late reload does not zero the arm, to 0.1 s, past which a torque of a dead plant drives the arm on",
            });
        }
        Ok(())
    }
}

fn default_dac_bits() -> u32 {
    DacSpec::default().bits
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HwCalibration {
    pub board: BoardLimits,
    pub joint: [JointWiring; 3],
}

impl HwCalibration {
    /// The PHANTOM Premium 1.5 of the public driver (phantom-model.md) on a Q8-USB:
    /// joints on encoder and analog channels 0, 1, 2, directions +1, -1, -1, 4096 counts
    /// per motor turn, capstans 13.3, 11.2, 11.2, 10 V for 5.5 A, 23.4 mN m/A, home at
    /// q = 0. A real arm's file comes from the procedure in docs/hardware.md.
    pub fn reference_phantom() -> Self {
        let joint = |channel, direction, capstan_ratio| JointWiring {
            encoder_channel: channel,
            encoder_direction: direction,
            counts_per_motor_rev: 4096.0,
            capstan_ratio,
            dac_channel: channel,
            dac_direction: direction,
            amplifier_v_per_a: 10.0 / 5.5,
            torque_constant_nm_per_a: 0.0234,
            home_rad: 0.0,
        };
        Self {
            board: BoardLimits {
                encoder_bits: 24,
                output_limit_v: 10.0,
                watchdog_s: 0.05,
                dac_bits: 16,
            },
            joint: [joint(0, 1, 13.3), joint(1, -1, 11.2), joint(2, -1, 11.2)],
        }
    }

    pub fn load(path: &Path) -> Result<Self, CalibrationError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CalibrationError::Read {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let cal: Self = toml::from_str(&text).map_err(|e| CalibrationError::Parse {
            path: shown,
            reason: e.message().to_string(),
        })?;
        cal.validate()?;
        Ok(cal)
    }

    pub fn validate(&self) -> Result<(), CalibrationError> {
        self.board.validate()?;
        for i in 0..self.joint.len() {
            self.validate_joint(i)?;
        }
        self.calibration()?;
        Ok(())
    }

    /// Joint `i`'s wiring on its own, and against the others: one amplifier gain, no
    /// channel used twice.
    fn validate_joint(&self, i: usize) -> Result<(), CalibrationError> {
        let j = &self.joint[i];
        let bad = |field, value, reason| CalibrationError::Invalid {
            joint: i + 1,
            field,
            value,
            reason,
        };
        for (field, d) in [
            ("encoder_direction", j.encoder_direction),
            ("dac_direction", j.dac_direction),
        ] {
            if d != 1 && d != -1 {
                return Err(bad(field, d as f64, "must be 1 or -1"));
            }
        }
        for (field, value) in [
            ("counts_per_motor_rev", j.counts_per_motor_rev),
            ("capstan_ratio", j.capstan_ratio),
            ("amplifier_v_per_a", j.amplifier_v_per_a),
            ("torque_constant_nm_per_a", j.torque_constant_nm_per_a),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "must be finite and above 0"));
            }
        }
        if !(j.home_rad.is_finite() && j.home_rad.abs() <= TAU) {
            return Err(bad(
                "home_rad",
                j.home_rad,
                "must be finite and within one turn (+-2 pi)",
            ));
        }
        if j.amplifier_v_per_a != self.joint[0].amplifier_v_per_a {
            return Err(bad(
                "amplifier_v_per_a",
                j.amplifier_v_per_a,
                "must be joint 1's: the arm's calibration has one amplifier gain",
            ));
        }
        let channels =
            |f: fn(&JointWiring) -> u32| self.joint.iter().filter(|o| f(o) == f(j)).count();
        for (field, users, channel) in [
            (
                "encoder_channel",
                channels(|w| w.encoder_channel),
                j.encoder_channel,
            ),
            ("dac_channel", channels(|w| w.dac_channel), j.dac_channel),
        ] {
            if users > 1 {
                return Err(bad(field, channel as f64, "is used by two joints"));
            }
        }
        Ok(())
    }

    /// The arm's calibration: per joint the encoder (`counts_per_motor_rev`, the capstan
    /// ratio, `encoder_direction`), the torque constant, and the zero offset that puts
    /// count 0 at `home_rad` (rounded to the nearest count); the DAC's full scale is
    /// `output_limit_v` over `dac_bits`, through the amplifier (1 / `amplifier_v_per_a`).
    /// A code's sign is the encoder direction's, as `Calibration` has it; `volts_from_codes`
    /// applies `dac_direction`. Takes joint 1's amplifier: `validate` (which `load` runs)
    /// refuses a wiring whose joints differ there.
    pub fn calibration(&self) -> Result<Calibration, steady_model::CalibrationError> {
        let mut calibration = Calibration {
            joints: self.joint.map(|j| JointCalibration {
                counts_per_motor_rev: j.counts_per_motor_rev,
                capstan_ratio: j.capstan_ratio,
                direction: j.encoder_direction,
                zero_offset_counts: 0,
                torque_constant_nm_per_a: j.torque_constant_nm_per_a,
            }),
            dac: DacSpec {
                bits: self.board.dac_bits,
                full_scale_v: self.board.output_limit_v,
                amplifier_a_per_v: 1.0 / self.joint[0].amplifier_v_per_a,
            },
        };
        let resolution = calibration.encoder_resolution_rad();
        for (i, j) in calibration.joints.iter_mut().enumerate() {
            // Count 0 (counted since home) reads as home_rad: q = -offset * res * dir.
            // `as` saturates; validate refuses what is out of range.
            j.zero_offset_counts =
                (-self.joint[i].home_rad * j.direction as f64 / resolution[i]).round() as i64;
        }
        calibration.validate()?;
        Ok(calibration)
    }

    /// Per joint, +1 or -1 from a code of the arm's calibration (signed like the
    /// encoder) to the output voltage (signed like `dac_direction`).
    pub fn volts_per_code_sign(&self) -> [f64; 3] {
        self.joint
            .map(|j| f64::from(j.dac_direction) * f64::from(j.encoder_direction))
    }

    /// Output voltages for DAC codes of `calibration` (the wiring's own): each code
    /// through the DacSpec (clipped at full scale, which is `output_limit_v`) with the
    /// joint's sign. In torque: dac_direction * V / amplifier_v_per_a * Kt * capstan =
    /// `calibration.torque_from_dac(codes)`, whatever the two directions.
    pub fn volts_from_codes(&self, calibration: &Calibration, codes: &[i32; 3]) -> [f64; 3] {
        let sign = self.volts_per_code_sign();
        std::array::from_fn(|i| sign[i] * calibration.dac.volts_from_code(codes[i]))
    }

    pub fn encoder_channels(&self) -> [u32; 3] {
        self.joint.map(|j| j.encoder_channel)
    }

    pub fn dac_channels(&self) -> [u32; 3] {
        self.joint.map(|j| j.dac_channel)
    }
}

/// A counter of `bits` bits read as i32 (sign-extended or not): the change since the last
/// reading, taking the shortest way round the wrap.
pub fn count_delta(previous: i32, now: i32, bits: u32) -> i64 {
    let modulus = 1i64 << bits;
    let d = (now as i64 - previous as i64).rem_euclid(modulus);
    if d >= modulus / 2 { d - modulus } else { d }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<HwCalibration, String> {
        let cal: HwCalibration = toml::from_str(text).map_err(|e| e.to_string())?;
        cal.validate().map_err(|e| e.to_string())?;
        Ok(cal)
    }

    fn file() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/hil-emulator/q8-usb-emulator.toml"
        ))
        .unwrap()
    }

    #[test]
    fn the_emulator_file_and_the_reference_wiring_are_valid() {
        let cal = parse(&file()).unwrap();
        assert_eq!(cal.encoder_channels(), [2, 0, 1]);
        assert_eq!(cal.dac_channels(), [1, 2, 0]);
        HwCalibration::reference_phantom().validate().unwrap();
    }

    #[test]
    fn bad_files_name_the_joint_the_field_and_the_reason() {
        let direction = file().replacen("encoder_direction = -1", "encoder_direction = 2", 1);
        assert_eq!(
            parse(&direction).unwrap_err(),
            "joint 2: encoder_direction = 2 must be 1 or -1"
        );
        let shared = file().replacen("dac_channel = 2", "dac_channel = 1", 1);
        assert_eq!(
            parse(&shared).unwrap_err(),
            "joint 1: dac_channel = 1 is used by two joints"
        );
        let ratio = file().replacen("capstan_ratio = 13.3", "capstan_ratio = 0.0", 1);
        assert!(
            parse(&ratio)
                .unwrap_err()
                .contains("capstan_ratio = 0 must be finite and above 0")
        );
        let unknown = file().replacen("home_rad = 0.0", "home_rad = 0.0\nhome_deg = 0.0", 1);
        assert!(
            parse(&unknown)
                .unwrap_err()
                .contains("unknown field `home_deg`")
        );
        assert!(parse(&file().replacen("[[joint]]", "", 1)).is_err());
    }

    #[test]
    fn the_reference_wiring_is_the_reference_calibration() {
        // Bit for bit: 1 / (10 / 5.5) is 0.55 in binary64 too.
        let cal = HwCalibration::reference_phantom().calibration().unwrap();
        assert_eq!(cal, Calibration::default());
        assert_eq!(cal.fingerprint(), Calibration::default().fingerprint());
        // The emulator's file: the same arm on other channels.
        let emulator = parse(&file()).unwrap().calibration().unwrap();
        assert_eq!(emulator, cal);
    }

    #[test]
    fn count_zero_reads_as_the_home_pose() {
        let mut wiring = HwCalibration::reference_phantom();
        wiring.joint[0].home_rad = -0.25;
        wiring.joint[1].home_rad = 0.5;
        wiring.joint[2].home_rad = 1e-9; // a fraction of a count
        let cal = wiring.calibration().unwrap();
        let res = cal.encoder_resolution_rad();
        // Joint 2 counts backwards (direction -1): a positive home is a positive offset.
        assert_eq!(
            cal.joints[1].zero_offset_counts,
            (0.5 * 4096.0 * 11.2 / TAU).round() as i64
        );
        assert_eq!(cal.joints[2].zero_offset_counts, 0);
        let q = cal.angle_from_counts(&[0; 3]);
        for i in 0..3 {
            // Half a count from the interval centre, half a count of offset rounding.
            assert!(
                (q[i] - wiring.joint[i].home_rad).abs() <= res[i],
                "joint {}: {} vs {}",
                i + 1,
                q[i],
                wiring.joint[i].home_rad
            );
        }
    }

    #[test]
    fn codes_become_volts_through_the_dac_spec_with_the_wirings_signs() {
        let mut wiring = HwCalibration::reference_phantom();
        // Joint 1: DAC sign against the encoder's; joint 3: both flipped.
        wiring.joint[0].dac_direction = -1;
        wiring.joint[2].encoder_direction = 1;
        wiring.joint[2].dac_direction = 1;
        wiring.board.output_limit_v = 5.0;
        wiring.board.dac_bits = 12;
        wiring.validate().unwrap();
        let cal = wiring.calibration().unwrap();
        assert_eq!(cal.dac_max_code(), 2047);
        let codes = [1000, -700, 2047];
        let v = wiring.volts_from_codes(&cal, &codes);
        assert_eq!(v[2], 5.0, "full scale is the output limit");
        // Each joint's torque from its volts, through the physical wiring, is the torque
        // the calibration says the code stands for.
        let tau = cal.torque_from_dac(&codes);
        for i in 0..3 {
            let j = &wiring.joint[i];
            let physical = j.dac_direction as f64 * v[i] / j.amplifier_v_per_a
                * j.torque_constant_nm_per_a
                * j.capstan_ratio;
            assert!(
                (physical - tau[i]).abs() <= 1e-12 * tau[i].abs(),
                "joint {}: {physical} vs {}",
                i + 1,
                tau[i]
            );
        }
        // The daemon's codes for a torque come back as that torque, within a code.
        let want = nalgebra::Vector3::new(0.2, -0.1, 0.05);
        let v = wiring.volts_from_codes(&cal, &cal.dac_from_torque(&want).codes);
        for i in 0..3 {
            let j = &wiring.joint[i];
            let physical = j.dac_direction as f64 * v[i] / j.amplifier_v_per_a
                * j.torque_constant_nm_per_a
                * j.capstan_ratio;
            assert!((physical - want[i]).abs() <= 0.5 * cal.dac_resolution_nm()[i] + 1e-15);
        }
        // Beyond full scale: clipped at the limit.
        let v = wiring.volts_from_codes(&cal, &[i32::MAX, i32::MAX, -5000]);
        assert_eq!(v, [-5.0, 5.0, -5.0]);
    }

    #[test]
    fn a_wiring_the_calibration_cannot_hold_is_refused() {
        let mut wiring = HwCalibration::reference_phantom();
        wiring.joint[2].amplifier_v_per_a = 2.0;
        assert_eq!(
            wiring.validate().unwrap_err().to_string(),
            "joint 3: amplifier_v_per_a = 2 must be joint 1's: the arm's calibration has one amplifier gain"
        );
        let mut wiring = HwCalibration::reference_phantom();
        wiring.joint[1].home_rad = 7.0;
        assert_eq!(
            wiring.validate().unwrap_err().to_string(),
            "joint 2: home_rad = 7 must be finite and within one turn (+-2 pi)"
        );
        let mut wiring = HwCalibration::reference_phantom();
        wiring.board.dac_bits = 40;
        assert_eq!(
            wiring.validate().unwrap_err().to_string(),
            "dac_bits = 40 must be 2 to 32"
        );
        let mut wiring = HwCalibration::reference_phantom();
        wiring.joint[0].counts_per_motor_rev = 1e300;
        wiring.joint[0].capstan_ratio = 1e300;
        assert_eq!(
            wiring.validate().unwrap_err().to_string(),
            "the wiring's calibration of joint 1: encoder_resolution_rad = 0 must be greater than zero"
        );
        // dac_bits is optional in the file (16) and read when given.
        assert_eq!(parse(&file()).unwrap().board.dac_bits, 16);
        let twelve = file().replacen("watchdog_s = 0.05", "watchdog_s = 0.05\ndac_bits = 12", 1);
        assert_eq!(parse(&twelve).unwrap().calibration().unwrap().dac.bits, 12);
    }

    /// A board watchdog of any positive length was accepted (an hour
    /// holds the last torque of a dead plant for an hour).
    #[test]
    fn a_board_watchdog_outside_2_to_100_ms_is_refused_with_its_bounds() {
        for (watchdog_s, ok) in [
            (0.05, true),
            (0.002, true),
            (0.1, true),
            (0.001, false),
            (0.2, false),
            (3600.0, false),
            (f64::NAN, false),
        ] {
            let mut wiring = HwCalibration::reference_phantom();
            wiring.board.watchdog_s = watchdog_s;
            match wiring.validate() {
                Ok(()) => assert!(ok, "{watchdog_s} s accepted"),
                Err(e) => {
                    assert!(!ok, "{watchdog_s} s refused: {e}");
                    let said = e.to_string();
                    assert!(
                        said.starts_with(&format!(
                            "watchdog_s = {watchdog_s} must be 0.002 to 0.1 s"
                        )),
                        "{said}"
                    );
                }
            }
        }
    }

    #[test]
    fn deltas_cross_the_24_bit_wrap_both_ways() {
        let top = (1 << 23) - 1;
        assert_eq!(count_delta(top, -(1 << 23), 24), 1);
        assert_eq!(count_delta(-(1 << 23), top, 24), -1);
        // The same counter read raw (0..2^24) rather than sign-extended.
        assert_eq!(count_delta((1 << 24) - 2, 3, 24), 5);
        assert_eq!(count_delta(100, 40, 24), -60);
        assert_eq!(count_delta(i32::MAX, i32::MIN, 32), 1);
    }
}
