//! The messages steady's processes exchange over iceoryx2, and the names of the services
//! that carry them. Every type is `#[repr(C)]`, plain old data, with an explicit iceoryx2
//! type name and a protocol version as its first field, so that a client in another
//! language can use them through iceoryx2's own bindings. Byte layouts: docs/ipc.md (a
//! test checks it against these definitions).

pub use steady_access as access;
mod bytes;
pub mod client;
pub mod error;
pub mod files;
pub mod gate;
pub mod layout;
pub mod link;
mod messages;
mod names;
mod plant_info;
mod request;
pub mod services;
mod text;
pub mod timing;
pub mod verdict;
pub mod wakeup;

pub use bytes::WrongSize;
pub use error::IpcError;
pub use iceoryx2;
pub use messages::*;
pub use names::{DEFAULT_PREFIX, NameError, ServiceNames};
pub use plant_info::PlantInfoError;
pub use request::DecodeError;
pub use steady_control::cycle::{Command, GainsChange};
pub use text::Reason;

/// Bumped whenever a layout or a meaning changes; a receiver rejects other versions.
pub const PROTOCOL_VERSION: u32 = 5;
