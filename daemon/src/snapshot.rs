//! What the RT thread publishes about itself, by value through lock-free queues.

use steady_ipc::{DaemonStatus, Telemetry};

/// The daemon's state as of one cycle: a DaemonStatus whose result and reason the service
/// thread fills in when it answers a request.
pub type Snapshot = DaemonStatus;

/// Everything the RT thread sends out. Variants differ in size, but boxing the large one
/// would allocate on the RT thread; the queue's slots are preallocated instead.
#[derive(Debug, Clone, Copy)]
#[allow(clippy::large_enum_variant)]
pub enum Outbound {
    Telemetry(Telemetry),
    Snapshot(Snapshot),
}
