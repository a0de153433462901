//! The wire form of the cycle's `Command`: what each kind carries, encoded and decoded
//! in one place. A value a client leaves out is marked not given; none is ever a NaN.

use crate::PROTOCOL_VERSION;
use crate::messages::{DaemonRequest, daemon_request as kind};
use nalgebra::Vector3;
use steady_control::cycle::{Command, GainsChange};

/// Why a request could not be read; each names the value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("protocol_version {got} is not {PROTOCOL_VERSION}")]
    Protocol { got: u32 },
    #[error("request kind {kind} is unknown")]
    UnknownKind { kind: u32 },
    #[error("{request} needs {field} (values[{index}])")]
    Missing {
        request: &'static str,
        field: &'static str,
        index: usize,
    },
    #[error("{request} takes no values[{index}]")]
    Unexpected { request: &'static str, index: usize },
    #[error("{field} = {value} is not a finite number")]
    NotFinite { field: &'static str, value: f64 },
    #[error("set_gains changes nothing: give at least one of km, dm, eta, gamma, t_it")]
    NothingToChange,
}

const GAIN_FIELDS: [&str; 5] = [
    "stiffness_n_per_m",
    "damping_n_s_per_m",
    "eta",
    "gamma",
    "t_it_s",
];

impl DaemonRequest {
    /// The wire form of a command.
    pub fn encode(command: &Command) -> Self {
        let mut values = [0.0; 6];
        let mut given = 0u32;
        let mut put = |i: usize, v: Option<f64>| {
            if let Some(v) = v {
                values[i] = v;
                given |= 1 << i;
            }
        };
        let k = match *command {
            Command::Status => kind::STATUS,
            Command::PhriOn => kind::PHRI_ON,
            Command::PhriOff => kind::PHRI_OFF,
            Command::Hold => kind::HOLD,
            Command::SetPoint { target_m, over_s } => {
                (0..3).for_each(|i| put(i, Some(target_m[i])));
                put(3, over_s);
                kind::SET_POINT
            }
            Command::Track { radius_m, period_s } => {
                put(0, Some(radius_m));
                put(1, Some(period_s));
                kind::TRACK_CONCAVE_SQUARE
            }
            Command::LearnOn => kind::LEARN_ON,
            Command::LearnOff => kind::LEARN_OFF,
            Command::LearnReset => kind::LEARN_RESET,
            Command::LearnLoad(learned_force_n) => {
                (0..3).for_each(|i| put(i, Some(learned_force_n[i])));
                kind::LEARN_LOAD
            }
            Command::SetGains(GainsChange {
                stiffness_n_per_m,
                damping_n_s_per_m,
                eta,
                gamma,
                t_it_s,
            }) => {
                for (i, v) in [stiffness_n_per_m, damping_n_s_per_m, eta, gamma, t_it_s]
                    .into_iter()
                    .enumerate()
                {
                    put(i, v);
                }
                kind::SET_GAINS
            }
            Command::ResetFault => kind::RESET_FAULT,
        };
        Self {
            protocol_version: PROTOCOL_VERSION,
            kind: k,
            given,
            reserved: 0,
            values,
        }
    }

    /// Reads any bit pattern a foreign process may send: a command, or why not.
    pub fn decode(&self) -> Result<Command, DecodeError> {
        let r = self;
        if r.protocol_version != PROTOCOL_VERSION {
            return Err(DecodeError::Protocol {
                got: r.protocol_version,
            });
        }
        let plain = |command: Command| Values::new(r, command.name(), &[], &[]).map(|_| command);
        match r.kind {
            kind::STATUS => plain(Command::Status),
            kind::PHRI_ON => plain(Command::PhriOn),
            kind::PHRI_OFF => plain(Command::PhriOff),
            kind::HOLD => plain(Command::Hold),
            kind::LEARN_ON => plain(Command::LearnOn),
            kind::LEARN_OFF => plain(Command::LearnOff),
            kind::LEARN_RESET => plain(Command::LearnReset),
            kind::RESET_FAULT => plain(Command::ResetFault),
            kind::SET_POINT => {
                let v = Values::new(r, "set_point", &["x_m", "y_m", "z_m"], &["over_s"])?;
                Ok(Command::SetPoint {
                    target_m: Vector3::new(v.get(0), v.get(1), v.get(2)),
                    over_s: v.optional(3),
                })
            }
            kind::TRACK_CONCAVE_SQUARE => {
                let v = Values::new(r, "track", &["radius_m", "period_s"], &[])?;
                Ok(Command::Track {
                    radius_m: v.get(0),
                    period_s: v.get(1),
                })
            }
            kind::LEARN_LOAD => {
                let v = Values::new(
                    r,
                    "learn_load",
                    &[
                        "learned_force_x_n",
                        "learned_force_y_n",
                        "learned_force_z_n",
                    ],
                    &[],
                )?;
                Ok(Command::LearnLoad(Vector3::new(
                    v.get(0),
                    v.get(1),
                    v.get(2),
                )))
            }
            kind::SET_GAINS => {
                let v = Values::new(r, "set_gains", &[], &GAIN_FIELDS)?;
                if r.given & 0b1_1111 == 0 {
                    return Err(DecodeError::NothingToChange);
                }
                Ok(Command::SetGains(GainsChange {
                    stiffness_n_per_m: v.optional(0),
                    damping_n_s_per_m: v.optional(1),
                    eta: v.optional(2),
                    gamma: v.optional(3),
                    t_it_s: v.optional(4),
                }))
            }
            other => Err(DecodeError::UnknownKind { kind: other }),
        }
    }
}

/// A request's values, checked: the required ones given, nothing beyond the optional
/// ones, every given one finite.
struct Values<'a> {
    r: &'a DaemonRequest,
}

