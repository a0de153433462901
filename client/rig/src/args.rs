//! Argument checks shared by the tools here (the bench) and steadyctl's own commands
//! (record).

use std::time::Duration;

/// A duration argument in seconds: above 0 and at most a day.
pub fn seconds(name: &str, v: f64) -> Result<Duration, String> {
    if !(v > 0.0 && v <= 86_400.0) {
        return Err(format!(
            "{name} {v} is out of range: must be above 0 and at most a day"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}
