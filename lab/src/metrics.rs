//! The numbers a run is judged by (names and JSON keys are a public interface).

use crate::scenario::{PERIOD_S, Task};
use crate::sim::{RunResult, Sample};
use nalgebra::Vector3;
use serde::Serialize;
use steady_control::cycle::{Mode, status_flags};
use steady_control::thermal::MotorHeat;

/// Error below which a set-point counts as reached.
pub const SETTLE_BAND_M: f64 = 0.5e-3;
/// The start-up interpolation's 2 s, and 3 s for what follows it.
pub const START_WINDOW_S: f64 = 5.0;
/// The still hold whose torque noise is measured: the run's last 4 s.
pub const HOLD_WINDOW_S: f64 = 4.0;

/// Per joint, the standard deviation of the torque over `samples`.
pub fn torque_sd_nm(samples: &[Sample]) -> [f64; 3] {
    let n = samples.len().max(1) as f64;
    let mean = samples.iter().map(|x| x.tau_nm).sum::<Vector3<f64>>() / n;
    let var = samples
        .iter()
        .map(|x| (x.tau_nm - mean).map(|d| d * d))
        .sum::<Vector3<f64>>()
        / n;
    var.map(f64::sqrt).into()
}

/// Per joint, the RMS of the velocity the law used less the true one.
pub fn velocity_error_rms_rad_per_s(samples: &[Sample]) -> [f64; 3] {
    let n = samples.len().max(1) as f64;
    let sum = samples
        .iter()
        .map(|x| (x.qd_used_rad_per_s - x.qd_rad_per_s).map(|d| d * d))
        .sum::<Vector3<f64>>();
    (sum / n).map(f64::sqrt).into()
}

/// The largest excursion past the set-point, along the way from where the tool started
/// to it: a sag under a tool's weight or a lag behind the ramp is not overshoot, a run
/// past the target is.
pub fn startup_overshoot_m(run: &RunResult) -> Option<f64> {
    let s = &run.samples;
    let late_payload = run
        .scenario
        .payload_events
        .iter()
        .any(|&(t, _)| t > 0.0 && t < START_WINDOW_S);
    if run.scenario.task != Task::SetPoint || late_payload {
        return None;
    }
    let start = s.first()?.x_m;
    let target = run.scenario.set_point_m;
    let way = target - start;
    if way.norm() < 1e-6 {
        return None;
    }
    let along = way / way.norm();
    Some(
        s.iter()
            .take_while(|x| x.t_s <= START_WINDOW_S)
            .map(|x| along.dot(&(x.x_m - target)))
            .fold(0.0, f64::max),
    )
}

#[derive(Debug, Clone, Serialize)]
pub struct Metrics {
    /// |x_d - x| at the end.
    pub final_error_m: f64,
    /// Mean of x - x_d over the last second.
    pub steady_offset_m: [f64; 3],
    /// Final u.
    pub learned_force_n: [f64; 3],
    /// u_y / g.
    pub payload_estimate_kg: f64,
    pub payload_attached_kg: f64,
    /// RMS of |x_d - x| over the last full trajectory period (track) or the last second.
    pub rmse_m: f64,
    /// The joint torques' standard deviation over the last `HOLD_WINDOW_S` of a set-point
    /// run, N m: what the motors and a hand feel as buzz on a still hold. None
    /// for tracking or a run shorter than twice the window.
    pub hold_torque_sd_nm: Option<[f64; 3]>,
    /// Per joint, the RMS of the estimated velocity less the plant's true one over the
    /// whole run, rad/s; None where the law was given the true velocity.
    pub velocity_error_rms_rad_per_s: Option<[f64; 3]>,
    /// First time after which |x_d - x| stays below 0.5 mm; None if it never does.
    pub settle_time_s: Option<f64>,
    pub max_error_m: f64,
    /// Peak u_y over the attached weight m g, minus 1; None without a payload.
    pub learning_overshoot: Option<f64>,
    /// How far the tool went past the set-point along its way there over the first
    /// `START_WINDOW_S` (the start-up interpolation and its settling), m; None for a
    /// tracking run, or where a payload is attached inside that window after t = 0.
    pub startup_overshoot_m: Option<f64>,
    /// When the control cycle first latched a fault, and its bits (`fault_bits`); None:
    /// it never did.
    pub fault_at_s: Option<f64>,
    pub fault_bits: u32,
    /// When a motor's winding first passed 80 % of its allowed rise (the warning).
    pub motor_warm_at_s: Option<f64>,
    /// The hottest winding at the end, degC.
    pub hottest_winding_c: f64,
    /// How long the last torque (the tool at the pose where the run ended) can be held
    /// from cold motors before a winding reaches its maximum; None: for ever.
    pub hold_from_cold_s: Option<f64>,
    pub steps: usize,
    pub wall_s: f64,
    pub realtime_factor: f64,
}

