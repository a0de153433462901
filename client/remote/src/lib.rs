//! steady beyond one machine, on Zenoh (its TLS and access control, no protocol of our
//! own): a bridge beside steadyd that publishes the telemetry and answers status and,
//! when allowed, commands; and the client `steadyctl --remote` uses. The bridge talks to
//! steadyd through the same iceoryx2 services as any local client, so the loop never
//! waits on the network. Key expressions, encodings and security: docs/remote.md.

mod answer;
pub mod bridge;
pub mod client;
pub mod endpoint;
mod error;
pub mod foxglove;
pub mod keys;
pub mod probe;
pub mod record;
pub mod ros2;
mod session;

pub use error::RemoteError;
