// A closed loop in-process: the true PHANTOM (plant) driven by the controller.
#![allow(dead_code)]

pub mod cycle_rig;

use nalgebra::Vector3;
use steady_control::{
    ControlOutput, ControllerConfig, GitImpedanceController, Measurement, Reference,
    StandardReference,
};
use steady_model::{Calibration, JointState, PhantomModel, PlantExtras, PlantSimulator};

pub const PERIOD_S: f64 = 0.001;
pub const G: f64 = 9.81;

pub fn paper_set_point() -> Vector3<f64> {
    Vector3::new(0.01, 0.04, 0.0)
}

pub struct ClosedLoop<R: Reference = StandardReference> {
    pub plant: PlantSimulator,
    pub controller: GitImpedanceController<R>,
    /// Measure through encoder counts and estimate velocity (the hardware path).
    pub encoder: Option<Calibration>,
    pub tau_nm: Vector3<f64>,
}

impl<R: Reference> ClosedLoop<R> {
    /// Plant at rest at q = 0 carrying `payload_kg`; controller with the exact model.
    pub fn new(config: ControllerConfig, payload_kg: f64, reference: R) -> Self {
        let plant_model = PhantomModel::default().with_payload(payload_kg).unwrap();
        let plant = PlantSimulator::new(
            plant_model,
            PlantExtras::default(),
            JointState::at_rest(Vector3::zeros()),
            4,
        )
        .unwrap();
        let controller =
            GitImpedanceController::new(config, PhantomModel::default(), reference).unwrap();
        Self {
            plant,
            controller,
            encoder: None,
            tau_nm: Vector3::zeros(),
        }
    }

    /// One period: measure, control, apply the torque with `force_ext_n` at the tip.
    pub fn step(&mut self, force_ext_n: &Vector3<f64>) -> ControlOutput {
        let state = *self.plant.state();
        let measurement = match &self.encoder {
            Some(cal) => {
                Measurement::angles(cal.angle_from_counts(&cal.counts_from_angle(&state.q_rad)))
            }
            None => Measurement {
                qd_rad_per_s: Some(state.qd_rad_per_s),
                ..Measurement::angles(state.q_rad)
            },
        };
        let out = self.controller.step(&measurement);
        self.tau_nm = match &self.encoder {
            Some(cal) => cal.torque_from_dac(&cal.dac_from_torque(&out.tau_nm).codes),
            None => out.tau_nm,
        };
        self.plant
            .step(PERIOD_S, &self.tau_nm, force_ext_n)
            .unwrap();
        out
    }

    /// Runs `seconds` with no external force, returning every step's output.
    pub fn run(&mut self, seconds: f64) -> Vec<ControlOutput> {
        let n = (seconds / PERIOD_S).round() as usize;
        (0..n).map(|_| self.step(&Vector3::zeros())).collect()
    }

    /// The true end-effector position.
    pub fn x_m(&self) -> Vector3<f64> {
        self.plant.end_effector_m()
    }
}

/// Mean of x - x_d over the last `seconds` of `trace`.
pub fn mean_offset(trace: &[ControlOutput], seconds: f64) -> Vector3<f64> {
    let n = (seconds / PERIOD_S) as usize;
    let tail = &trace[trace.len() - n..];
    tail.iter().map(|o| -o.error_m).sum::<Vector3<f64>>() / n as f64
}

pub fn set_point_config(eta: f64) -> ControllerConfig {
    let mut config = ControllerConfig::table_i_simulation(PERIOD_S).unwrap();
    config.git = steady_control::GitConfig::new(1.0, eta, PERIOD_S).unwrap();
    config
}

pub fn set_point() -> StandardReference {
    StandardReference::SetPoint(steady_control::SetPoint(paper_set_point()))
}
