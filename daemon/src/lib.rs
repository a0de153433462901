//! steadyd: the real-time daemon. A pinned RT thread runs the Git-impedance loop; a
//! service thread answers commands and publishes telemetry; they share only wait-free
//! SPSC queues.

pub mod alloc_count;
pub mod blackbox;
pub mod client_errors;
pub mod clients;
pub mod command;
pub mod config;
pub mod error;
pub mod launch;
pub mod link;
pub mod rate_limit;
pub mod request;
pub mod rt;
pub mod sample_source;
pub mod service;
pub mod snapshot;
pub mod view;
pub mod wire;
