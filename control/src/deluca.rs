//! Baseline: De Luca and Panzieri's joint-space iterative gravity learning. A joint PD
//! plus a learned joint torque u, updated u_i = u_(i-1) + gamma eta Kp (q_d - q) every
//! T_it; at steady state u converges to the gravity torque.

use crate::error::ControlError;
use crate::gains::ImpedanceGains;
use crate::git::{GravityCompensation, samples_per_iteration};
use nalgebra::Vector3;
use steady_model::PhantomModel;
use steady_model::validate::positive;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeLucaConfig {
    pub kp_nm_per_rad: Vector3<f64>,
    pub kd_nm_s_per_rad: Vector3<f64>,
    pub gamma: f64,
    pub eta: f64,
    pub t_it_s: f64,
    pub compensation: GravityCompensation,
}

impl DeLucaConfig {
    /// Joint gains equivalent to Cartesian Km, Dm at q_d: the diagonals of J^T K J and
    /// J^T D J, so the baseline is as stiff as the impedance controller it is compared with.
    pub fn matching(
        model: &PhantomModel,
        q_d_rad: &Vector3<f64>,
        gains: &ImpedanceGains,
        gamma: f64,
        eta: f64,
        t_it_s: f64,
    ) -> Self {
        let j = model.jacobian(q_d_rad);
        let joint =
            |k: &Vector3<f64>| (j.transpose() * nalgebra::Matrix3::from_diagonal(k) * j).diagonal();
        Self {
            kp_nm_per_rad: joint(gains.stiffness_n_per_m()),
            kd_nm_s_per_rad: joint(gains.damping_n_s_per_m()),
            gamma,
            eta,
            t_it_s,
            compensation: GravityCompensation::ModelPlusLearned,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeLucaPanzieri {
    config: DeLucaConfig,
    samples_per_iteration: u64,
    samples_into_iteration: u64,
    learned_torque_nm: Vector3<f64>,
}

impl DeLucaPanzieri {
    pub fn new(config: DeLucaConfig, period_s: f64) -> Result<Self, ControlError> {
        for k in config.kp_nm_per_rad.iter() {
            positive("kp_nm_per_rad", *k)?;
        }
        for d in config.kd_nm_s_per_rad.iter() {
            positive("kd_nm_s_per_rad", *d)?;
        }
        positive("gamma", config.gamma)?;
        steady_model::validate::non_negative("eta", config.eta)?;
        Ok(Self {
            samples_per_iteration: samples_per_iteration(config.t_it_s, period_s)?,
            config,
            samples_into_iteration: 0,
            learned_torque_nm: Vector3::zeros(),
        })
    }

    pub fn learned_torque_nm(&self) -> &Vector3<f64> {
        &self.learned_torque_nm
    }

    /// tau = gamma Kp (q_d - q) - Kd qd + u_(i-1) [+ G_hat(q)], then the update.
    #[inline]
    pub fn step(
        &mut self,
        estimated_model: &PhantomModel,
        q_rad: &Vector3<f64>,
        qd_rad_per_s: &Vector3<f64>,
        q_d_rad: &Vector3<f64>,
    ) -> Vector3<f64> {
        let c = &self.config;
        let e = q_d_rad - q_rad;
        let mut tau = c.kp_nm_per_rad.component_mul(&e) * c.gamma
            - c.kd_nm_s_per_rad.component_mul(qd_rad_per_s)
            + self.learned_torque_nm;
        if c.compensation == GravityCompensation::ModelPlusLearned {
            tau += estimated_model.gravity(q_rad);
        }
        self.samples_into_iteration += 1;
        if self.samples_into_iteration >= self.samples_per_iteration {
            self.samples_into_iteration = 0;
            self.learned_torque_nm += c.kp_nm_per_rad.component_mul(&e) * (c.gamma * c.eta);
        }
        tau
    }
}
