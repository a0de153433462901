//! Checks on what clients send, done on the command thread (which may allocate for its
//! messages) before anything reaches the RT thread.

use nalgebra::Vector3;
use steady_model::PhantomModel;

pub fn set_point(x_m: &Vector3<f64>) -> Result<Vector3<f64>, String> {
    steady_control::workspace::check_set_point(&PhantomModel::default(), x_m)
        .map_err(|e| e.to_string())
}
