//! Service names, under a configurable prefix so several instances (and parallel tests)
//! can run side by side on one machine.

use thiserror::Error;

pub const DEFAULT_PREFIX: &str = "steady";

#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("prefix '{prefix}' is not valid: {reason}")]
pub struct NameError {
    pub prefix: String,
    pub reason: &'static str,
}

/// `{prefix}/plant/encoder`, `{prefix}/daemon/dac`, `{prefix}/daemon/telemetry`,
/// `{prefix}/daemon/cycles`, `{prefix}/daemon/command`, `{prefix}/daemon/stats`,
/// `{prefix}/plant/command`, `{prefix}/plant/stats`, `{prefix}/plant/info`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    pub prefix: String,
    /// EncoderSample, plant -> daemon.
    pub encoder: String,
    /// DacCommand, daemon -> plant.
    pub dac: String,
    /// Telemetry, daemon -> anyone, every `telemetry_every`-th cycle (for live views).
    pub telemetry: String,
    /// Telemetry, daemon -> anyone, every cycle including stale ones (for recorders).
    pub cycles: String,
    /// DaemonRequest -> DaemonStatus. An event service of the same name wakes the server
    /// when a client has sent a command or stats request.
    pub daemon_command: String,
    /// Event: the server has sent answers (each client then looks for its own).
    pub daemon_answers: String,
    /// StatsRequest -> LoopStats, the daemon's RT loop.
    pub daemon_stats: String,
    /// StatsRequest -> LoopStats, the plant's loop.
    pub plant_stats: String,
    /// PlantRequest -> PlantStatus.
    pub plant_command: String,
    /// PlantInfo, plant -> anyone, once per plant start (history 1).
    pub plant_info: String,
}

impl ServiceNames {
    pub fn new(prefix: &str) -> Result<Self, NameError> {
        let bad = |reason| NameError {
            prefix: prefix.into(),
            reason,
        };
        if prefix.is_empty() || prefix.len() > 64 {
            return Err(bad("must be 1 to 64 characters"));
        }
        if !prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
        {
            return Err(bad(
                "may contain only ASCII letters, digits, '_', '-' and '.'",
            ));
        }
        Ok(Self {
            prefix: prefix.into(),
            encoder: format!("{prefix}/plant/encoder"),
            dac: format!("{prefix}/daemon/dac"),
            telemetry: format!("{prefix}/daemon/telemetry"),
            cycles: format!("{prefix}/daemon/cycles"),
            daemon_command: format!("{prefix}/daemon/command"),
            daemon_answers: format!("{prefix}/daemon/answers"),
            daemon_stats: format!("{prefix}/daemon/stats"),
            plant_command: format!("{prefix}/plant/command"),
            plant_stats: format!("{prefix}/plant/stats"),
            plant_info: format!("{prefix}/plant/info"),
        })
    }
}
