//! The daemon's requests as a type: what each kind carries, encoded and decoded in one
//! place. A value a client leaves out is marked not given; none is ever a NaN.

use crate::PROTOCOL_VERSION;
use crate::messages::{DaemonRequest, daemon_request as kind};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    Status,
    PhriOn,
    PhriOff,
    Hold,
    /// `over_s` None: a step to the target.
    SetPoint {
        target_m: [f64; 3],
        over_s: Option<f64>,
    },
    Track {
        radius_m: f64,
        period_s: f64,
    },
    LearnOn,
    LearnOff,
    LearnReset,
    LearnLoad {
        learned_force_n: [f64; 3],
    },
    /// None: unchanged.
    SetGains {
        stiffness_n_per_m: Option<f64>,
        damping_n_s_per_m: Option<f64>,
        eta: Option<f64>,
        gamma: Option<f64>,
        t_it_s: Option<f64>,
    },
    ResetFault,
}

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

impl Request {
    /// The name a refusal uses for it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Status => "status",
            Self::PhriOn => "phri_on",
            Self::PhriOff => "phri_off",
            Self::Hold => "hold",
            Self::SetPoint { .. } => "set_point",
            Self::Track { .. } => "track",
            Self::LearnOn => "learn_on",
            Self::LearnOff => "learn_off",
            Self::LearnReset => "learn_reset",
            Self::LearnLoad { .. } => "learn_load",
            Self::SetGains { .. } => "set_gains",
            Self::ResetFault => "reset_fault",
        }
    }

    pub fn encode(&self) -> DaemonRequest {
        let mut values = [0.0; 6];
        let mut given = 0u32;
        let mut put = |i: usize, v: Option<f64>| {
            if let Some(v) = v {
                values[i] = v;
                given |= 1 << i;
            }
        };
        let k = match *self {
            Self::Status => kind::STATUS,
            Self::PhriOn => kind::PHRI_ON,
            Self::PhriOff => kind::PHRI_OFF,
            Self::Hold => kind::HOLD,
            Self::SetPoint { target_m, over_s } => {
                (0..3).for_each(|i| put(i, Some(target_m[i])));
                put(3, over_s);
                kind::SET_POINT
            }
            Self::Track { radius_m, period_s } => {
                put(0, Some(radius_m));
                put(1, Some(period_s));
                kind::TRACK_CONCAVE_SQUARE
            }
            Self::LearnOn => kind::LEARN_ON,
            Self::LearnOff => kind::LEARN_OFF,
            Self::LearnReset => kind::LEARN_RESET,
            Self::LearnLoad { learned_force_n } => {
                (0..3).for_each(|i| put(i, Some(learned_force_n[i])));
                kind::LEARN_LOAD
            }
            Self::SetGains {
                stiffness_n_per_m,
                damping_n_s_per_m,
                eta,
                gamma,
                t_it_s,
            } => {
                for (i, v) in [stiffness_n_per_m, damping_n_s_per_m, eta, gamma, t_it_s]
                    .into_iter()
                    .enumerate()
                {
                    put(i, v);
                }
                kind::SET_GAINS
            }
            Self::ResetFault => kind::RESET_FAULT,
        };
        DaemonRequest {
            protocol_version: PROTOCOL_VERSION,
            kind: k,
            given,
            reserved: 0,
            values,
        }
    }

    /// Reads any bit pattern a foreign process may send: a request, or why not.
    pub fn decode(r: &DaemonRequest) -> Result<Self, DecodeError> {
        if r.protocol_version != PROTOCOL_VERSION {
            return Err(DecodeError::Protocol {
                got: r.protocol_version,
            });
        }
        let plain = |request: Self| Values::new(r, request.name(), &[], &[]).map(|_| request);
        match r.kind {
            kind::STATUS => plain(Self::Status),
            kind::PHRI_ON => plain(Self::PhriOn),
            kind::PHRI_OFF => plain(Self::PhriOff),
            kind::HOLD => plain(Self::Hold),
            kind::LEARN_ON => plain(Self::LearnOn),
            kind::LEARN_OFF => plain(Self::LearnOff),
            kind::LEARN_RESET => plain(Self::LearnReset),
            kind::RESET_FAULT => plain(Self::ResetFault),
            kind::SET_POINT => {
                let v = Values::new(r, "set_point", &["x_m", "y_m", "z_m"], &["over_s"])?;
                Ok(Self::SetPoint {
                    target_m: [v.get(0), v.get(1), v.get(2)],
                    over_s: v.optional(3),
                })
            }
            kind::TRACK_CONCAVE_SQUARE => {
                let v = Values::new(r, "track", &["radius_m", "period_s"], &[])?;
                Ok(Self::Track {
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
                Ok(Self::LearnLoad {
                    learned_force_n: [v.get(0), v.get(1), v.get(2)],
                })
            }
            kind::SET_GAINS => {
                let v = Values::new(r, "set_gains", &[], &GAIN_FIELDS)?;
                if r.given & 0b1_1111 == 0 {
                    return Err(DecodeError::NothingToChange);
                }
                Ok(Self::SetGains {
                    stiffness_n_per_m: v.optional(0),
                    damping_n_s_per_m: v.optional(1),
                    eta: v.optional(2),
                    gamma: v.optional(3),
                    t_it_s: v.optional(4),
                })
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

    fn every_kind() -> Vec<Request> {
        vec![
            Request::Status,
            Request::PhriOn,
            Request::PhriOff,
            Request::Hold,
            Request::SetPoint {
                target_m: [0.01, -0.02, 0.03],
                over_s: None,
            },
            Request::SetPoint {
                target_m: [0.0, 0.0, 0.0],
                over_s: Some(1.5),
            },
            Request::Track {
                radius_m: 0.02,
                period_s: 4.0,
            },
            Request::LearnOn,
            Request::LearnOff,
            Request::LearnReset,
            Request::LearnLoad {
                learned_force_n: [0.0, 0.0, -0.49],
            },
            Request::SetGains {
                stiffness_n_per_m: Some(40.0),
                damping_n_s_per_m: None,
                eta: None,
                gamma: Some(1.0),
                t_it_s: None,
            },
            Request::ResetFault,
        ]
    }

    #[test]
    fn every_request_decodes_to_itself() {
        for r in every_kind() {
            assert_eq!(Request::decode(&r.encode()), Ok(r), "{r:?}");
        }
    }

    #[test]
    fn a_nan_is_refused_never_read_as_unchanged() {
        let mut wire = Request::SetGains {
            stiffness_n_per_m: Some(40.0),
            damping_n_s_per_m: None,
            eta: None,
            gamma: None,
            t_it_s: None,
        }
        .encode();
        wire.values[0] = f64::NAN;
        assert!(matches!(
            Request::decode(&wire),
            Err(DecodeError::NotFinite {
                field: "stiffness_n_per_m",
                ..
            })
        ));
        // A NaN in a slot not given is ignored: it means nothing.
        wire.values[0] = 40.0;
        wire.values[1] = f64::NAN;
        assert!(Request::decode(&wire).is_ok());
    }

    #[test]
    fn missing_and_extra_values_are_refused_by_name() {
        let mut wire = Request::Track {
            radius_m: 0.02,
            period_s: 4.0,
        }
        .encode();
        wire.given = 0b01;
        assert_eq!(
            Request::decode(&wire),
            Err(DecodeError::Missing {
                request: "track",
                field: "period_s",
                index: 1
            })
        );
        let mut wire = Request::Hold.encode();
        wire.given = 1 << 5;
        assert_eq!(
            Request::decode(&wire),
            Err(DecodeError::Unexpected {
                request: "hold",
                index: 5
            })
        );
        let mut wire = Request::Hold.encode();
        wire.kind = 99;
        assert_eq!(
            Request::decode(&wire),
            Err(DecodeError::UnknownKind { kind: 99 })
        );
        wire.protocol_version = 1;
        assert_eq!(
            Request::decode(&wire),
            Err(DecodeError::Protocol { got: 1 })
        );
    }

    #[test]
    fn a_gain_change_must_change_something() {
        let mut wire = Request::SetGains {
            stiffness_n_per_m: Some(1.0),
            damping_n_s_per_m: None,
            eta: None,
            gamma: None,
            t_it_s: None,
        }
        .encode();
        wire.given = 0;
        assert_eq!(Request::decode(&wire), Err(DecodeError::NothingToChange));
    }

    #[test]
    fn raw_bytes_round_trip_through_the_layout() {
        let wire = every_kind()[4].encode();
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
