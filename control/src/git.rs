//! Gravity iterative learning (Git): the learned Cartesian force u and its update law (32),
//! u_i = u_(i-1) + gamma eta Km (x_d - x), run every T_it.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, finite_vector, non_negative, positive};

/// What the learned term compensates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GravityCompensation {
    /// tau includes G_hat(q) + J^T u: u learns only what the model lacks (the payload), as
    /// in the paper's simulations.
    #[default]
    ModelPlusLearned,
    /// tau includes J^T u in place of G_hat, as in controllers (9) and (10): u learns all
    /// of gravity.
    LearnedOnly,
}

/// The learning law's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GitConfig {
    gamma: f64,
    eta: f64,
    t_it_s: f64,
    bound_n: Option<f64>,
    compensation: GravityCompensation,
}

impl GitConfig {
    /// Runs (32) every `t_it_s` with rate `eta` (the paper's "without scaling" form when
    /// T_it is a steady-state period such as 1 s and eta = 1).
    pub fn new(gamma: f64, eta: f64, t_it_s: f64) -> Result<Self, ControlError> {
        positive("gamma", gamma)?;
        non_negative("eta", eta)?;
        positive("t_it_s", t_it_s)?;
        Ok(Self {
            gamma,
            eta,
            t_it_s,
            bound_n: None,
            compensation: GravityCompensation::default(),
        })
    }

    /// The steady-state scaling strategy: a law meant for steady-state period
    /// `steady_t_it_s` at rate `steady_eta` run every sample with eta scaled by
    /// period_s / steady_t_it_s (eta = 1 at 1 s becomes 0.001 per 1 ms sample).
    pub fn scaled_per_sample(
        gamma: f64,
        steady_eta: f64,
        steady_t_it_s: f64,
        period_s: f64,
    ) -> Result<Self, ControlError> {
        positive("steady_t_it_s", steady_t_it_s)?;
        positive("period_s", period_s)?;
        non_negative("eta", steady_eta)?;
        Self::new(gamma, steady_eta * period_s / steady_t_it_s, period_s)
    }

    /// Table I's default: gamma = 1, eta = 0.001 per 1 ms sample.
    pub fn table_i(period_s: f64) -> Result<Self, ControlError> {
        Self::new(1.0, 0.001, period_s)
    }

    /// Caps |u| (N); the learned force is scaled back onto the ball when it grows past it.
    pub fn with_bound_n(mut self, bound_n: Option<f64>) -> Result<Self, ControlError> {
        if let Some(b) = bound_n {
            positive("learned_force_bound_n", b)?;
        }
        self.bound_n = bound_n;
        Ok(self)
    }

    pub fn with_compensation(mut self, compensation: GravityCompensation) -> Self {
        self.compensation = compensation;
        self
    }

    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    pub fn eta(&self) -> f64 {
        self.eta
    }
    pub fn t_it_s(&self) -> f64 {
        self.t_it_s
    }
    pub fn bound_n(&self) -> Option<f64> {
        self.bound_n
    }
    pub fn compensation(&self) -> GravityCompensation {
        self.compensation
    }
}

/// The learner's state: u and where it is in the current iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GitLearner {
    config: GitConfig,
    samples_per_iteration: u64,
    samples_into_iteration: u64,
    learned_force_n: Vector3<f64>,
    enabled: bool,
    /// Held by the loop (a fault, a shutdown): no update, whatever `enabled` says.
    held: bool,
}

impl GitLearner {
    /// T_it must be a whole number (>= 1) of control periods.
    pub fn new(config: GitConfig, period_s: f64) -> Result<Self, ControlError> {
        let samples_per_iteration = samples_per_iteration(config.t_it_s, period_s)?;
        Ok(Self {
            config,
            samples_per_iteration,
            samples_into_iteration: 0,
            learned_force_n: Vector3::zeros(),
            enabled: true,
            held: false,
        })
    }

    pub fn config(&self) -> &GitConfig {
        &self.config
    }

    /// Swaps the parameters at a cycle boundary; u is kept, so the change is bumpless.
    pub fn set_config(&mut self, config: GitConfig, period_s: f64) -> Result<(), ControlError> {
        self.samples_per_iteration = samples_per_iteration(config.t_it_s, period_s)?;
        self.samples_into_iteration = 0;
        self.config = config;
        self.learned_force_n = self.bounded(self.learned_force_n);
        Ok(())
    }

    pub fn learned_force_n(&self) -> &Vector3<f64> {
        &self.learned_force_n
    }

    /// Loads a learned force (a known tool's, saved earlier). Validated and bounded.
    pub fn set_learned_force_n(&mut self, u_n: Vector3<f64>) -> Result<(), ControlError> {
        finite_vector("learned_force_n", &u_n)?;
        if let Some(b) = self.config.bound_n
            && u_n.norm() > b
        {
            return Err(InvalidValue::OutOfRange {
                name: "learned_force_n",
                value: u_n.norm(),
                reason: "its magnitude exceeds the learned-force bound",
            }
            .into());
        }
        self.learned_force_n = u_n;
        Ok(())
    }

    pub fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// Learning off freezes u where it is (it is still applied); on resumes the updates.
    pub fn set_enabled(&mut self, enabled: bool) {
        self.enabled = enabled;
    }

    /// The loop holds learning while the arm is not driven (a fault ramping out, a
    /// shutdown): the error then is the arm falling, not a weight to learn. u is kept and
    /// applied; the user's on/off is untouched.
    pub fn set_held(&mut self, held: bool) {
        self.held = held;
    }

    pub fn is_held(&self) -> bool {
        self.held
    }

    /// u := 0 and a fresh iteration.
    pub fn reset(&mut self) {
        self.learned_force_n = Vector3::zeros();
        self.samples_into_iteration = 0;
    }

    /// Called once per control period, after the torque that used u_(i-1) was computed.
    /// Returns true when this sample closed an iteration and u was updated.
    #[inline]
    pub fn observe(&mut self, stiffness_n_per_m: &Vector3<f64>, error_m: &Vector3<f64>) -> bool {
        if !self.enabled || self.held {
            return false;
        }
        self.samples_into_iteration += 1;
        if self.samples_into_iteration < self.samples_per_iteration {
            return false;
        }
        self.samples_into_iteration = 0;
        let step = stiffness_n_per_m.component_mul(error_m) * (self.config.gamma * self.config.eta);
        self.learned_force_n = self.bounded(self.learned_force_n + step);
        true
    }

    fn bounded(&self, u: Vector3<f64>) -> Vector3<f64> {
        match self.config.bound_n {
            Some(b) if u.norm() > b => u * (b / u.norm()),
            _ => u,
        }
    }
}

pub(crate) fn samples_per_iteration(t_it_s: f64, period_s: f64) -> Result<u64, ControlError> {
    positive("period_s", period_s)?;
    positive("t_it_s", t_it_s)?;
    let n = (t_it_s / period_s).round();
    if n < 1.0 || ((n * period_s) - t_it_s).abs() > 1e-9 * t_it_s.max(1.0) {
        return Err(InvalidValue::OutOfRange {
            name: "t_it_s",
            value: t_it_s,
            reason: "must be a whole number (at least 1) of control periods",
        }
        .into());
    }
    if n > 1e12 {
        return Err(InvalidValue::OutOfRange {
            name: "t_it_s",
            value: t_it_s,
            reason: "is absurdly long compared with the control period",
        }
        .into());
    }
    Ok(n as u64)
}
