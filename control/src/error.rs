use thiserror::Error;

/// Why a gain, rate, period or target was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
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
    #[error(transparent)]
    Model(#[from] steady_model::ModelError),
}

pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ControlError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ControlError::NonFinite { name, value })
    }
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ControlError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ControlError::NotPositive { name, value })
    }
}

pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, ControlError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(ControlError::Negative { name, value })
    }
}

pub(crate) fn finite_vector(
    name: &'static str,
    v: &nalgebra::Vector3<f64>,
) -> Result<(), ControlError> {
    for x in v.iter() {
        finite(name, *x)?;
    }
    Ok(())
}
