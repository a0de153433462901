//! What one simulated run is: task, learner, observer, gains, payload events and hands.
//! Everything is validated here, so the runner never sees a bad value.

use crate::error::LabError;
use nalgebra::Vector3;
use steady_control::safety::SafetyLimits;
use steady_control::{
    ConcaveSquare, ControlError, GitConfig, GravityCompensation, ImpedanceGains, StartupVelocity,
    VelocityEstimation,
};
use steady_model::validate::{InvalidValue, finite_vector, non_negative, positive};
use steady_model::{PhantomModel, PhantomParams};

pub const PERIOD_S: f64 = 0.001;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    SetPoint,
    Track,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Learner {
    Git,
    DeLuca,
    None,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observer {
    None,
    Ndob,
}

/// A hand on the tool over [start_s, start_s + duration_s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    pub start_s: f64,
    pub duration_s: f64,
    pub action: HandAction,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandAction {
    /// A constant push, N.
    Push(Vector3<f64>),
    /// A hand that pulls the tool toward `target_m` like a spring-damper (a person guiding
    /// it there), then lets go.
    Guide {
        target_m: Vector3<f64>,
        stiffness_n_per_m: f64,
        damping_n_s_per_m: f64,
    },
    /// A hand that moves the tool as people move a held object: its own point follows a
    /// minimum-jerk path from `from_m` to `to_m` over the first 80 % of the window, then
    /// stays at `to_m`; the tool is pulled to that point like a spring-damper.
    Move {
        from_m: Vector3<f64>,
        to_m: Vector3<f64>,
        stiffness_n_per_m: f64,
        damping_n_s_per_m: f64,
    },
}

/// The fraction of a `Move` window its path takes.
pub const MOVE_PATH_FRACTION: f64 = 0.8;

impl Hand {
    /// Every value finite, the window and a spring's stiffness positive.
    fn validate(&self) -> Result<(), LabError> {
        non_negative("hand_start_s", self.start_s)?;
        positive("hand_duration_s", self.duration_s)?;
        match self.action {
            HandAction::Push(f) => finite_vector("push_force_n", &f)?,
            HandAction::Guide {
                target_m,
                stiffness_n_per_m,
                damping_n_s_per_m,
            } => {
                finite_vector("guide_target_m", &target_m)?;
                positive("guide_stiffness_n_per_m", stiffness_n_per_m)?;
                non_negative("guide_damping_n_s_per_m", damping_n_s_per_m)?;
            }
            HandAction::Move {
                from_m,
                to_m,
                stiffness_n_per_m,
                damping_n_s_per_m,
            } => {
                finite_vector("move_from_m", &from_m)?;
                finite_vector("move_to_m", &to_m)?;
                positive("move_stiffness_n_per_m", stiffness_n_per_m)?;
                non_negative("move_damping_n_s_per_m", damping_n_s_per_m)?;
            }
        }
        Ok(())
    }

    /// Where a `Move` hand's own point is, and how fast it goes, at `t_s`.
    pub fn move_point(&self, t_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let HandAction::Move { from_m, to_m, .. } = self.action else {
            return None;
        };
        let travel_s = MOVE_PATH_FRACTION * self.duration_s;
        let r = ((t_s - self.start_s) / travel_s).clamp(0.0, 1.0);
        // Minimum jerk: s(r) = 10 r^3 - 15 r^4 + 6 r^5 (Flash and Hogan, 1985).
        let s = r * r * r * (10.0 - 15.0 * r + 6.0 * r * r);
        let ds = 30.0 * r * r * (1.0 - r) * (1.0 - r) / travel_s;
        Some((from_m + (to_m - from_m) * s, (to_m - from_m) * ds))
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub task: Task,
    pub learner: Learner,
    pub observer: Observer,
    pub set_point_m: Vector3<f64>,
    pub square: ConcaveSquare,
    pub gains: ImpedanceGains,
    pub gamma: f64,
    /// Learning rate per update, applied every `t_it_s`.
    pub eta: f64,
    pub t_it_s: f64,
    pub compensation: GravityCompensation,
    /// The desired velocity during the start-up interpolation (12).
    pub startup_velocity: StartupVelocity,
    pub duration_s: f64,
    /// (time, total payload from then on), in time order; the plant starts with none.
    pub payload_events: Vec<(f64, f64)>,
    /// Masses and inertias of the controller's model off by this fraction.
    pub model_error: f64,
    pub friction: bool,
    pub encoder: bool,
    /// How the controller estimates joint velocity from the counts (with `encoder`).
    pub velocity: VelocityEstimation,
    pub hands: Vec<Hand>,
    /// pHRI switched on over these windows [start, end).
    pub phri_windows: Vec<(f64, f64)>,
    pub substeps: u32,
    /// The safety monitor's limits. The paper's figures assume an ideal actuator;
    /// `steady-lab run` uses the daemon's, so a run that would fault steadyd faults there.
    pub safety: SafetyLimits,
    /// The plant process dead over [start, end): no samples, no torque on the arm; after
    /// it a new plant starts its sample sequence again.
    pub outages: Vec<(f64, f64)>,
    /// Times at which a fault reset is commanded, as `steadyctl reset` would.
    pub resets_s: Vec<f64>,
}

impl Default for Scenario {
    /// The paper's set-point simulation with Table I's simulation column.
    fn default() -> Self {
        Self {
            task: Task::SetPoint,
            learner: Learner::Git,
            observer: Observer::None,
            set_point_m: Vector3::new(0.01, 0.04, 0.0),
            square: ConcaveSquare::paper(),
            gains: ImpedanceGains::table_i_simulation(),
            gamma: 1.0,
            eta: 0.001,
            t_it_s: PERIOD_S,
            compensation: GravityCompensation::ModelPlusLearned,
            startup_velocity: StartupVelocity::Scaled,
            duration_s: 15.0,
            payload_events: Vec::new(),
            model_error: 0.0,
            friction: false,
            encoder: false,
            velocity: VelocityEstimation::default(),
            hands: Vec::new(),
            phri_windows: Vec::new(),
            substeps: 2,
            safety: SafetyLimits::ideal_actuator(),
            outages: Vec::new(),
            resets_s: Vec::new(),
        }
    }
}

impl Scenario {
    /// Table I's experiment column: Km = 7.29 I, Dm = 5.40 I.
    pub fn with_experiment_preset(mut self) -> Self {
        self.gains = ImpedanceGains::table_i_experiment();
        self
    }

    /// The payload the plant carries at the end of the run.
    pub fn final_payload_kg(&self) -> f64 {
        self.payload_events.last().map_or(0.0, |e| e.1)
    }

    pub fn git_config(&self) -> Result<GitConfig, ControlError> {
        let eta = if self.learner == Learner::Git {
            self.eta
        } else {
            0.0
        };
        Ok(GitConfig::new(self.gamma, eta, self.t_it_s)?.with_compensation(self.compensation))
    }

    pub fn estimated_params(&self) -> Result<PhantomParams, LabError> {
        Ok(PhantomParams::with_error(self.model_error)?)
    }

    pub fn steps(&self) -> usize {
        (self.duration_s / PERIOD_S).round() as usize
    }

    /// Checks every value a user can set; the error names it and says why.
    pub fn validate(&self) -> Result<(), LabError> {
        positive("duration_s", self.duration_s)?;
        if self.duration_s > 3600.0 {
            return Err(out_of_range(
                "duration_s",
                self.duration_s,
                "at most one hour",
            ));
        }
        steady_control::ControllerConfig {
            git: self.git_config()?,
            gains: self.gains,
            ..steady_control::ControllerConfig::table_i_simulation(PERIOD_S)?
        }
        .validate()?;
        self.estimated_params()?;
        finite_vector("set_point_m", &self.set_point_m)?;
        check_reachable(&self.set_point_m)?;
        validate_payload_events(&self.payload_events)?;
        for hand in &self.hands {
            hand.validate()?;
        }
        if self.substeps == 0 || self.substeps > 64 {
            return Err(out_of_range(
                "substeps",
                self.substeps as f64,
                "must be 1 to 64",
            ));
        }
        if self.learner == Learner::DeLuca && self.task == Task::Track {
            return Err(LabError::Unsupported(
                "the De Luca-Panzieri baseline is a set-point method: use --scenario setpoint",
            ));
        }
        Ok(())
    }
}

/// Each attach at or after the one before, none above 2 kg.
fn validate_payload_events(events: &[(f64, f64)]) -> Result<(), LabError> {
    let mut last_t = 0.0;
    for &(t, kg) in events {
        non_negative("attach_at_s", t)?;
        non_negative("payload_kg", kg)?;
        if kg > 2.0 {
            return Err(out_of_range(
                "payload_kg",
                kg,
                "above 2 kg, far past the arm's 1.4 N continuous force",
            ));
        }
        if t < last_t {
            return Err(out_of_range(
                "attach_at_s",
                t,
                "payload events must be in time order",
            ));
        }
        last_t = t;
    }
    Ok(())
}

fn out_of_range(name: &'static str, value: f64, reason: &'static str) -> LabError {
    LabError::Control(ControlError::Invalid(InvalidValue::OutOfRange {
        name,
        value,
        reason,
    }))
}

/// The set-point must have an IK solution inside the joint limits, away from singularities.
pub fn check_reachable(x_m: &Vector3<f64>) -> Result<Vector3<f64>, LabError> {
    Ok(steady_control::workspace::check_set_point(
        &PhantomModel::default(),
        x_m,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_moving_hand_follows_a_minimum_jerk_path_and_stops_at_its_target() {
        let hand = Hand {
            start_s: 1.0,
            duration_s: 2.0,
            action: HandAction::Move {
                from_m: Vector3::new(0.01, 0.04, 0.0),
                to_m: Vector3::new(0.03, 0.04, 0.0),
                stiffness_n_per_m: 300.0,
                damping_n_s_per_m: 5.0,
            },
        };
        let (x0, v0) = hand.move_point(1.0).unwrap();
        assert_eq!((x0, v0), (Vector3::new(0.01, 0.04, 0.0), Vector3::zeros()));
        // Halfway through its 1.6 s path: halfway there at the peak speed 1.875 d / T.
        let (xm, vm) = hand.move_point(1.8).unwrap();
        assert!((xm.x - 0.02).abs() < 1e-12, "{xm}");
        assert!((vm.x - 1.875 * 0.02 / 1.6).abs() < 1e-12, "{vm}");
        for t in [2.6, 2.9, 5.0] {
            let (x, v) = hand.move_point(t).unwrap();
            assert!((x - Vector3::new(0.03, 0.04, 0.0)).norm() < 1e-15);
            assert_eq!(v, Vector3::zeros());
        }
        let push = Hand {
            action: HandAction::Push(Vector3::zeros()),
            ..hand
        };
        assert_eq!(push.move_point(1.5), None);
    }
}
