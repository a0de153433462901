//! A remote arm's relayed cycles as a source, for the recorder (`steadyctl --remote …
//! record` writes the MCAP a local recording would: every cycle when the bridge serves
//! `--every-cycle`; otherwise the gaps are counted as dropped) and for the Foxglove
//! server (crate::foxglove).

use crate::client::{Cycles, Remote};
use std::time::Duration;
use steady_ipc::{Command, Telemetry};
use steady_record::{CycleSource, RecordError};

pub struct RelayedCycles<'a> {
    pub(crate) remote: &'a Remote,
    cycles: Cycles,
    pub(crate) origin: String,
}

impl<'a> RelayedCycles<'a> {
    /// Subscribes now: cycles relayed from here on are taken.
    pub fn subscribe(remote: &'a Remote, origin: String) -> Result<Self, crate::RemoteError> {
        Ok(Self {
            remote,
            cycles: remote.cycles()?,
            origin,
        })
    }

    /// The next relayed cycle, if one has arrived; a failure as one line naming the bridge.
    pub(crate) fn next(&self) -> Result<Option<Telemetry>, (String, String)> {
        self.cycles
            .try_next()
            .map_err(|e| (self.origin.clone(), e.to_string()))
    }
}

impl CycleSource for RelayedCycles<'_> {
    fn origin(&self) -> String {
        self.origin.clone()
    }

    fn try_next(&mut self) -> Result<Option<Telemetry>, RecordError> {
        self.next()
            .map_err(|(origin, reason)| RecordError::Source { origin, reason })
    }

    fn fault_reason(&mut self, bits: u32) -> String {
        let remote = self.remote;
        steady_record::fault_sentence(bits, "bridge", || remote.request(&Command::Status).ok())
    }

    /// Zenoh keeps a session through a cut link for its lease (10 s): the recording waits
    /// as long, and counts what the cut lost as dropped.
    fn silence(&self) -> Duration {
        Duration::from_secs(12)
    }
}
