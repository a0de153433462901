//! The paper's sufficient condition for Git to converge, evaluated over a region:
//! lambda_min(Km) > alpha with alpha >= ||dG/dq||, and gamma >= 2 b with
//! b >= ||J^-T J^-1||. Sufficient only: the law often converges when it fails.

use crate::error::ControlError;
use crate::gains::ImpedanceGains;
use crate::spectrum::singular_value_range;
use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, finite_vector};
use steady_model::{JointTrig, PhantomModel};

/// Which gravity the learned term must carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GravityScope {
    /// u learns the payload only (G_hat covers the arm).
    PayloadOnly { payload_kg: f64 },
    /// u learns the arm's gravity and the payload.
    AllGravity { payload_kg: f64 },
}

/// A Cartesian box, sampled on a grid of `samples_per_axis`^3 points through IK.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceRegion {
    pub min_m: Vector3<f64>,
    pub max_m: Vector3<f64>,
    pub samples_per_axis: usize,
}

impl Default for WorkspaceRegion {
    /// The paper's working volume with margin: the concave square spans x in
    /// [-0.02, 0.02], y in [0, 0.04]; the set-point is [0.01, 0.04, 0].
    fn default() -> Self {
        Self {
            min_m: Vector3::new(-0.03, -0.01, -0.02),
            max_m: Vector3::new(0.03, 0.05, 0.02),
            samples_per_axis: 7,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Certificate {
    /// max ||dG/dq||_2 over the region, N m/rad.
    pub alpha: f64,
    pub alpha_at_m: Vector3<f64>,
    /// max ||J^-T J^-1||_2 = 1 / sigma_min(J)^2 over the region, rad^2/m^2.
    pub b: f64,
    pub b_at_m: Vector3<f64>,
    pub lambda_min_stiffness: f64,
    pub gamma: f64,
    /// lambda_min(Km) - alpha: positive when the stiffness condition holds.
    pub stiffness_margin: f64,
    /// gamma - 2 b: non-negative when the gain condition holds.
    pub gamma_margin: f64,
    pub points: usize,
}

impl Certificate {
    pub fn stiffness_condition_holds(&self) -> bool {
        self.stiffness_margin > 0.0
    }
    pub fn gamma_condition_holds(&self) -> bool {
        self.gamma_margin >= 0.0
    }
    pub fn holds(&self) -> bool {
        self.stiffness_condition_holds() && self.gamma_condition_holds()
    }
}

/// ||dG/dq||_2 at the pose of `t` of the gravity u must learn: the payload's (`loaded`
/// minus `bare`), or all of it with `arm_too`. Also used by the cycle's limits.
pub(crate) fn gravity_gradient_norm(
    loaded: &PhantomModel,
    bare: &PhantomModel,
    arm_too: bool,
    t: &JointTrig,
) -> f64 {
    let mut gradient = loaded.gravity_gradient_at(t);
    if !arm_too {
        gradient -= bare.gravity_gradient_at(t);
    }
    // dG/dq is diagonal: its spectral norm is its largest diagonal entry in size.
    gradient.amax()
}

/// Evaluates the condition for `model` (the estimated one) over `region`.
pub fn certify(
    model: &PhantomModel,
    scope: GravityScope,
    gains: &ImpedanceGains,
    gamma: f64,
    region: &WorkspaceRegion,
) -> Result<Certificate, ControlError> {
    steady_model::validate::positive("gamma", gamma)?;
    finite_vector("region_min_m", &region.min_m)?;
    finite_vector("region_max_m", &region.max_m)?;
    if region.samples_per_axis < 2 || region.samples_per_axis > 101 {
        return Err(InvalidValue::OutOfRange {
            name: "samples_per_axis",
            value: region.samples_per_axis as f64,
            reason: "must be between 2 and 101",
        }
        .into());
    }
    let (payload_kg, arm_too) = match scope {
        GravityScope::PayloadOnly { payload_kg } => (payload_kg, false),
        GravityScope::AllGravity { payload_kg } => (payload_kg, true),
    };
    let loaded = model.with_payload(payload_kg)?;
    let bare = model.with_payload(0.0)?;

    let n = region.samples_per_axis;
    let mut cert = Certificate {
        alpha: 0.0,
        alpha_at_m: region.min_m,
        b: 0.0,
        b_at_m: region.min_m,
        lambda_min_stiffness: gains.min_stiffness_n_per_m(),
        gamma,
        stiffness_margin: 0.0,
        gamma_margin: 0.0,
        points: 0,
    };
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let f = |idx: usize, axis: usize| {
                    region.min_m[axis]
                        + (region.max_m[axis] - region.min_m[axis]) * idx as f64 / (n - 1) as f64
                };
                let x = Vector3::new(f(i, 0), f(j, 1), f(k, 2));
                let q = model.inverse_kinematics(&x)?;
                let trig = JointTrig::new(&q);
                let alpha = gravity_gradient_norm(&loaded, &bare, arm_too, &trig);
                if alpha > cert.alpha {
                    cert.alpha = alpha;
                    cert.alpha_at_m = x;
                }
                let (sigma_min, _) = singular_value_range(&model.kinematics().jacobian(&trig));
                let b = if sigma_min > 0.0 {
                    1.0 / (sigma_min * sigma_min)
                } else {
                    f64::INFINITY
                };
                if b > cert.b {
                    cert.b = b;
                    cert.b_at_m = x;
                }
                cert.points += 1;
            }
        }
    }
    cert.stiffness_margin = cert.lambda_min_stiffness - cert.alpha;
    cert.gamma_margin = gamma - 2.0 * cert.b;
    Ok(cert)
}
