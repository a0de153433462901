//! What the plant process drives: the simulated PHANTOM or a hardware board. The process
//! loop speaks only encoder counts and DAC codes to it, in the backend's calibration,
//! which the plant publishes so that steadyd reads both the same way.

use crate::hw::board::BoardError;
use nalgebra::Vector3;
use steady_ipc::{PROTOCOL_VERSION, PlantRequest, plant_request};
use steady_model::validate::{InvalidValue, finite_vector, non_negative, positive};
use steady_model::{Calibration, IntegrationError, ModelError, PlantSimulator};

/// Why the plant refused a request; the text goes back as the PlantStatus reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("protocol_version {0} is not {PROTOCOL_VERSION}")]
    Protocol(u32),
    #[error("plant request kind {0} is unknown")]
    UnknownKind(u32),
    #[error("this is real hardware: simulation events (payloads, pushes) do not apply")]
    Hardware,
    /// A value that is not a number, negative or zero where it may not be.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// The simulated arm refused the payload.
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("payload_kg = {value} is out of range: at most {max} kg")]
    Payload { value: f64, max: f64 },
    #[error("push of {value:.2} N is out of range: at most {max} N")]
    Push { value: f64, max: f64 },
    #[error("guide target {distance:.3} m from the tool is out of range: at most {max} m")]
    GuideDistance { distance: f64, max: f64 },
    #[error("{name} = {value} s is out of range: a hand lasts at most {max} s")]
    HandDuration {
        name: &'static str,
        value: f64,
        max: f64,
    },
    #[error("guide_stiffness_n_per_m = {value} is out of range: at most {max} N/m")]
    GuideStiffness { value: f64, max: f64 },
}

/// Why a backend stopped the plant loop (which then ends with the outputs at zero).
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    #[error(transparent)]
    Diverged(#[from] IntegrationError),
    #[error(transparent)]
    Board(#[from] BoardError),
}

/// What a simulation request may ask: a payload, push or guide beyond these is refused
/// with the value and the limit (nothing is cut silently: a user who asked for 90 s must
/// learn it is 60 at most). The simulation's own table, not the daemon's safety limits
/// (which act on its commands); `steady-plant sim --payload` is held to the same.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimLimits {
    /// The heaviest payload ATTACH_PAYLOAD may attach, kg.
    pub max_payload_kg: f64,
    /// The strongest PUSH, N: the norm of its force.
    pub max_push_n: f64,
    /// How far from the tool a GUIDE target may be, m.
    pub max_guide_distance_m: f64,
    /// How long a PUSH or a GUIDE lasts at most, s.
    pub max_hand_s: f64,
    /// A GUIDE's stiffness at most, N/m.
    pub max_guide_stiffness_n_per_m: f64,
}

impl Default for SimLimits {
    fn default() -> Self {
        Self {
            max_payload_kg: 2.0,
            max_push_n: 10.0,
            max_guide_distance_m: 0.2,
            max_hand_s: 60.0,
            max_guide_stiffness_n_per_m: 500.0,
        }
    }
}

impl SimLimits {
    /// A payload the simulated arm may carry, at the start or attached later.
    pub fn payload_kg(&self, kg: f64) -> Result<f64, RequestError> {
        let kg = non_negative("payload_kg", kg)?;
        if kg > self.max_payload_kg {
            return Err(RequestError::Payload {
                value: kg,
                max: self.max_payload_kg,
            });
        }
        Ok(kg)
    }

    fn hand_s(&self, name: &'static str, s: f64) -> Result<f64, RequestError> {
        let s = positive(name, s)?;
        if s > self.max_hand_s {
            return Err(RequestError::HandDuration {
                name,
                value: s,
                max: self.max_hand_s,
            });
        }
        Ok(s)
    }
}

pub trait Backend {
    fn is_simulated(&self) -> bool;
    /// What `read_counts` and `write_dac` speak: the plant publishes it (PlantInfo) and
    /// stamps every sample with its fingerprint.
    fn calibration(&self) -> &Calibration;
    /// The encoders now.
    fn read_counts(&self) -> [i64; 3];
    /// Latch DAC codes (held until the next write).
    fn write_dac(&mut self, codes: &[i32; 3]);
    /// The daemon drives the arm with this command (not a fault's ramp): a simulated arm
    /// held by hand is let go.
    fn driven(&mut self) {}
    /// Once per free-running tick, before `advance`: hardware reads its encoders and
    /// reloads its watchdog here; an error ends the plant with its outputs at zero.
    fn poll(&mut self) -> Result<(), BackendError> {
        Ok(())
    }
    /// Let `dt_s` pass: a simulation integrates, hardware moves by itself.
    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError>;
    /// Apply a simulation event; hardware refuses them.
    fn event(&mut self, request: &PlantRequest) -> Result<(), RequestError>;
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
    limits: SimLimits,
    tau_nm: Vector3<f64>,
    hand: Option<Hand>,
    /// Held still by a person, as the real arm is while its plant is replaced: a sim arm
    /// at zero torque has no stops and falls anywhere, so a plant that replaces a crashed
    /// one under `steadyctl up` starts held and is let go once steadyd drives it again
    /// (after the reset), not by a fault's ramp.
    held: bool,
}

