//! The closed loop in-process: the true PHANTOM (plant), the controller or the baseline
//! under test, an optional observer, payload events and hands, one sample per period.

use crate::error::LabError;
use crate::scenario::{HandAction, Learner, Observer, PERIOD_S, Scenario, Task};
use nalgebra::Vector3;
use steady_control::cycle::{
    Actuation, Command, ControlCycle, CycleConfig, CycleInput, Mode, PlantFlags, PlantSample,
    Reading,
};
use steady_control::deluca::{DeLucaConfig, DeLucaPanzieri};
use steady_control::ndob::Ndob;
use steady_control::{ControllerConfig, SetPoint, StandardReference, VelocityFilter};
use steady_model::{
    Calibration, JointFriction, JointState, PhantomModel, PlantExtras, PlantSimulator,
};

/// The NDOB gain used beside Git (c = X^-1, kg m^2/s): a joint bandwidth of 14-50 rad/s.
pub const NDOB_GAIN: f64 = 0.05;

const PERIOD_NS: i64 = (PERIOD_S * 1e9) as i64;

/// One control period as it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub t_s: f64,
    pub x_d_m: Vector3<f64>,
    /// The true end-effector position (the plant's), not the quantised measurement.
    pub x_m: Vector3<f64>,
    /// Learned force u (N); for De Luca-Panzieri its joint torque mapped by J^-T.
    pub u_n: Vector3<f64>,
    pub tau_nm: Vector3<f64>,
    /// The NDOB's estimate as the Cartesian force that cancels it, where an NDOB runs.
    pub d_hat_n: Option<Vector3<f64>>,
    pub f_ext_n: Vector3<f64>,
    /// The plant's true joint velocity, and the one the law used (estimated from the
    /// counts on the encoder path).
    pub qd_rad_per_s: Vector3<f64>,
    pub qd_used_rad_per_s: Vector3<f64>,
    /// The control cycle's mode and fault bits (`steady_control::cycle`); a baseline
    /// law without the cycle reports Holding.
    pub mode: Mode,
    pub fault_bits: u32,
    /// The cycle's status flags (`status_flags`: the motor-warm warning among them).
    pub flags: u32,
}

impl Sample {
    pub fn error_m(&self) -> f64 {
        (self.x_d_m - self.x_m).norm()
    }
}

#[derive(Debug, Clone)]
pub struct RunResult {
    pub scenario: Scenario,
    pub samples: Vec<Sample>,
    pub wall_s: f64,
}

enum Law {
    /// The daemon's own control cycle: modes, faults, ramp and safety monitor included.
    Git(Box<ControlCycle>),
    DeLuca(Box<DeLucaState>),
}

struct DeLucaState {
    baseline: DeLucaPanzieri,
    q_target: Vector3<f64>,
    q_start: Option<Vector3<f64>>,
    velocity: VelocityFilter,
}

