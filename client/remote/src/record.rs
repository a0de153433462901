//! A recording of a remote arm: the bridge's relayed cycles as the recorder's source, so
//! `steadyctl --remote … record` writes the MCAP a local recording would (every cycle
//! when the bridge serves `--every-cycle`; otherwise the gaps are counted as dropped).

use crate::client::{Cycles, Remote};
use std::time::{Duration, Instant};
use steady_ipc::{Command, RESULT_OK, Telemetry};
use steady_record::{CycleSource, RecordError};

pub struct RemoteCycles<'a> {
    remote: &'a Remote,
    cycles: Cycles,
    origin: String,
}

impl<'a> RemoteCycles<'a> {
    /// Subscribes now: cycles relayed from here on are recorded.
    pub fn subscribe(remote: &'a Remote, origin: String) -> Result<Self, crate::RemoteError> {
        Ok(Self {
            remote,
            cycles: remote.cycles()?,
            origin,
        })
    }
}

impl CycleSource for RemoteCycles<'_> {
    fn origin(&self) -> String {
        self.origin.clone()
    }

    fn try_next(&mut self) -> Result<Option<Telemetry>, RecordError> {
        self.cycles.try_next().map_err(|e| RecordError::Source {
            origin: self.origin.clone(),
            reason: e.to_string(),
        })
    }

    /// Zenoh keeps a session through a cut link for its lease (10 s): the recording waits
    /// as long, and counts what the cut lost as dropped.
    fn silence(&self) -> Duration {
        Duration::from_secs(12)
    }

    /// As a local recording asks: the status again until it shows the bits, for 2 s.
    fn fault_reason(&mut self, bits: u32) -> String {
        const PATIENCE: Duration = Duration::from_secs(2);
        let since = Instant::now();
        while since.elapsed() < PATIENCE {
            if let Ok(s) = self.remote.request(&Command::Status)
                && s.result == RESULT_OK
                && s.fault_bits & bits == bits
            {
                return s.fault_reason.text();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        "(the bridge's status did not show this fault within 2 s)".into()
    }
}
