//! ipc-types's integration tests, one binary (one link; nextest runs each test in its own process).

mod layout;
mod plant_info;
