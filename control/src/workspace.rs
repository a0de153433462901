//! Where a set-point may be: reachable, inside the joint limits, away from singularities.
//! Every process that accepts a set-point from a user checks it with this.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::{JointLimits, PhantomModel};

/// Nearer a singularity than this and a set-point is refused: J^-1 would be damped and
/// the stiffness seen at the tip would be far from Km.
pub const MIN_SINGULARITY_MEASURE: f64 = 0.1;

/// The joint angles of a valid set-point, or why it is not one.
pub fn check_set_point(
    model: &PhantomModel,
    x_m: &Vector3<f64>,
) -> Result<Vector3<f64>, ControlError> {
    let q = model.inverse_kinematics(x_m)?;
    // Formatted only for a refusal: a valid set-point allocates nothing.
    let at = || format!("set-point [{:.4}, {:.4}, {:.4}] m", x_m.x, x_m.y, x_m.z);
    if let Some(v) = JointLimits::default().violation(&q) {
        return Err(ControlError::Workspace(format!(
            "{} needs joints outside their range: {v}",
            at()
        )));
    }
    let w = model.singularity_measure(&q);
    if w < MIN_SINGULARITY_MEASURE {
        return Err(ControlError::Workspace(format!(
            "{} is near a singularity (measure {w:.3} < {MIN_SINGULARITY_MEASURE})",
            at()
        )));
    }
    Ok(q)
}
