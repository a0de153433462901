//! The control laws a run closes the loop with, behind one step: the daemon's own control
//! cycle (Git, with its modes, faults, ramp and safety monitor), or the De Luca-Panzieri
//! joint-space baseline.

use crate::error::LabError;
use crate::scenario::{Learner, PERIOD_S, Scenario, Task};
use nalgebra::Vector3;
use std::collections::VecDeque;
use steady_control::cycle::{
    Actuation, Command, ControlCycle, CycleConfig, CycleInput, Mode, PlantFlags, PlantSample,
    Reading,
};
use steady_control::deluca::{DeLucaConfig, DeLucaPanzieri};
use steady_control::{ControllerConfig, SetPoint, StandardReference, VelocityFilter};
use steady_model::{Calibration, Conversions, JointState, PhantomModel};

const PERIOD_NS: i64 = (PERIOD_S * 1e9) as i64;

/// What one period gives a law: the plant's state, what the encoders read of it (on the
/// encoder path), and the angles a law that reads q itself uses.
pub struct Tick<'a> {
    pub k: usize,
    pub t_s: f64,
    pub state: &'a JointState,
    pub counts: Option<[i64; 3]>,
    pub q_rad: Vector3<f64>,
    /// None: estimated from `q_rad` by the law.
    pub qd_rad_per_s: Option<Vector3<f64>>,
}

/// What one period of a law gives the run.
pub struct LawStep {
    /// The torque the amplifiers hold over the period (through the DAC on the encoder path).
    pub tau_nm: Vector3<f64>,
    pub x_d_m: Vector3<f64>,
    /// The learned force u, N; for De Luca-Panzieri its joint torque mapped by J^-T.
    pub u_n: Vector3<f64>,
    pub qd_used_rad_per_s: Vector3<f64>,
    /// The control cycle's mode, fault bits and status flags; a baseline without the cycle
    /// reports Holding and none.
    pub mode: Mode,
    pub fault_bits: u32,
    pub flags: u32,
}

pub enum Law {
    Git(Box<GitLaw>),
    DeLuca(Box<DeLucaLaw>),
}

impl Law {
    /// The law the scenario names, on the controller's model `estimated`.
    pub fn new(
        scenario: &Scenario,
        estimated: &PhantomModel,
        config: ControllerConfig,
        calibration: &Calibration,
    ) -> Result<Self, LabError> {
        Ok(match scenario.learner {
            Learner::DeLuca => Self::DeLuca(Box::new(DeLucaLaw::new(scenario, estimated, config)?)),
            _ => Self::Git(Box::new(GitLaw::new(
                scenario,
                estimated,
                config,
                calibration,
            )?)),
        })
    }

    /// Whether the law reads the measured angles itself (the cycle turns counts into angles
    /// on its own).
    pub fn reads_q(&self) -> bool {
        matches!(self, Self::DeLuca(_))
    }

    pub fn step(&mut self, scenario: &Scenario, tick: &Tick, conv: &Conversions) -> LawStep {
        match self {
            Self::Git(git) => git.step(scenario, tick, conv),
            Self::DeLuca(dl) => dl.step(scenario, tick, conv),
        }
    }
}

/// steadyd's control cycle on the lab's lockstep plant, with the commands a person would
/// give: pHRI over the scenario's windows, resets at its times.
pub struct GitLaw {
    cycle: ControlCycle,
    pending: VecDeque<Command>,
    /// A refused pHRI request (the hold not settled yet) is asked again 100 ms later, as
    /// a person presses again; the time of the next ask.
    phri_ask_s: f64,
    seq: u64,
    calibration_id: u64,
}

impl GitLaw {
    fn new(
        scenario: &Scenario,
        estimated: &PhantomModel,
        config: ControllerConfig,
        calibration: &Calibration,
    ) -> Result<Self, LabError> {
        let reference = match scenario.task {
            Task::SetPoint => StandardReference::SetPoint(SetPoint(scenario.set_point_m)),
            Task::Track => StandardReference::ConcaveSquare(scenario.square),
        };
        let cycle = ControlCycle::new(CycleConfig {
            model: *estimated,
            reference,
            calibration: *calibration,
            calibration_id: calibration.fingerprint(),
            safety: scenario.safety,
            // steadyd's cycle, on the lab's lockstep plant.
            ..CycleConfig::steadyd(config, true)
        })?;
        Ok(Self {
            cycle,
            pending: VecDeque::new(),
            phri_ask_s: f64::NEG_INFINITY,
            seq: 0,
            calibration_id: calibration.fingerprint(),
        })
    }

