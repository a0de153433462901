//! steady-lab: the control core from `steady-control` against the PHANTOM model from
//! `steady-model`, in-process and far faster than real time, on exactly the code the
//! daemon runs. It reproduces the paper's figures.

pub mod cli;
pub mod commands;
pub mod error;
pub mod figures;
mod laws;
pub mod metrics;
pub mod output;
pub mod scenario;
pub mod sim;

pub use error::LabError;
