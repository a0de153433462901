//! Impedance gains: the stiffness Km and damping Dm of the desired impedance (6).

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::validate::positive;

/// Diagonal Km (N/m) and Dm (N s/m), as every parameter set in the paper's Table I is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpedanceGains {
    stiffness_n_per_m: Vector3<f64>,
    damping_n_s_per_m: Vector3<f64>,
}

impl ImpedanceGains {
    pub fn new(
        stiffness_n_per_m: Vector3<f64>,
        damping_n_s_per_m: Vector3<f64>,
    ) -> Result<Self, ControlError> {
        for k in stiffness_n_per_m.iter() {
            positive("stiffness_n_per_m", *k)?;
        }
        for d in damping_n_s_per_m.iter() {
            positive("damping_n_s_per_m", *d)?;
        }
        Ok(Self {
            stiffness_n_per_m,
            damping_n_s_per_m,
        })
    }

    /// Km = km I, Dm = dm I.
    pub fn isotropic(km: f64, dm: f64) -> Result<Self, ControlError> {
        Self::new(Vector3::repeat(km), Vector3::repeat(dm))
    }

    /// Table I, simulations: Km = 38.44 I, Dm = 12.40 I.
    pub fn table_i_simulation() -> Self {
        Self {
            stiffness_n_per_m: Vector3::repeat(38.44),
            damping_n_s_per_m: Vector3::repeat(12.40),
        }
    }

    /// Table I, experiments: Km = 7.29 I, Dm = 5.40 I.
    pub fn table_i_experiment() -> Self {
        Self {
            stiffness_n_per_m: Vector3::repeat(7.29),
            damping_n_s_per_m: Vector3::repeat(5.40),
        }
    }

    /// Table I, experiments with increased stiffness: Km = 200 I, Dm = 2 I.
    pub fn table_i_increased_stiffness() -> Self {
        Self {
            stiffness_n_per_m: Vector3::repeat(200.0),
            damping_n_s_per_m: Vector3::repeat(2.0),
        }
    }

    pub fn stiffness_n_per_m(&self) -> &Vector3<f64> {
        &self.stiffness_n_per_m
    }

    pub fn damping_n_s_per_m(&self) -> &Vector3<f64> {
        &self.damping_n_s_per_m
    }

    /// lambda_min(Km), the quantity the convergence condition compares with alpha.
    pub fn min_stiffness_n_per_m(&self) -> f64 {
        self.stiffness_n_per_m.min()
    }
}

impl Default for ImpedanceGains {
    fn default() -> Self {
        Self::table_i_simulation()
    }
}
