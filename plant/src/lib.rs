//! steady-plant: a process that speaks only encoder counts and DAC codes over iceoryx2,
//! backed by the simulated PHANTOM or a hardware board.

pub mod backend;
pub mod error;
pub mod gate;
pub mod hw;
pub mod runner;
pub mod stats_service;
