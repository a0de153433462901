use thiserror::Error;

/// Why a model parameter, payload or Cartesian target was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    #[error("{name} = {value} is not a finite number")]
    NonFinite { name: &'static str, value: f64 },
    #[error("{name} = {value} must be greater than zero")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} = {value} must not be negative")]
    Negative { name: &'static str, value: f64 },
    #[error("{name} = {value} is out of range: {reason}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("point [{x:.4}, {y:.4}, {z:.4}] m is out of reach: {reason}")]
    Unreachable {
        x: f64,
        y: f64,
        z: f64,
        reason: &'static str,
    },
}

pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NonFinite { name, value })
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ModelError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::NotPositive { name, value })
    }
}

pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, ModelError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ModelError::Negative { name, value })
    }
}