impl<'a> Values<'a> {
    fn new(
        r: &'a DaemonRequest,
        request: &'static str,
        required: &[&'static str],
        optional: &[&'static str],
    ) -> Result<Self, DecodeError> {
        let fields = required.iter().chain(optional).copied();
        for (index, field) in fields.enumerate() {
            let given = r.given & (1 << index) != 0;
            if index < required.len() && !given {
                return Err(DecodeError::Missing {
                    request,
                    field,
                    index,
                });
            }
            let value = r.values[index];
            if given && !value.is_finite() {
                return Err(DecodeError::NotFinite { field, value });
            }
        }
        let taken = required.len() + optional.len();
        if let Some(index) = (taken..32).find(|&i| r.given & (1 << i) != 0) {
            return Err(DecodeError::Unexpected { request, index });
        }
        Ok(Self { r })
    }

    fn get(&self, i: usize) -> f64 {
        self.r.values[i]
    }

    fn optional(&self, i: usize) -> Option<f64> {
        (self.r.given & (1 << i) != 0).then_some(self.r.values[i])
    }
}

impl DaemonRequest {
    /// A request from raw bytes, as a foreign process may lay them out (for fuzzing and
    /// the property tests): every bit pattern is a `DaemonRequest`, which is plain data.
    pub fn from_bytes(raw: &[u8; 64]) -> Self {
        let u32_at = |i: usize| u32::from_ne_bytes([raw[i], raw[i + 1], raw[i + 2], raw[i + 3]]);
        let f64_at = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&raw[i..i + 8]);
            f64::from_ne_bytes(b)
        };
        Self {
            protocol_version: u32_at(0),
            kind: u32_at(4),
            given: u32_at(8),
            reserved: u32_at(12),
            values: std::array::from_fn(|k| f64_at(16 + 8 * k)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_kind() -> Vec<Command> {
        vec![
            Command::Status,
            Command::PhriOn,
            Command::PhriOff,
            Command::Hold,
            Command::SetPoint {
                target_m: Vector3::new(0.01, -0.02, 0.03),
                over_s: None,
            },
            Command::SetPoint {
                target_m: Vector3::new(0.0, 0.0, 0.0),
                over_s: Some(1.5),
            },
            Command::Track {
                radius_m: 0.02,
                period_s: 4.0,
            },
            Command::LearnOn,
            Command::LearnOff,
            Command::LearnReset,
            Command::LearnLoad(Vector3::from([0.0, 0.0, -0.49])),
            Command::SetGains(GainsChange {
                stiffness_n_per_m: Some(40.0),
                damping_n_s_per_m: None,
                eta: None,
                gamma: Some(1.0),
                t_it_s: None,
            }),
            Command::ResetFault,
        ]
    }

    #[test]
    fn every_request_decodes_to_itself() {
        for r in every_kind() {
            assert_eq!(DaemonRequest::encode(&r).decode(), Ok(r), "{r:?}");
        }
    }

    #[test]
    fn a_nan_is_refused_never_read_as_unchanged() {
        let mut wire = DaemonRequest::encode(&Command::SetGains(GainsChange {
            stiffness_n_per_m: Some(40.0),
            damping_n_s_per_m: None,
            eta: None,
            gamma: None,
            t_it_s: None,
        }));
        wire.values[0] = f64::NAN;
        assert!(matches!(
            wire.decode(),
            Err(DecodeError::NotFinite {
                field: "stiffness_n_per_m",
                ..
            })
        ));
        // A NaN in a slot not given is ignored: it means nothing.
        wire.values[0] = 40.0;
        wire.values[1] = f64::NAN;
        assert!(wire.decode().is_ok());
    }

    #[test]
    fn missing_and_extra_values_are_refused_by_name() {
        let mut wire = DaemonRequest::encode(&Command::Track {
            radius_m: 0.02,
            period_s: 4.0,
        });
        wire.given = 0b01;
        assert_eq!(
            wire.decode(),
            Err(DecodeError::Missing {
                request: "track",
                field: "period_s",
                index: 1
            })
        );
        let mut wire = DaemonRequest::encode(&Command::Hold);
        wire.given = 1 << 5;
        assert_eq!(
            wire.decode(),
            Err(DecodeError::Unexpected {
                request: "hold",
                index: 5
            })
        );
        let mut wire = DaemonRequest::encode(&Command::Hold);
        wire.kind = 99;
        assert_eq!(wire.decode(), Err(DecodeError::UnknownKind { kind: 99 }));
        wire.protocol_version = 1;
        assert_eq!(wire.decode(), Err(DecodeError::Protocol { got: 1 }));
    }

    #[test]
    fn a_gain_change_must_change_something() {
        let mut wire = DaemonRequest::encode(&Command::SetGains(GainsChange {
            stiffness_n_per_m: Some(1.0),
            damping_n_s_per_m: None,
            eta: None,
            gamma: None,
            t_it_s: None,
        }));
        wire.given = 0;
        assert_eq!(wire.decode(), Err(DecodeError::NothingToChange));
    }

    #[test]
    fn raw_bytes_round_trip_through_the_layout() {
        let wire = DaemonRequest::encode(&every_kind()[4]);
        let mut raw = [0u8; 64];
        raw[0..4].copy_from_slice(&wire.protocol_version.to_ne_bytes());
        raw[4..8].copy_from_slice(&wire.kind.to_ne_bytes());
        raw[8..12].copy_from_slice(&wire.given.to_ne_bytes());
        for (k, v) in wire.values.iter().enumerate() {
            raw[16 + 8 * k..24 + 8 * k].copy_from_slice(&v.to_ne_bytes());
        }
        assert_eq!(DaemonRequest::from_bytes(&raw), wire);
    }
}
