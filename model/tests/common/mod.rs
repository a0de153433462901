// Shared helpers for the model's integration tests.
#![allow(dead_code)]

use nalgebra::{Matrix3, Vector3};
use steady_model::{JointLimits, PhantomModel};

/// Joint configurations on a grid over the mechanism's range, away from its edges.
pub fn workspace_grid() -> Vec<Vector3<f64>> {
    let limits = JointLimits::default();
    let deg = std::f64::consts::PI / 180.0;
    let mut out = Vec::new();
    for a in (-80..=80).step_by(20) {
        for b in (-60..=90).step_by(15) {
            for c in (-20..=120).step_by(14) {
                let q = Vector3::new(a as f64 * deg, b as f64 * deg, c as f64 * deg);
                if limits.contains(&q) {
                    out.push(q);
                }
            }
        }
    }
    out
}

pub fn payloads() -> [f64; 3] {
    [0.0, 0.125, 0.25]
}

pub fn model_with(payload_kg: f64) -> PhantomModel {
    PhantomModel::default().with_payload(payload_kg).unwrap()
}

/// dM/dt along qd by central differences.
pub fn mass_matrix_rate(m: &PhantomModel, q: &Vector3<f64>, qd: &Vector3<f64>) -> Matrix3<f64> {
    let h = 1e-6;
    (m.mass_matrix(&(q + qd * h)) - m.mass_matrix(&(q - qd * h))) / (2.0 * h)
}

pub fn max_abs(m: &Matrix3<f64>) -> f64 {
    m.iter().fold(0.0_f64, |a, v| a.max(v.abs()))
}
