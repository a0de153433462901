//! Where the served telemetry comes from: the daemon on this machine (its `telemetry`
//! service, here), or a remote bridge's relayed cycles (steady_remote::foxglove). The
//! server does the same with either: the recorder's `CycleSource` has the same shape.

use crate::FoxgloveError;
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::iceoryx2::prelude::Node;
use steady_ipc::services;
use steady_ipc::{Command, ServiceNames, Telemetry};

pub trait TelemetrySource {
    /// Where the telemetry comes from, for the server's name and the errors.
    fn origin(&self) -> String;
    /// The next record that has arrived, if any, without waiting.
    fn try_next(&mut self) -> Result<Option<Telemetry>, FoxgloveError>;
    /// The daemon's sentence for the fault a record just showed, asked once: a live view
    /// does not wait for it.
    fn fault_reason(&mut self) -> String;
}

/// The daemon's `telemetry` service under a prefix.
pub(crate) struct DaemonTelemetry<'a> {
    pub names: &'a ServiceNames,
    pub telemetry: Subscriber<services::Ipc, Telemetry, ()>,
    /// Opened at the first fault: the fault's sentence is in the daemon's status, the
    /// telemetry has only its bits.
    pub status: Option<Clients>,
    /// The subscriber's node, kept as long as it.
    pub _node: Node<services::Ipc>,
}

impl TelemetrySource for DaemonTelemetry<'_> {
    fn origin(&self) -> String {
        format!("steadyd under prefix '{}'", self.names.prefix)
    }

    fn try_next(&mut self) -> Result<Option<Telemetry>, FoxgloveError> {
        let sample = self
            .telemetry
            .receive()
            .map_err(|e| FoxgloveError::Ipc(e.to_string()))?;
        Ok(sample.map(|s| *s.payload()))
    }

    fn fault_reason(&mut self) -> String {
        if self.status.is_none() {
            self.status = Clients::new(self.names, Duration::from_millis(500)).ok();
        }
        let since = Instant::now();
        match self.status.as_ref().map(|c| c.request(&Command::Status)) {
            Some(Ok(s)) if s.fault_bits != 0 => s.fault_reason.text(),
            _ => format!(
                "(no fault sentence from the daemon within {} ms)",
                since.elapsed().as_millis()
            ),
        }
    }
}
