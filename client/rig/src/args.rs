//! Argument checks shared by the tools here (the bench) and steadyctl's own commands
//! (record).

use crate::RigError;
use std::time::Duration;

/// A duration argument in seconds: above 0 and at most a day.
pub fn seconds(name: &'static str, v: f64) -> Result<Duration, RigError> {
    if !(v > 0.0 && v <= 86_400.0) {
        return Err(RigError::Seconds { name, value: v });
    }
    Ok(Duration::from_secs_f64(v))
}
