use crate::validate::InvalidValue;
use thiserror::Error;

/// Why a model parameter, payload or Cartesian target was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    #[error("point [{x:.4}, {y:.4}, {z:.4}] m is out of reach: {reason}")]
    Unreachable {
        x: f64,
        y: f64,
        z: f64,
        reason: &'static str,
    },
}
