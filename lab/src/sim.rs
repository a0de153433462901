//! The closed loop in-process: the true PHANTOM (plant), the controller or the baseline
//! under test, an optional observer, payload events and hands, one sample per period.

use crate::error::LabError;
use crate::laws::{Law, Tick};
use crate::scenario::{HandAction, Observer, PERIOD_S, Scenario};
use nalgebra::Vector3;
use steady_control::ControllerConfig;
use steady_control::cycle::Mode;
use steady_control::ndob::Ndob;
use steady_model::{
    Calibration, Conversions, JointFriction, JointState, PhantomModel, PlantExtras, PlantSimulator,
};

/// The NDOB gain used beside Git (c = X^-1, kg m^2/s): a joint bandwidth of 14-50 rad/s.
pub const NDOB_GAIN: f64 = 0.05;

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

/// Runs `scenario` to its end. The plant starts at rest at q = 0 (x = 0).
pub fn run(scenario: &Scenario) -> Result<RunResult, LabError> {
    scenario.validate()?;
    let wall = std::time::Instant::now();
    let estimated = PhantomModel::new(scenario.estimated_params()?)?;
    let mut plant = plant_for(scenario)?;
    let calibration = Calibration::default();
    // The per-period conversions with the resolutions computed once.
    let conv = calibration.conversions();
    let config = ControllerConfig {
        gains: scenario.gains,
        git: scenario.git_config()?,
        startup_velocity: scenario.startup_velocity,
        velocity: scenario.velocity,
        ..ControllerConfig::table_i_simulation(PERIOD_S)?
    };
    let mut law = Law::new(scenario, &estimated, config, &calibration)?;
    let mut ndob = match scenario.observer {
        Observer::Ndob => Some(Ndob::new(NDOB_GAIN, PERIOD_S)?),
        Observer::None => None,
    };
    let reads_q = law.reads_q() || ndob.is_some();

    let steps = scenario.steps();
    let mut samples = Vec::with_capacity(steps);
    let mut next_payload = 0;
    let mut tau_applied = Vector3::zeros();
    for k in 0..steps {
        let t = k as f64 * PERIOD_S;
        while let Some(&(at, kg)) = scenario.payload_events.get(next_payload)
            && at <= t
        {
            plant.set_payload_kg(kg)?;
            next_payload += 1;
        }
        let state = *plant.state();
        let tick = read(scenario, &conv, k, &state, reads_q);
        let q = tick.q_rad;
        let step = law.step(scenario, &tick, &conv);
        // The observer sees the torque the motors held over the last period.
        let d_hat_n = ndob.as_mut().map(|obs| {
            obs.update(&estimated, &q, &step.qd_used_rad_per_s, &tau_applied);
            obs.compensating_force_n(&estimated.jacobian(&q))
        });
        tau_applied = step.tau_nm;
        let x_true = plant.end_effector_m();
        let f_ext_n = hand_force(scenario, t, &x_true, &plant);
        samples.push(Sample {
            t_s: t,
            x_d_m: step.x_d_m,
            x_m: x_true,
            u_n: step.u_n,
            tau_nm: tau_applied,
            d_hat_n,
            f_ext_n,
            qd_rad_per_s: state.qd_rad_per_s,
            qd_used_rad_per_s: step.qd_used_rad_per_s,
            mode: step.mode,
            fault_bits: step.fault_bits,
            flags: step.flags,
        });
        plant.step(PERIOD_S, &tau_applied, &f_ext_n)?;
    }
    Ok(RunResult {
        scenario: scenario.clone(),
        samples,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// The true PHANTOM at rest at q = 0, with the scenario's friction.
fn plant_for(scenario: &Scenario) -> Result<PlantSimulator, LabError> {
    Ok(PlantSimulator::new(
        PhantomModel::default(),
        PlantExtras {
            friction: scenario.friction.then(JointFriction::default),
            rotor_inertia_kg_m2: None,
        },
        JointState::at_rest(Vector3::zeros()),
        scenario.substeps,
    )?)
}

/// What period `k` gives the law: on the encoder path the counts, converted once for the
/// cycle and, where a law or the NDOB reads q itself (`reads_q`), for q too.
fn read<'a>(
    scenario: &Scenario,
    conv: &Conversions,
    k: usize,
    state: &'a JointState,
    reads_q: bool,
) -> Tick<'a> {
    let counts = scenario
        .encoder
        .then(|| conv.counts_from_angle(&state.q_rad));
    let (q_rad, qd_rad_per_s) = match counts {
        Some(counts) if reads_q => (conv.angle_from_counts(&counts), None),
        // Not read (see `reads_q`).
        Some(_) => (state.q_rad, None),
        None => (state.q_rad, Some(state.qd_rad_per_s)),
    };
    Tick {
        k,
        t_s: k as f64 * PERIOD_S,
        state,
        counts,
        q_rad,
        qd_rad_per_s,
    }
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
