//! What the plant process drives: the simulated PHANTOM or a hardware board. The process
//! loop speaks only encoder counts and DAC codes to it, in the backend's calibration,
//! which the plant publishes so that steadyd reads both the same way.

use nalgebra::Vector3;
use steady_ipc::{PlantRequest, plant_request};
use steady_model::validate::{finite_vector, non_negative, positive};
use steady_model::{Calibration, PlantSimulator};

pub trait Backend {
    fn is_simulated(&self) -> bool;
    /// What `read_counts` and `write_dac` speak: the plant publishes it (PlantInfo) and
    /// stamps every sample with its fingerprint.
    fn calibration(&self) -> &Calibration;
    /// The encoders now.
    fn read_counts(&self) -> [i64; 3];
    /// Latch DAC codes (held until the next write).
    fn write_dac(&mut self, codes: &[i32; 3]);
    /// Once per free-running tick, before `advance`: hardware reads its encoders and
    /// reloads its watchdog here; an error ends the plant with its outputs at zero.
    fn poll(&mut self) -> Result<(), String> {
        Ok(())
    }
    /// Let `dt_s` pass: a simulation integrates, hardware moves by itself.
    fn advance(&mut self, dt_s: f64) -> Result<(), String>;
    /// Apply a simulation event; hardware refuses them.
    fn event(&mut self, request: &PlantRequest) -> Result<(), String>;
    fn payload_kg(&self) -> f64;
    fn q_rad(&self) -> Vector3<f64>;
    fn x_m(&self) -> Vector3<f64>;
}

/// A hand on the simulated tool until `until_s` (plant time).
#[derive(Debug, Clone, Copy)]
enum Hand {
    Push {
        force_n: Vector3<f64>,
        until_s: f64,
    },
    Guide {
        target_m: Vector3<f64>,
        stiffness_n_per_m: f64,
        until_s: f64,
    },
}

/// The simulated PHANTOM: RK4 plant, encoder quantisation, DAC and amplifier model.
pub struct SimBackend {
    plant: PlantSimulator,
    calibration: Calibration,
    tau_nm: Vector3<f64>,
    hand: Option<Hand>,
}

/// A guiding hand's damping, N s/m: enough that it does not make the tool ring.
const GUIDE_DAMPING_N_S_PER_M: f64 = 2.0;

impl SimBackend {
    pub fn new(plant: PlantSimulator, calibration: Calibration) -> Self {
        Self {
            plant,
            calibration,
            tau_nm: Vector3::zeros(),
            hand: None,
        }
    }

    fn hand_force(&self) -> Vector3<f64> {
        let t = self.plant.time_s();
        match self.hand {
            Some(Hand::Push { force_n, until_s }) if t < until_s => force_n,
            Some(Hand::Guide {
                target_m,
                stiffness_n_per_m,
                until_s,
            }) if t < until_s => {
                let s = self.plant.state();
                let v = self.plant.model().jacobian(&s.q_rad) * s.qd_rad_per_s;
                (target_m - self.plant.end_effector_m()) * stiffness_n_per_m
                    - v * GUIDE_DAMPING_N_S_PER_M
            }
            _ => Vector3::zeros(),
        }
    }
}

impl Backend for SimBackend {
    fn is_simulated(&self) -> bool {
        true
    }

    fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    fn read_counts(&self) -> [i64; 3] {
        self.calibration
            .counts_from_angle(&self.plant.state().q_rad)
    }

    fn write_dac(&mut self, codes: &[i32; 3]) {
        self.tau_nm = self.calibration.torque_from_dac(codes);
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), String> {
        let force = self.hand_force();
        self.plant
            .step(dt_s, &self.tau_nm, &force)
            .map_err(|e| e.to_string())
    }

    fn event(&mut self, r: &PlantRequest) -> Result<(), String> {
        let v = &r.values;
        let now = self.plant.time_s();
        match r.kind {
            plant_request::STATUS => Ok(()),
            plant_request::ATTACH_PAYLOAD => {
                let kg = non_negative("payload_kg", v[0]).map_err(|e| e.to_string())?;
                if kg > 2.0 {
                    return Err(format!("payload_kg = {kg} is out of range: at most 2 kg"));
                }
                self.plant.set_payload_kg(kg).map_err(|e| e.to_string())
            }
            plant_request::DETACH_PAYLOAD => {
                self.plant.set_payload_kg(0.0).map_err(|e| e.to_string())
            }
            plant_request::PUSH => {
                let f = Vector3::new(v[0], v[1], v[2]);
                finite_vector("push_force_n", &f).map_err(|e| e.to_string())?;
                if f.norm() > 10.0 {
                    return Err(format!(
                        "push of {:.2} N is out of range: at most 10 N",
                        f.norm()
                    ));
                }
                let d = positive("push_duration_s", v[3]).map_err(|e| e.to_string())?;
                self.hand = Some(Hand::Push {
                    force_n: f,
                    until_s: now + d.min(60.0),
                });
                Ok(())
            }
            plant_request::GUIDE => {
                let target = Vector3::new(v[0], v[1], v[2]);
                finite_vector("guide_target_m", &target).map_err(|e| e.to_string())?;
                if (target - self.plant.end_effector_m()).norm() > 0.2 {
                    return Err("guide target is more than 0.2 m from the tool".into());
                }
                let d = positive("guide_duration_s", v[3]).map_err(|e| e.to_string())?;
                let k = positive("guide_stiffness_n_per_m", v[4]).map_err(|e| e.to_string())?;
                self.hand = Some(Hand::Guide {
                    target_m: target,
                    stiffness_n_per_m: k.min(500.0),
                    until_s: now + d.min(60.0),
                });
                Ok(())
            }
            other => Err(format!("plant request kind {other} is unknown")),
        }
    }

    fn payload_kg(&self) -> f64 {
        self.plant.model().payload_kg()
    }

    fn q_rad(&self) -> Vector3<f64> {
        self.plant.state().q_rad
    }

    fn x_m(&self) -> Vector3<f64> {
        self.plant.end_effector_m()
    }
}
