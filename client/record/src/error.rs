//! steady-record's errors: each names the file (or topic) and the reason.

use std::path::{Path, PathBuf};
use steady_cli::FileError;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    File(#[from] FileError),
    /// The MCAP writer refused to start, write or finish the file.
    /// `cause` is the error and every error beneath it: "I/O error from writing, or
    /// reading a compression stream: No space left on device (os error 28)".
    #[error("cannot {action} {}: {cause}", path.display())]
    Mcap {
        action: &'static str,
        path: PathBuf,
        cause: String,
    },
    #[error("{} exists: refused (give --force to overwrite it, or another name)", path.display())]
    Exists { path: PathBuf },
    #[error("cannot add schema {name}: {cause}")]
    Schema { name: String, cause: String },
    #[error("cannot add channel {topic}: {cause}")]
    Channel { topic: String, cause: String },
    /// A format wrote to a topic it did not declare among its channels.
    #[error("no channel {topic} was declared for a message written to it")]
    NoChannel { topic: String },
    /// A format could not encode a cycle's message (`cause` names the message type).
    #[error("cannot encode the message for {topic}: {cause}")]
    Encode { topic: String, cause: String },
    #[error("cycle {cycle} after cycle {last}: a new daemon")]
    Restart { cycle: u64, last: u64 },
    /// The iceoryx2 subscription to the daemon's cycles.
    #[error(transparent)]
    Ipc(#[from] steady_ipc::IpcError),
    #[error("no cycles from {origin} within {wait_s:.1} s: is it running?")]
    NoCycles { origin: String, wait_s: f64 },
    /// The source beyond this machine failed (a remote bridge's session).
    #[error("{origin}: {reason}")]
    Source { origin: String, reason: String },
    #[error("the recorder thread panicked")]
    Panicked,
    // Reading a recording back.
    #[error("{} is not a readable MCAP file: {source}", path.display())]
    NotMcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{} has no MCAP summary: was the recording cut off?", path.display())]
    NoSummary { path: PathBuf },
    #[error("{}: metadata '{name}': {source}", path.display())]
    Metadata {
        path: PathBuf,
        name: String,
        source: mcap::McapError,
    },
    #[error("{}: {source}", path.display())]
    Stream {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{}: message {index}: {source}", path.display())]
    Message {
        path: PathBuf,
        index: usize,
        source: mcap::McapError,
    },
    #[error("{}: topic {topic} is encoded as '{encoding}', neither protobuf nor json", path.display())]
    Encoding {
        path: PathBuf,
        topic: String,
        encoding: String,
    },
    /// A protobuf channel whose schema does not describe its messages.
    #[error("{}: topic {topic}'s schema {schema}: {reason}", path.display())]
    BadSchema {
        path: PathBuf,
        topic: String,
        schema: String,
        reason: String,
    },
    #[error("{}: message {index} on {topic}: {reason}", path.display())]
    Protobuf {
        path: PathBuf,
        index: usize,
        topic: String,
        reason: String,
    },
    #[error("{}: message {index} on {topic}: {source}", path.display())]
    Json {
        path: PathBuf,
        index: usize,
        topic: String,
        source: serde_json::Error,
    },
    #[error("{topic} message {row} has field '{field}', which its first message lacked")]
    NewField {
        topic: String,
        row: u64,
        field: String,
    },
    #[error("{} holds no messages to plot", path.display())]
    NothingToPlot { path: PathBuf },
    #[error(transparent)]
    Plot(#[from] steady_plot::PlotError),
}

impl RecordError {
    /// `cannot <action> <path>: <the MCAP error>`.
    pub fn mcap(action: &'static str, path: &Path, source: mcap::McapError) -> Self {
        Self::Mcap {
            action,
            path: path.to_path_buf(),
            cause: cause(&source),
        }
    }
}

/// An error and every error beneath it, so that the cause is not lost: mcap's own
/// message for an I/O error does not name it.
pub fn cause(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut next = error.source();
    while let Some(e) = next {
        text = format!("{text}: {e}");
        next = e.source();
    }
    text
}
