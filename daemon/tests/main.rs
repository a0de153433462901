//! daemon's integration tests, one binary (one link; nextest runs each test in its own process).

mod cli;
mod config_limits;
mod defaults;
mod parse_props;
