use steady_ipc::IpcError;

/// Why the bridge or a remote client could not do what it was asked; each names the value.
#[derive(Debug, thiserror::Error)]
pub enum RemoteError {
    #[error("endpoint {endpoint:?}: {reason}")]
    Endpoint {
        endpoint: String,
        reason: &'static str,
    },
    #[error("name {name:?} in a key: {reason}")]
    Name { name: String, reason: &'static str },
    #[error("{endpoint} is a tls/ endpoint: give --tls-dir with ca.pem, cert.pem, key.pem")]
    NeedsTlsDir { endpoint: String },
    #[error("the bridge's query thread ended by a panic")]
    QueryThread,
    #[error(
        "{endpoint} is not loopback: a bridge beyond this machine needs mutual TLS (a tls/ endpoint and --tls-dir with ca.pem, cert.pem, key.pem)"
    )]
    NeedsTls { endpoint: String },
    #[error(
        "commands on {endpoint} need an access-control file (--acl) that names the certificates allowed them"
    )]
    CommandsNeedAcl { endpoint: String },
    #[error("--ros2-caller gives ROS 2 services, which are commands: it needs --allow-commands")]
    CallersNeedCommands,
    #[error("{path}: {reason}")]
    File { path: String, reason: String },
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("no answer from {key} within {timeout_ms} ms (no bridge there, or not allowed)")]
    NoAnswer { key: String, timeout_ms: u64 },
    #[error("{key}: {reason}")]
    Refused { key: String, reason: String },
    #[error(transparent)]
    Bytes(#[from] steady_ipc::WrongSize),
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Ros2(#[from] steady_ros2::Ros2Error),
}

impl From<zenoh::Error> for RemoteError {
    fn from(e: zenoh::Error) -> Self {
        Self::Zenoh(e.to_string())
    }
}