/// Runs `scenario` to its end. The plant starts at rest at q = 0 (x = 0).
pub fn run(scenario: &Scenario) -> Result<RunResult, LabError> {
    scenario.validate()?;
    let wall = std::time::Instant::now();
    let estimated = PhantomModel::new(scenario.estimated_params()?)?;
    let extras = PlantExtras {
        friction: scenario.friction.then(JointFriction::default),
        rotor_inertia_kg_m2: None,
    };
    let mut plant = PlantSimulator::new(
        PhantomModel::default(),
        extras,
        JointState::at_rest(Vector3::zeros()),
        scenario.substeps,
    )?;
    let cal = Calibration::default();
    let calibration_id = cal.fingerprint();
    // The per-period conversions with the resolutions computed once.
    let conv = cal.conversions();
    let config = ControllerConfig {
        gains: scenario.gains,
        git: scenario.git_config()?,
        startup_velocity: scenario.startup_velocity,
        velocity: scenario.velocity,
        ..ControllerConfig::table_i_simulation(PERIOD_S)?
    };
    let mut law = match scenario.learner {
        Learner::DeLuca => {
            let q_target = estimated.inverse_kinematics(&scenario.set_point_m)?;
            let dl = DeLucaConfig {
                compensation: scenario.compensation,
                ..DeLucaConfig::matching(
                    &estimated,
                    &q_target,
                    &scenario.gains,
                    scenario.gamma,
                    scenario.eta,
                    scenario.t_it_s,
                )
            };
            Law::DeLuca(Box::new(DeLucaState {
                baseline: DeLucaPanzieri::new(dl, PERIOD_S)?,
                q_target,
                q_start: None,
                velocity: VelocityFilter::new(
                    steady_control::DEFAULT_VELOCITY_CUTOFF_HZ,
                    PERIOD_S,
                )?,
            }))
        }
        _ => {
            let reference = match scenario.task {
                Task::SetPoint => StandardReference::SetPoint(SetPoint(scenario.set_point_m)),
                Task::Track => StandardReference::ConcaveSquare(scenario.square),
            };
            Law::Git(Box::new(ControlCycle::new(CycleConfig {
                model: estimated,
                reference,
                calibration: cal,
                calibration_id: cal.fingerprint(),
                safety: scenario.safety,
                // steadyd's cycle, on the lab's lockstep plant.
                ..CycleConfig::steadyd(config, true)
            })?))
        }
    };
    let mut ndob = match scenario.observer {
        Observer::Ndob => Some(Ndob::new(NDOB_GAIN, PERIOD_S)?),
        Observer::None => None,
    };

    let steps = scenario.steps();
    let mut samples = Vec::with_capacity(steps);
    let mut next_payload = 0;
    // A refused pHRI request (the hold not settled yet) is asked again 100 ms later, as a
    // person presses again; the time of the next ask.
    let mut phri_ask_s = f64::NEG_INFINITY;
    let mut tau_applied = Vector3::zeros();
    let mut pending = std::collections::VecDeque::new();
    let mut seq = 0u64;
    let (mut mode, mut fault_bits, mut flags) = (Mode::Holding, 0u32, 0u32);
    // Only the De Luca-Panzieri baseline and the NDOB read the measured q here; the cycle
    // turns the counts into angles itself.
    let reads_q = matches!(law, Law::DeLuca(_)) || ndob.is_some();
    for k in 0..steps {
        let t = k as f64 * PERIOD_S;
        while let Some(&(at, kg)) = scenario.payload_events.get(next_payload)
            && at <= t
        {
            plant.set_payload_kg(kg)?;
            next_payload += 1;
        }
        let state = *plant.state();
        // What the encoders read this period, converted once for the cycle and for q.
        let counts = scenario
            .encoder
            .then(|| conv.counts_from_angle(&state.q_rad));
        let (q, qd) = match counts {
            Some(counts) if reads_q => (conv.angle_from_counts(&counts), None),
            // Not read (see `reads_q`).
            Some(_) => (state.q_rad, None),
            None => (state.q_rad, Some(state.qd_rad_per_s)),
        };

        let (tau_cmd, x_d, u_n, qd_used) = match &mut law {
            Law::Git(cycle) => {
                let want_phri = scenario.phri_windows.iter().any(|&(a, b)| a <= t && t < b);
                let phri_on = cycle.controller().phri_enabled();
                if want_phri && !phri_on && t >= phri_ask_s {
                    pending.push_back(Command::PhriOn);
                    phri_ask_s = t + 0.1;
                } else if !want_phri && phri_on && pending.is_empty() {
                    pending.push_back(Command::PhriOff);
                }
                if scenario
                    .resets_s
                    .iter()
                    .any(|&r| (r - t).abs() < PERIOD_S / 2.0)
                {
                    pending.push_back(Command::ResetFault);
                }
                let plant_alive = !scenario.outages.iter().any(|&(a, b)| a <= t && t < b);
                if plant_alive {
                    seq += 1;
                } else {
                    // The next plant counts from the start again.
                    seq = 0;
                }
                let reading = match counts {
                    Some(counts) => Reading::Counts(counts),
                    None => Reading::Angles {
                        q_rad: state.q_rad,
                        qd_rad_per_s: Some(state.qd_rad_per_s),
                    },
                };
                let out = cycle.step(&CycleInput {
                    now_ns: k as i64 * PERIOD_NS,
                    sample: plant_alive.then_some(PlantSample {
                        seq,
                        plant_time_ns: k as u64 * PERIOD_NS as u64,
                        reading,
                        flags: PlantFlags {
                            lockstep: true,
                            simulated: true,
                            ..PlantFlags::default()
                        },
                        calibration_id,
                        applied_command_seq: 0,
                        command_latency_ns: 0,
                    }),
                    command: pending.pop_front(),
                    stop: false,
                });
                mode = out.mode;
                fault_bits = out.record.fault_bits;
                flags = out.record.flags;
                let a = out.actuation.unwrap_or(Actuation {
                    answers_seq: 0,
                    dac_codes: [0; 3],
                    tau_nm: Vector3::zeros(),
                    last: false,
                    driving: false,
                });
                let step = cycle.last_output().copied();
                (
                    if !plant_alive {
                        // A dead plant's amplifiers output nothing.
                        Vector3::zeros()
                    } else if scenario.encoder {
                        conv.torque_from_dac(&a.dac_codes)
                    } else {
                        a.tau_nm
                    },
                    out.record.x_d_m,
                    out.record.learned_force_n,
                    step.map_or_else(Vector3::zeros, |o| o.qd_rad_per_s),
                )
            }
            Law::DeLuca(dl) => {
                let DeLucaState {
                    baseline,
                    q_target,
                    q_start,
                    velocity,
                } = dl.as_mut();
                let qd = qd.unwrap_or_else(|| velocity.update(&q, 1));
                let q0 = *q_start.get_or_insert(q);
                // The start-up interpolation (12), in joint space for this joint-space law.
                let ratio = (t / config.startup_s).min(1.0);
                let q_d = q0 + (*q_target - q0) * ratio;
                let tau = baseline.step(&estimated, &q, &qd, &q_d);
                let jt_inv = estimated
                    .jacobian(&q)
                    .transpose()
                    .try_inverse()
                    .unwrap_or_default();
                (
                    tau,
                    estimated.forward_kinematics(&q_d),
                    jt_inv * baseline.learned_torque_nm(),
                    qd,
                )
            }
        };
        let d_hat_n = ndob.as_mut().map(|obs| {
            obs.update(&estimated, &q, &qd_used, &tau_applied);
            obs.compensating_force_n(&estimated.jacobian(&q))
        });
        tau_applied = match law {
            Law::Git(_) => tau_cmd,
            Law::DeLuca(_) if scenario.encoder => {
                conv.torque_from_dac(&conv.dac_from_torque(&tau_cmd).codes)
            }
            Law::DeLuca(_) => tau_cmd,
        };
        let x_true = plant.end_effector_m();
        let f_ext_n = hand_force(scenario, t, &x_true, &plant);
        samples.push(Sample {
            t_s: t,
            x_d_m: x_d,
            x_m: x_true,
            u_n,
            tau_nm: tau_applied,
            d_hat_n,
            f_ext_n,
            qd_rad_per_s: state.qd_rad_per_s,
            qd_used_rad_per_s: qd_used,
            mode,
            fault_bits,
            flags,
        });
        plant.step(PERIOD_S, &tau_applied, &f_ext_n)?;
    }
    Ok(RunResult {
        scenario: scenario.clone(),
        samples,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

fn hand_force(
    scenario: &Scenario,
    t: f64,
    x_m: &Vector3<f64>,
    plant: &PlantSimulator,
) -> Vector3<f64> {
    let mut force = Vector3::zeros();
    for hand in &scenario.hands {
        if t < hand.start_s || t >= hand.start_s + hand.duration_s {
            continue;
        }
        force += match hand.action {
            HandAction::Push(f) => f,
            HandAction::Guide {
                target_m,
                stiffness_n_per_m,
                damping_n_s_per_m,
            } => {
                let v = plant.end_effector_velocity_m_per_s();
                (target_m - x_m) * stiffness_n_per_m - v * damping_n_s_per_m
            }
            HandAction::Move {
                stiffness_n_per_m,
                damping_n_s_per_m,
                ..
            } => {
                let (point, point_v) = hand.move_point(t).unwrap_or((*x_m, Vector3::zeros()));
                let v = plant.end_effector_velocity_m_per_s();
                (point - x_m) * stiffness_n_per_m + (point_v - v) * damping_n_s_per_m
            }
        };
    }
    force
}
