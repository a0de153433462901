//! Why a step on the IPC path failed: each variant is one step (a node, a service, a port,
//! a send, a receive, a wake-up, an answer), names the service or the message, and keeps
//! iceoryx2's own error as its source.

use crate::access::{AccessError, ForeignService};
use crate::services::PublisherError;

/// An iceoryx2 error, boxed: its error types differ per call.
pub type IoxError = Box<dyn std::error::Error + Send + Sync>;

/// The kinds of port a service gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PortKind {
    Subscriber,
    Server,
    Client,
    Listener,
    Notifier,
}

impl std::fmt::Display for PortKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PortKind::Subscriber => "a subscriber",
            PortKind::Server => "a server",
            PortKind::Client => "a client",
            PortKind::Listener => "a listener",
            PortKind::Notifier => "a notifier",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The IPC root refuses this user, is not there yet, or is a telemetry view.
    #[error(transparent)]
    Access(#[from] AccessError),
    /// The service was made first by another user.
    #[error(transparent)]
    Foreign(#[from] ForeignService),
    /// A name iceoryx2 does not take (a node, a service, the root's path or prefix).
    #[error("'{name}' is not a valid iceoryx2 {what}: {source}")]
    Name {
        what: &'static str,
        name: String,
        source: IoxError,
    },
    #[error("cannot create the iceoryx2 node {node}: {source}")]
    Node { node: String, source: IoxError },
    /// A serving process found the service made with other settings.
    #[error(
        "service {service} exists with other settings ({source:?}){made_by}: stop the process that made it (iceoryx2 removes a service with its last user), then start again"
    )]
    Settings {
        service: String,
        /// ", made by <who>", or empty when not known.
        made_by: String,
        source: IoxError,
    },
    /// A client found no service to open.
    #[error(
        "cannot open {service} ({source:?}): is steadyd (and steady-plant) running under this prefix?"
    )]
    Open { service: String, source: IoxError },
    #[error("cannot open or create {service}: {source}")]
    Service { service: String, source: IoxError },
    #[error("cannot open or create the event service {service}: {source}")]
    Event { service: String, source: IoxError },
    #[error(transparent)]
    Publisher(#[from] PublisherError),
    #[error("cannot create {port} on {service}: {source}")]
    Port {
        port: PortKind,
        service: String,
        source: IoxError,
    },
    #[error("cannot loan a sample for {what}: {source}")]
    Loan {
        what: &'static str,
        source: IoxError,
    },
    /// Sending `what` (a message's name: "a DAC command") failed.
    #[error("cannot send {what}: {source}")]
    Send {
        what: &'static str,
        source: IoxError,
    },
    #[error("cannot receive {what}: {source}")]
    Receive {
        what: &'static str,
        source: IoxError,
    },
    #[error("cannot wake the listeners of {service}: {source}")]
    Notify { service: String, source: IoxError },
    #[error("waiting for a wake-up on {service} failed: {source}")]
    Wait { service: String, source: IoxError },
    /// Nothing answered a request within the client's timeout.
    #[error("no answer from {who} within {ms} ms: is it running?")]
    NoAnswer { who: &'static str, ms: u128 },
    /// A command sent and not answered in time: it may still be applied.
    #[error(
        "no reply from steadyd within {ms} ms; the command may have been applied: check status"
    )]
    NoReply { ms: u128 },
    #[error("cannot tell whether a {role} is running under prefix '{prefix}' ({source:?})")]
    InstanceCheck {
        role: String,
        prefix: String,
        source: IoxError,
    },
}

impl IpcError {
    /// `map_err(IpcError::sending("a DAC command"))`: allocates nothing until it fails.
    pub fn sending<E: Into<IoxError>>(what: &'static str) -> impl FnOnce(E) -> Self {
        move |e| Self::Send {
            what,
            source: e.into(),
        }
    }

    pub fn loaning<E: Into<IoxError>>(what: &'static str) -> impl FnOnce(E) -> Self {
        move |e| Self::Loan {
            what,
            source: e.into(),
        }
    }

    pub fn receiving<E: Into<IoxError>>(what: &'static str) -> impl FnOnce(E) -> Self {
        move |e| Self::Receive {
            what,
            source: e.into(),
        }
    }

    /// Making `port` on the service `service`.
    pub fn creating<E: Into<IoxError>>(
        port: PortKind,
        service: &str,
    ) -> impl FnOnce(E) -> Self + '_ {
        move |e| Self::Port {
            port,
            service: service.to_string(),
            source: e.into(),
        }
    }

    /// Opening or making the service `service`.
    pub fn opening<E: Into<IoxError>>(service: &str) -> impl FnOnce(E) -> Self + '_ {
        move |e| Self::Service {
            service: service.to_string(),
            source: e.into(),
        }
    }

    pub(crate) fn name<'a, E: Into<IoxError>>(
        what: &'static str,
        name: &'a str,
    ) -> impl FnOnce(E) -> Self + 'a {
        move |e| Self::Name {
            what,
            name: name.to_string(),
            source: e.into(),
        }
    }
}
