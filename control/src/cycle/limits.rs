//! The limits on what a client may command, one table: the daemon's `[limits]`, checked
//! when its configuration is read and on every command alike.

use nalgebra::Vector3;
use serde::Deserialize;
use steady_model::validate::{
    InvalidValue, at_least, at_most, finite_vector, non_negative, positive,
};

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandLimits {
    /// Longest set-point transition a client may ask for.
    pub max_transition_s: f64,
    pub max_track_radius_m: f64,
    /// Shortest concave-square period: faster, the square's corners ask for forces the
    /// tool cannot follow.
    pub min_track_period_s: f64,
    pub max_stiffness_n_per_m: f64,
    pub max_damping_n_s_per_m: f64,
}

impl Default for CommandLimits {
    /// Table I's gains with room: 500 N/m and 50 N s/m are 13 and 4 times the simulation
    /// column's, below what the 1 kHz loop keeps stable on the PHANTOM's inertia.
    fn default() -> Self {
        Self {
            max_transition_s: 60.0,
            max_track_radius_m: 0.05,
            min_track_period_s: 2.0,
            max_stiffness_n_per_m: 500.0,
            max_damping_n_s_per_m: 50.0,
        }
    }
}

impl CommandLimits {
    pub fn validate(&self) -> Result<(), InvalidValue> {
        positive("limits.max_transition_s", self.max_transition_s)?;
        positive("limits.max_track_radius_m", self.max_track_radius_m)?;
        positive("limits.min_track_period_s", self.min_track_period_s)?;
        positive("limits.max_stiffness_n_per_m", self.max_stiffness_n_per_m)?;
        positive("limits.max_damping_n_s_per_m", self.max_damping_n_s_per_m)?;
        Ok(())
    }

    pub fn transition_s(&self, over_s: f64) -> Result<f64, InvalidValue> {
        non_negative("over_s", over_s)?;
        at_most(
            "over_s",
            over_s,
            "limits.max_transition_s",
            self.max_transition_s,
        )
    }

    pub fn track(&self, radius_m: f64, period_s: f64) -> Result<(), InvalidValue> {
        positive("radius_m", radius_m)?;
        at_most(
            "radius_m",
            radius_m,
            "limits.max_track_radius_m",
            self.max_track_radius_m,
        )?;
        at_least(
            "period_s",
            period_s,
            "limits.min_track_period_s",
            self.min_track_period_s,
        )?;
        Ok(())
    }

    pub fn gains(
        &self,
        stiffness_n_per_m: f64,
        damping_n_s_per_m: f64,
    ) -> Result<(), InvalidValue> {
        positive("stiffness_n_per_m", stiffness_n_per_m)?;
        positive("damping_n_s_per_m", damping_n_s_per_m)?;
        at_most(
            "stiffness_n_per_m",
            stiffness_n_per_m,
            "limits.max_stiffness_n_per_m",
            self.max_stiffness_n_per_m,
        )?;
        at_most(
            "damping_n_s_per_m",
            damping_n_s_per_m,
            "limits.max_damping_n_s_per_m",
            self.max_damping_n_s_per_m,
        )?;
        Ok(())
    }

    /// A learned force loaded by hand may be no larger than the learning law's own bound.
    pub fn learned_force(
        &self,
        u_n: &Vector3<f64>,
        bound_n: Option<f64>,
    ) -> Result<(), InvalidValue> {
        finite_vector("learned_force_n", u_n)?;
        match bound_n {
            Some(b) => at_most("|learned_force_n|", u_n.norm(), "learning.bound_n", b).map(|_| ()),
            None => Ok(()),
        }
    }
}
