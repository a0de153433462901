//! The cross-process tests, one binary (one link; nextest runs each test in its own process).

mod access;
mod bench;
mod calibration;
mod client_misuse;
mod crashes;
mod daemon_plant;
mod docs_numbers;
mod foreign;
mod foxglove;
mod foxglove_access;
mod hardware;
mod ipc_doc;
mod one_clock;
mod python;
mod recording;
mod remote;
mod remote_hosts;
mod service_load;
mod signals;
mod soak;
mod squatting;
mod steadyctl;
mod up;
mod view;