/// A guiding hand's damping, N s/m: enough that it does not make the tool ring.
const GUIDE_DAMPING_N_S_PER_M: f64 = 2.0;

impl SimBackend {
    pub fn new(plant: PlantSimulator, calibration: Calibration) -> Self {
        Self {
            plant,
            calibration,
            limits: SimLimits::default(),
            tau_nm: Vector3::zeros(),
            hand: None,
            held: false,
        }
    }

    /// The arm starts held where it is, until steadyd drives it.
    pub fn held_until_driven(mut self) -> Self {
        self.held = true;
        self
    }

    /// True while a person's hand holds the arm.
    pub fn is_held(&self) -> bool {
        self.held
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

    fn driven(&mut self) {
        self.held = false;
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), BackendError> {
        let force = self.hand_force();
        // The supporting hand carries the arm's weight and keeps it still: the simulator's
        // own gravity torque, from rest, so the arm does not move.
        let tau_nm = if self.is_held() {
            self.plant.model().gravity(&self.plant.state().q_rad)
        } else {
            self.tau_nm
        };
        Ok(self.plant.step(dt_s, &tau_nm, &force)?)
    }

    fn event(&mut self, r: &PlantRequest) -> Result<(), RequestError> {
        let v = &r.values;
        let now = self.plant.time_s();
        let limits = self.limits;
        match r.kind {
            plant_request::STATUS => Ok(()),
            plant_request::ATTACH_PAYLOAD => {
                let kg = limits.payload_kg(v[0])?;
                Ok(self.plant.set_payload_kg(kg)?)
            }
            plant_request::DETACH_PAYLOAD => Ok(self.plant.set_payload_kg(0.0)?),
            plant_request::PUSH => {
                let f = Vector3::new(v[0], v[1], v[2]);
                finite_vector("push_force_n", &f)?;
                if f.norm() > limits.max_push_n {
                    return Err(RequestError::Push {
                        value: f.norm(),
                        max: limits.max_push_n,
                    });
                }
                let d = limits.hand_s("push_duration_s", v[3])?;
                self.hand = Some(Hand::Push {
                    force_n: f,
                    until_s: now + d,
                });
                Ok(())
            }
            plant_request::GUIDE => {
                let target = Vector3::new(v[0], v[1], v[2]);
                finite_vector("guide_target_m", &target)?;
                let distance = (target - self.plant.end_effector_m()).norm();
                if distance > limits.max_guide_distance_m {
                    return Err(RequestError::GuideDistance {
                        distance,
                        max: limits.max_guide_distance_m,
                    });
                }
                let d = limits.hand_s("guide_duration_s", v[3])?;
                let k = positive("guide_stiffness_n_per_m", v[4])?;
                if k > limits.max_guide_stiffness_n_per_m {
                    return Err(RequestError::GuideStiffness {
                        value: k,
                        max: limits.max_guide_stiffness_n_per_m,
                    });
                }
                self.hand = Some(Hand::Guide {
                    target_m: target,
                    stiffness_n_per_m: k,
                    until_s: now + d,
                });
                Ok(())
            }
            other => Err(RequestError::UnknownKind(other)),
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

#[cfg(test)]
mod tests {
    use super::*;
    use steady_model::{JointState, PhantomModel, PlantExtras};

    fn sim() -> SimBackend {
        let plant = PlantSimulator::new(
            PhantomModel::default(),
            PlantExtras::default(),
            JointState::at_rest(Vector3::zeros()),
            2,
        )
        .unwrap();
        SimBackend::new(plant, Calibration::default())
    }

    /// A plant started to replace a crashed one: held still while the daemon is faulted
    /// (its fault ramp, then zero), let go when the daemon drives it after the reset.
    #[test]
    fn a_held_arm_stays_put_until_driven_then_falls_free() {
        let mut b = sim().held_until_driven();
        let x0 = b.x_m();
        // The old loop's fault ramp, then zero: not driving, held.
        b.write_dac(&[300, -200, 100]);
        for _ in 0..500 {
            b.advance(1e-3).unwrap();
        }
        b.write_dac(&[0; 3]);
        for _ in 0..1500 {
            b.advance(1e-3).unwrap();
        }
        assert!(b.is_held());
        let moved_mm = (b.x_m() - x0).norm() * 1e3;
        assert!(moved_mm < 1e-6, "held arm moved {moved_mm} mm in 2 s");
        // Driven (the reset's first command): let go; at a small torque it falls.
        b.write_dac(&[0, 1, 0]);
        b.driven();
        assert!(!b.is_held());
        for _ in 0..200 {
            b.advance(1e-3).unwrap();
        }
        let fell_mm = (b.x_m() - x0).norm() * 1e3;
        assert!(
            fell_mm > 10.0,
            "released arm moved only {fell_mm} mm in 0.2 s"
        );
        // Without the support the same zero command lets it fall at once.
        let mut free = sim();
        free.write_dac(&[0; 3]);
        for _ in 0..200 {
            free.advance(1e-3).unwrap();
        }
        assert!((free.x_m() - x0).norm() * 1e3 > 10.0);
    }

    fn refusal(b: &mut SimBackend, kind: u32, values: [f64; 6]) -> String {
        b.event(&PlantRequest::new(kind, values))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn requests_beyond_the_limits_are_refused_with_the_value_and_the_limit() {
        let mut b = sim();
        let limits = SimLimits::default();
        let tool = b.x_m();
        assert_eq!(
            refusal(
                &mut b,
                plant_request::ATTACH_PAYLOAD,
                [2.5, 0.0, 0.0, 0.0, 0.0, 0.0]
            ),
            "payload_kg = 2.5 is out of range: at most 2 kg"
        );
        assert_eq!(
            refusal(
                &mut b,
                plant_request::PUSH,
                [0.0, -11.0, 0.0, 1.0, 0.0, 0.0]
            ),
            "push of 11.00 N is out of range: at most 10 N"
        );
        let far = [tool.x + 0.3, tool.y, tool.z, 1.0, 40.0, 0.0];
        assert_eq!(
            refusal(&mut b, plant_request::GUIDE, far),
            "guide target 0.300 m from the tool is out of range: at most 0.2 m"
        );
        assert!(
            refusal(
                &mut b,
                plant_request::PUSH,
                [f64::NAN, 0.0, 0.0, 1.0, 0.0, 0.0]
            )
            .contains("push_force_n = NaN")
        );
        assert_eq!(
            refusal(&mut b, 99, [0.0; 6]),
            "plant request kind 99 is unknown"
        );
        assert!(b.hand.is_none(), "nothing refused took effect");
        assert_eq!(b.payload_kg(), 0.0);

        // A longer hand and a stiffer guide are refused, not cut.
        assert_eq!(
            refusal(
                &mut b,
                plant_request::PUSH,
                [limits.max_push_n, 0.0, 0.0, 1e6, 0.0, 0.0]
            ),
            "push_duration_s = 1000000 s is out of range: a hand lasts at most 60 s"
        );
        let near = [tool.x, tool.y + 0.1, tool.z];
        assert_eq!(
            refusal(
                &mut b,
                plant_request::GUIDE,
                [near[0], near[1], near[2], 61.0, 40.0, 0.0]
            ),
            "guide_duration_s = 61 s is out of range: a hand lasts at most 60 s"
        );
        assert_eq!(
            refusal(
                &mut b,
                plant_request::GUIDE,
                [near[0], near[1], near[2], 1.0, 1e6, 0.0]
            ),
            "guide_stiffness_n_per_m = 1000000 is out of range: at most 500 N/m"
        );
        assert!(b.hand.is_none(), "nothing refused took effect");

        // At the limits: accepted as asked.
        b.event(&PlantRequest::new(
            plant_request::ATTACH_PAYLOAD,
            [limits.max_payload_kg, 0.0, 0.0, 0.0, 0.0, 0.0],
        ))
        .unwrap();
        assert_eq!(b.payload_kg(), limits.max_payload_kg);
        b.event(&PlantRequest::new(
            plant_request::PUSH,
            [limits.max_push_n, 0.0, 0.0, limits.max_hand_s, 0.0, 0.0],
        ))
        .unwrap();
        assert!(matches!(b.hand, Some(Hand::Push { until_s, .. }) if until_s == limits.max_hand_s));
        b.event(&PlantRequest::new(
            plant_request::GUIDE,
            [
                near[0],
                near[1],
                near[2],
                limits.max_hand_s,
                limits.max_guide_stiffness_n_per_m,
                0.0,
            ],
        ))
        .unwrap();
        assert!(matches!(
            b.hand,
            Some(Hand::Guide { stiffness_n_per_m, until_s, .. })
                if stiffness_n_per_m == limits.max_guide_stiffness_n_per_m
                    && until_s == limits.max_hand_s
        ));
    }
}
