//! steady-record: the daemon's every-cycle stream (`{prefix}/daemon/cycles`) into MCAP, read
//! back for CSV and plots. All of it runs in steadyctl; the RT thread already hands every
//! cycle to its service thread, which publishes it, so recording costs the loop nothing.

pub mod arm;
pub mod channels;
mod error;
pub mod export;
pub mod format;
mod live;
pub mod plot;
pub mod read;
pub mod urdf;
mod writer;

pub use error::RecordError;
pub use format::{CycleFormat, FormatChannel, foxglove_format};
pub use live::{
    Background, CycleSource, Ended, RecordOptions, fault_sentence, record, record_from,
};
pub use writer::{RecordSummary, Recorder};
