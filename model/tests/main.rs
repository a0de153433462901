//! model's integration tests, one binary (one link; nextest runs each test in its own process).

mod bad_input;
mod calibration;
mod common;
mod dynamics;
mod kinematics;
mod plant;
