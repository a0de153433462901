//! steady's control core: pure, allocation-free step functions. State + measurement in,
//! torque out; no IO, no clock. The daemon wraps them with IO, the lab runs them against
//! the model in-process.
//!
//! Terms follow the paper: x_d the desired pose, Km the stiffness, Dm the damping, u the
//! learned force of gravity iterative learning (Git), gamma and eta its gain and rate,
//! T_it its iteration period.

pub mod certificate;
mod controller;
pub mod cycle;
pub mod deluca;
mod error;
mod gains;
mod git;
mod impedance;
pub mod momentum;
pub mod ndob;
mod reference;
pub mod safety;
mod spectrum;
pub mod stale;
mod startup;
pub mod thermal;
mod velocity;
pub mod workspace;

pub use controller::{
    ControlOutput, ControllerConfig, GitImpedanceController, Measurement, StepFlags,
};
pub use error::ControlError;
pub use gains::ImpedanceGains;
pub use git::{GitConfig, GitLearner, GravityCompensation};
pub use impedance::{ImpedanceLaw, ImpedanceTorque, SingularityGuard};
pub use reference::{ConcaveSquare, RefSample, Reference, SetPoint, StandardReference, Transition};
pub use startup::{StartupInterpolation, StartupVelocity};
pub use velocity::{
    AdaptiveWindow, DEFAULT_FOAW_BAND_COUNTS, DEFAULT_FOAW_WINDOW, DEFAULT_OBSERVER_BAND_COUNTS,
    DEFAULT_OBSERVER_INTERACTION_HZ, DEFAULT_OBSERVER_QUIET_HZ, DEFAULT_OBSERVER_TRACKING_HZ,
    DEFAULT_VELOCITY_CUTOFF_HZ, ModelObserver, ObserverBandwidths, VelocityEstimation,
    VelocityEstimator, VelocityFilter, VelocityInput,
};
