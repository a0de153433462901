//! Foxglove from a remote arm: the bridge's relayed cycles as the live server's source,
//! so `steadyctl --remote … foxglove` serves the channels and the 3D scene a local one
//! does, at the bridge's rate (100 Hz, or every cycle with `--every-cycle`).

use crate::record::RelayedCycles;
use std::time::Instant;
use steady_foxglove::{FoxgloveError, TelemetrySource};
use steady_ipc::{Command, RESULT_OK, Telemetry};

impl TelemetrySource for RelayedCycles<'_> {
    fn origin(&self) -> String {
        self.origin.clone()
    }

    fn try_next(&mut self) -> Result<Option<Telemetry>, FoxgloveError> {
        self.next()
            .map_err(|(origin, reason)| FoxgloveError::Source { origin, reason })
    }

    /// The bridge's status, asked once as the local view asks the daemon's; the cycles
    /// wait in Zenoh's queue meanwhile (at most the client's timeout).
    fn fault_reason(&mut self) -> String {
        let since = Instant::now();
        match self.remote.request(&Command::Status) {
            Ok(s) if s.result == RESULT_OK && s.fault_bits != 0 => s.fault_reason.text(),
            Ok(_) => format!(
                "(the bridge's status showed no fault within {} ms)",
                since.elapsed().as_millis()
            ),
            Err(e) => format!("(no fault sentence from the bridge: {e})"),
        }
    }
}
