//! PlantInfo and `steady_model::Calibration`, both ways. The plant publishes the
//! calibration its counts and codes are in; a receiver takes it only whole and checked,
//! so a corrupt or foreign message is an error naming the field, never a wrong arm.

use crate::PROTOCOL_VERSION;
use crate::messages::{PlantInfo, plant_backend, plant_clock};
use steady_model::validate::InvalidValue;
use steady_model::{Calibration, CalibrationError, DacSpec, JointCalibration};
use thiserror::Error;

/// Why a PlantInfo was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlantInfoError {
    #[error("PlantInfo protocol_version = {0} is not {PROTOCOL_VERSION}")]
    Protocol(u32),
    #[error("PlantInfo {field} = {value} {reason}")]
    Field {
        field: &'static str,
        value: i128,
        reason: &'static str,
    },
    #[error("PlantInfo {0}")]
    Calibration(#[from] CalibrationError),
    #[error(
        "PlantInfo calibration_id = {found:#018x} is not the fingerprint of the calibration it carries ({computed:#018x}): the message is corrupt"
    )]
    Fingerprint { found: u64, computed: u64 },
}

/// The longest plant period a PlantInfo may state, ns.
pub const MAX_PERIOD_NS: u64 = 1_000_000_000;

impl PlantInfo {
    /// The message for a plant on `backend` (`plant_backend::*`) and `clock`
    /// (`plant_clock::*`) with this period, its counts and codes in `calibration`;
    /// `calibration_id` is the calibration's fingerprint.
    pub fn from_calibration(
        calibration: &Calibration,
        backend: u32,
        clock: u32,
        period_ns: u64,
    ) -> Self {
        let j = &calibration.joints;
        Self {
            protocol_version: PROTOCOL_VERSION,
            backend,
            clock,
            dac_bits: calibration.dac.bits,
            period_ns,
            calibration_id: calibration.fingerprint(),
            counts_per_motor_rev: j.map(|j| j.counts_per_motor_rev),
            capstan_ratio: j.map(|j| j.capstan_ratio),
            direction: j.map(|j| i32::from(j.direction)),
            reserved: 0,
            zero_offset_counts: j.map(|j| j.zero_offset_counts),
            torque_constant_nm_per_a: j.map(|j| j.torque_constant_nm_per_a),
            dac_full_scale_v: calibration.dac.full_scale_v,
            amplifier_a_per_v: calibration.dac.amplifier_a_per_v,
        }
    }

    /// The calibration this plant's counts and codes are in, bit for bit as the plant
    /// had it, once every field checks: the protocol version, the backend, the clock,
    /// the period (1 ns to 1 s), each calibration field (`Calibration::validate`), and
    /// `calibration_id` against the fingerprint of what arrived. Any bit pattern gets an
    /// answer, none a panic.
    pub fn calibration(&self) -> Result<Calibration, PlantInfoError> {
        if self.protocol_version != PROTOCOL_VERSION {
            return Err(PlantInfoError::Protocol(self.protocol_version));
        }
        let field = |field, value: i128, reason| PlantInfoError::Field {
            field,
            value,
            reason,
        };
        if ![plant_backend::SIMULATION, plant_backend::HARDWARE].contains(&self.backend) {
            return Err(field(
                "backend",
                self.backend.into(),
                "is not 1 (simulation) or 2 (hardware)",
            ));
        }
        if ![plant_clock::LOCKSTEP, plant_clock::FREE].contains(&self.clock) {
            return Err(field(
                "clock",
                self.clock.into(),
                "is not 1 (lockstep) or 2 (free)",
            ));
        }
        if !(1..=MAX_PERIOD_NS).contains(&self.period_ns) {
            return Err(field(
                "period_ns",
                self.period_ns.into(),
                "is out of range: 1 ns to 1 s",
            ));
        }
        let mut direction = [0i8; 3];
        for (i, (d, &raw)) in direction.iter_mut().zip(&self.direction).enumerate() {
            *d = match raw {
                1 => 1,
                -1 => -1,
                _ => {
                    return Err(CalibrationError::Joint {
                        joint: i + 1,
                        source: InvalidValue::OutOfRange {
                            name: "direction",
                            value: raw.into(),
                            reason: "must be +1 or -1",
                        },
                    }
                    .into());
                }
            };
        }
        let calibration = Calibration {
            joints: std::array::from_fn(|i| JointCalibration {
                counts_per_motor_rev: self.counts_per_motor_rev[i],
                capstan_ratio: self.capstan_ratio[i],
                direction: direction[i],
                zero_offset_counts: self.zero_offset_counts[i],
                torque_constant_nm_per_a: self.torque_constant_nm_per_a[i],
            }),
            dac: DacSpec {
                bits: self.dac_bits,
                full_scale_v: self.dac_full_scale_v,
                amplifier_a_per_v: self.amplifier_a_per_v,
            },
        };
        calibration.validate()?;
        let computed = calibration.fingerprint();
        if computed != self.calibration_id {
            return Err(PlantInfoError::Fingerprint {
                found: self.calibration_id,
                computed,
            });
        }
        Ok(calibration)
    }
}
