//! control's integration tests, one binary (one link; nextest runs each test in its own process).

mod bad_input;
mod baselines;
mod combination;
mod common;
mod cycle;
mod faults;
mod phri;
mod safety;
mod set_point;
mod stale;
mod stop;
mod tracking_and_certificate;
