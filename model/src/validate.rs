//! Checks for values that arrive from users, files and other processes. Every crate of
//! steady validates with these, so one bad value reads the same wherever it is caught.

use nalgebra::Vector3;
use thiserror::Error;

/// A refused value: which one, what it was, and why.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum InvalidValue {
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
    #[error("{name} = {value} is above its limit {limit_name} = {limit}")]
    AboveLimit {
        name: &'static str,
        value: f64,
        limit_name: &'static str,
        limit: f64,
    },
    #[error("{name} = {value} is below its limit {limit_name} = {limit}")]
    BelowLimit {
        name: &'static str,
        value: f64,
        limit_name: &'static str,
        limit: f64,
    },
}

pub fn finite(name: &'static str, value: f64) -> Result<f64, InvalidValue> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidValue::NonFinite { name, value })
    }
}

pub fn positive(name: &'static str, value: f64) -> Result<f64, InvalidValue> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(InvalidValue::NotPositive { name, value })
    }
}

pub fn non_negative(name: &'static str, value: f64) -> Result<f64, InvalidValue> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(InvalidValue::Negative { name, value })
    }
}

pub fn finite_vector(name: &'static str, v: &Vector3<f64>) -> Result<(), InvalidValue> {
    for x in v.iter() {
        finite(name, *x)?;
    }
    Ok(())
}

/// `value` if it is at most `limit` (the setting named `limit_name`).
pub fn at_most(
    name: &'static str,
    value: f64,
    limit_name: &'static str,
    limit: f64,
) -> Result<f64, InvalidValue> {
    finite(name, value)?;
    if value <= limit {
        Ok(value)
    } else {
        Err(InvalidValue::AboveLimit {
            name,
            value,
            limit_name,
            limit,
        })
    }
}

/// `value` if it is at least `limit` (the setting named `limit_name`).
pub fn at_least(
    name: &'static str,
    value: f64,
    limit_name: &'static str,
    limit: f64,
) -> Result<f64, InvalidValue> {
    finite(name, value)?;
    if value >= limit {
        Ok(value)
    } else {
        Err(InvalidValue::BelowLimit {
            name,
            value,
            limit_name,
            limit,
        })
    }
}