/// The last `seconds` of `samples`.
pub fn tail(samples: &[Sample], seconds: f64) -> &[Sample] {
    &samples[samples
        .len()
        .saturating_sub((seconds / PERIOD_S).round() as usize)..]
}

/// First time after which |x_d - x| stays below `SETTLE_BAND_M`; None if it never does.
fn settle_time_s(s: &[Sample]) -> Option<f64> {
    match s.iter().rposition(|x| x.error_m() >= SETTLE_BAND_M) {
        None => Some(0.0),
        Some(i) if i + 1 < s.len() => Some(s[i + 1].t_s),
        Some(_) => None,
    }
}

/// The RMS of |x_d - x| over the last period (track) or the last second.
fn rmse_m(run: &RunResult) -> f64 {
    let window = match run.scenario.task {
        Task::Track => tail(&run.samples, run.scenario.square.period_s()),
        Task::SetPoint => tail(&run.samples, 1.0),
    };
    (window
        .iter()
        .map(|x| (x.x_d_m - x.x_m).norm_squared())
        .sum::<f64>()
        / window.len().max(1) as f64)
        .sqrt()
}

/// The motors' heat as the daemon's model has it: cold, and after the run's torques.
fn motor_heat(run: &RunResult) -> (Option<MotorHeat>, Option<MotorHeat>) {
    let safety = &run.scenario.safety;
    let cold = MotorHeat::cold(safety.thermal, safety.torque.continuous_nm).ok();
    let mut heat = cold;
    if let Some(h) = heat.as_mut() {
        for x in &run.samples {
            h.step(&x.tau_nm, PERIOD_S);
        }
    }
    (cold, heat)
}

pub fn metrics(run: &RunResult) -> Metrics {
    let s = &run.samples;
    let g = steady_model::PhantomModel::default().gravity_mps2();
    let n = s.len();
    let last = s.last().copied();
    let last_second = tail(s, 1.0);
    let offset = last_second
        .iter()
        .map(|x| x.x_m - x.x_d_m)
        .sum::<Vector3<f64>>()
        / last_second.len().max(1) as f64;
    let u = last.map_or(Vector3::zeros(), |x| x.u_n);
    let attached = run.scenario.final_payload_kg();
    let learning_overshoot = (attached > 0.0).then(|| {
        let peak = s.iter().map(|x| x.u_n.y).fold(f64::MIN, f64::max);
        peak / (attached * g) - 1.0
    });
    let simulated_s = n as f64 * PERIOD_S;
    let fault = s.iter().find(|x| x.mode == Mode::Fault);
    let (cold, heat) = motor_heat(run);
    let holds = run.scenario.task == Task::SetPoint && simulated_s >= 2.0 * HOLD_WINDOW_S;
    Metrics {
        final_error_m: last.map_or(f64::NAN, |x| x.error_m()),
        steady_offset_m: offset.into(),
        learned_force_n: u.into(),
        payload_estimate_kg: u.y / g,
        payload_attached_kg: attached,
        rmse_m: rmse_m(run),
        hold_torque_sd_nm: holds.then(|| torque_sd_nm(tail(s, HOLD_WINDOW_S))),
        velocity_error_rms_rad_per_s: run
            .scenario
            .encoder
            .then(|| velocity_error_rms_rad_per_s(s)),
        settle_time_s: settle_time_s(s),
        max_error_m: s.iter().map(|x| x.error_m()).fold(0.0, f64::max),
        learning_overshoot,
        startup_overshoot_m: startup_overshoot_m(run),
        fault_at_s: fault.map(|x| x.t_s),
        fault_bits: fault.map_or(0, |x| x.fault_bits),
        motor_warm_at_s: s
            .iter()
            .find(|x| x.flags & status_flags::MOTOR_WARM != 0)
            .map(|x| x.t_s),
        hottest_winding_c: heat.map_or(f64::NAN, |h| h.winding_c().max()),
        hold_from_cold_s: cold
            .zip(last)
            .and_then(|(h, x)| h.time_to_limit_s(&x.tau_nm)),
        steps: n,
        wall_s: run.wall_s,
        realtime_factor: simulated_s / run.wall_s.max(1e-9),
    }
}