    /// The commands of this period, as a person would give them.
    fn ask(&mut self, scenario: &Scenario, t: f64) {
        let want_phri = scenario.phri_windows.iter().any(|&(a, b)| a <= t && t < b);
        let phri_on = self.cycle.controller().phri_enabled();
        if want_phri && !phri_on && t >= self.phri_ask_s {
            self.pending.push_back(Command::PhriOn);
            self.phri_ask_s = t + 0.1;
        } else if !want_phri && phri_on && self.pending.is_empty() {
            self.pending.push_back(Command::PhriOff);
        }
        if scenario
            .resets_s
            .iter()
            .any(|&r| (r - t).abs() < PERIOD_S / 2.0)
        {
            self.pending.push_back(Command::ResetFault);
        }
    }

    fn step(&mut self, scenario: &Scenario, tick: &Tick, conv: &Conversions) -> LawStep {
        let t = tick.t_s;
        self.ask(scenario, t);
        let plant_alive = !scenario.outages.iter().any(|&(a, b)| a <= t && t < b);
        // A new plant after an outage counts from the start again.
        self.seq = if plant_alive { self.seq + 1 } else { 0 };
        let reading = match tick.counts {
            Some(counts) => Reading::Counts(counts),
            None => Reading::Angles {
                q_rad: tick.state.q_rad,
                qd_rad_per_s: Some(tick.state.qd_rad_per_s),
            },
        };
        let out = self.cycle.step(&CycleInput {
            now_ns: tick.k as i64 * PERIOD_NS,
            sample: plant_alive.then_some(PlantSample {
                seq: self.seq,
                plant_time_ns: tick.k as u64 * PERIOD_NS as u64,
                reading,
                flags: PlantFlags {
                    lockstep: true,
                    simulated: true,
                    ..PlantFlags::default()
                },
                calibration_id: self.calibration_id,
                applied_command_seq: 0,
                command_latency_ns: 0,
            }),
            command: self.pending.pop_front(),
            stop: false,
        });
        let a = out.actuation.unwrap_or(Actuation {
            answers_seq: 0,
            dac_codes: [0; 3],
            tau_nm: Vector3::zeros(),
            last: false,
            driving: false,
        });
        let tau_nm = if !plant_alive {
            // A dead plant's amplifiers output nothing.
            Vector3::zeros()
        } else if scenario.encoder {
            conv.torque_from_dac(&a.dac_codes)
        } else {
            a.tau_nm
        };
        LawStep {
            tau_nm,
            x_d_m: out.record.x_d_m,
            u_n: out.record.learned_force_n,
            qd_used_rad_per_s: self
                .cycle
                .last_output()
                .map_or_else(Vector3::zeros, |o| o.qd_rad_per_s),
            mode: out.mode,
            fault_bits: out.record.fault_bits,
            flags: out.record.flags,
        }
    }
}

/// The De Luca-Panzieri baseline in joint space, with (12) in joint space too.
pub struct DeLucaLaw {
    baseline: DeLucaPanzieri,
    estimated: PhantomModel,
    q_target: Vector3<f64>,
    q_start: Option<Vector3<f64>>,
    startup_s: f64,
    velocity: VelocityFilter,
}

impl DeLucaLaw {
    fn new(
        scenario: &Scenario,
        estimated: &PhantomModel,
        config: ControllerConfig,
    ) -> Result<Self, LabError> {
        let q_target = estimated.inverse_kinematics(&scenario.set_point_m)?;
        let dl = DeLucaConfig {
            compensation: scenario.compensation,
            ..DeLucaConfig::matching(
                estimated,
                &q_target,
                &scenario.gains,
                scenario.gamma,
                scenario.eta,
                scenario.t_it_s,
            )
        };
        Ok(Self {
            baseline: DeLucaPanzieri::new(dl, PERIOD_S)?,
            estimated: *estimated,
            q_target,
            q_start: None,
            startup_s: config.startup_s,
            velocity: VelocityFilter::new(steady_control::DEFAULT_VELOCITY_CUTOFF_HZ, PERIOD_S)?,
        })
    }

    fn step(&mut self, scenario: &Scenario, tick: &Tick, conv: &Conversions) -> LawStep {
        let q = tick.q_rad;
        let qd = tick
            .qd_rad_per_s
            .unwrap_or_else(|| self.velocity.update(&q, 1));
        let q0 = *self.q_start.get_or_insert(q);
        let ratio = (tick.t_s / self.startup_s).min(1.0);
        let q_d = q0 + (self.q_target - q0) * ratio;
        let tau = self.baseline.step(&self.estimated, &q, &qd, &q_d);
        let jt_inv = self
            .estimated
            .jacobian(&q)
            .transpose()
            .try_inverse()
            .unwrap_or_default();
        LawStep {
            tau_nm: if scenario.encoder {
                conv.torque_from_dac(&conv.dac_from_torque(&tau).codes)
            } else {
                tau
            },
            x_d_m: self.estimated.forward_kinematics(&q_d),
            u_n: jt_inv * self.baseline.learned_torque_nm(),
            qd_used_rad_per_s: qd,
            mode: Mode::Holding,
            fault_bits: 0,
            flags: 0,
        }
    }
}
