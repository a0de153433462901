//! The PHANTOM Premium 1.5A: kinematics, dynamics with an end-effector payload,
//! calibration between SI units and encoder/DAC counts, and a plant integrator.
//!
//! Frame (the paper's): origin at the end effector when q = 0, y up (gravity along -y),
//! z horizontally from the base toward the user, x = y cross z. q3 is an absolute angle.

pub mod calibration;
pub mod dynamics;
mod error;
pub mod friction;
pub mod kinematics;
pub mod limits;
mod model;
pub mod params;
mod period;
pub mod plant;
pub mod validate;

pub use calibration::{
    Calibration, CalibrationError, Conversions, DacCodes, DacSpec, JointCalibration,
};
pub use error::ModelError;
pub use friction::{JointFriction, reflected_rotor_inertia};
pub use kinematics::{JointTrig, Kinematics};
pub use limits::{JointLimitViolation, JointLimits, TorqueLimits};
pub use model::{DecoupledInertia, ForwardTerms, ModelTerms, MotionTerms, PhantomModel, PoseTerms};
pub use params::{Inertia, PhantomParams};
pub use period::Period;
pub use plant::{IntegrationError, JointState, PlantExtras, PlantSimulator};

/// Gravity-compensating Cartesian force for a point payload: [0, m g, 0] N.
pub fn payload_force_n(payload_kg: f64, gravity_mps2: f64) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(0.0, payload_kg * gravity_mps2, 0.0)
}
