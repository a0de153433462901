//! The whole control cycle as one pure transition: the sample (or its absence), the time
//! and the pending command in; the command for the plant, the telemetry record and the
//! mode out. It holds the mode and fault machine, the torque ramp, the stale, restart,
//! period and clock checks and the safety monitor around the Git-impedance step. The
//! daemon wraps it with IO; the lab runs it against the model, faster than real time.

use super::combination::Combination;
use super::io::{Actuation, CycleInput, CycleOutput, PlantSample, Reading, Record};
use super::last_command::LastCommand;
use super::limits::CommandLimits;
use super::mode::{Fault, Mode, status_flags};
use super::plant_watch::{PlantWatch, Seen};
use super::ramp::Ramp;
use crate::safety::{SafetyFault, SafetyLimits, SafetyMonitor};
use crate::stale::{Miss, StaleError, StaleHold};
use crate::thermal::MotorHeat;
use crate::{
    ControlError, ControlOutput, ControllerConfig, GitImpedanceController, Measurement, SetPoint,
    StandardReference,
};
use nalgebra::Vector3;
use steady_model::validate::InvalidValue;
use steady_model::{Calibration, Conversions, Period, PhantomModel};

/// A stop (SIGINT, SIGTERM) fades the torque over at most this long: with the signal's
/// wake-up and the process exit it fits in 100 ms (docs/daemon.md). A fault's ramp
/// (`ramp_cycles`) is longer; a stop during one finishes it at the stop's rate.
pub const STOP_RAMP_S: f64 = 0.05;
/// During a stop, a plant silent for this many periods is taken as gone: there is nothing
/// left to ramp, the stop ends on one last zero command.
pub const STOP_SILENT_PERIODS: i64 = 5;
/// A stop ends at the latest this long after its first cycle, whatever the plant does (a
/// lockstep plant that answers slowly): the last command is zero.
pub const STOP_DEADLINE_S: f64 = 0.08;

/// The warning comes at 80 % of the winding's allowed rise, the fault at 100 %.
pub const MOTOR_WARM_FRACTION: f64 = 0.8;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleConfig {
    pub controller: ControllerConfig,
    /// The controller's model of the arm (the lab: one with errors).
    pub model: PhantomModel,
    pub reference: StandardReference,
    pub calibration: Calibration,
    /// The fingerprint samples must carry to be read with `calibration` (0: none adopted
    /// yet; the first plant's is offered with `offer_calibration`).
    pub calibration_id: u64,
    /// Adopt only this calibration (a site that pins its arm's), or any the plant offers.
    pub pinned_calibration_id: Option<u64>,
    /// No sample for this long latches the stale fault; shorter gaps hold the torque.
    pub stale_timeout_ns: i64,
    /// Cycles over which the torque ramps to zero on a fault or at the end.
    pub ramp_cycles: u32,
    pub safety: SafetyLimits,
    pub limits: CommandLimits,
    /// The loop waits for the sample answering each command; the plant must too.
    pub lockstep: bool,
}

/// What became of a calibration offered to the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    Adopted,
    /// The arm is driven: the calibration cannot change under it (a fault must latch first).
    Driving,
    /// Another calibration is pinned.
    NotPinned,
    /// Its encoders' resolution is no positive angle: the velocity estimator cannot use it.
    Unusable,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CycleError {
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    #[error(transparent)]
    Stale(#[from] StaleError),
    #[error("ramp_cycles = 0 must be at least 1: a fault would cut the torque in one step")]
    Ramp,
}

/// Counters and latched state, for status views.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleStatus {
    pub mode: Mode,
    pub fault_bits: u32,
    /// The first fault since the last reset, and the cycle it latched at (0: none).
    pub fault: Option<Fault>,
    pub fault_cycle: u64,
    pub cycles: u64,
    pub stale_cycles: u64,
    pub last_sample_cycle: u64,
    pub plant_restarts: u32,
    /// Samples not used: in a calibration other than the adopted one; the last one's id.
    pub foreign_samples: u64,
    pub foreign_calibration_id: Option<u64>,
    pub set_point_m: Vector3<f64>,
}

pub struct ControlCycle {
    pub(super) controller: GitImpedanceController,
    pub(super) monitor: SafetyMonitor,
    /// The motors' temperatures from the torque sent; a reset leaves them as they are (a
    /// hot motor stays hot).
    pub(super) heat: MotorHeat,
    pub(super) hold: StaleHold,
    /// The plant's sequence, clock, period and identity as its samples gave them.
    pub(super) watch: PlantWatch,
    /// The adopted calibration, with its resolutions computed once.
    pub(super) conversions: Conversions,
    pub(super) calibration_id: u64,
    pub(super) pinned_calibration_id: Option<u64>,
    pub(super) limits: CommandLimits,
    /// The rules on combinations of values, sampled from the model once.
    pub(super) combination: Combination,
    pub(super) lockstep: bool,
    pub(super) period: Period,
    pub(super) status: CycleStatus,
    pub(super) stopping: bool,
    /// The time of the stop's first cycle.
    pub(super) stop_since_ns: i64,
    /// A reset restarts the monitor from the torque being sent.
    pub(super) reset_monitor: bool,
    /// Scale on the torque: 1 in normal running, falling to 0 on a fault or at the end.
    pub(super) ramp: Ramp,
    pub(super) last_command: LastCommand,
    pub(super) last_output: Option<ControlOutput>,
    pub(super) last_record: Record,
    pub(super) control_steps: u64,
    /// The previous cycle's time (a later cycle more than the stale timeout on is a stall).
    pub(super) last_cycle_ns: Option<i64>,
    /// Control steps in a row the hold has been settled (pHRI may start after enough).
    pub(super) settled_steps: u64,
}

impl ControlCycle {
    pub fn new(cfg: CycleConfig) -> Result<Self, CycleError> {
        if cfg.ramp_cycles == 0 {
            return Err(CycleError::Ramp);
        }
        cfg.limits.validate()?;
        let period = Period::from_s(cfg.controller.period_s).map_err(ControlError::from)?;
        let period_ns = period.ns();
        let set_point_m = match cfg.reference {
            StandardReference::SetPoint(SetPoint(x)) => x,
            _ => Vector3::zeros(),
        };
        // The estimator's bands are counts of these encoders.
        let controller = ControllerConfig {
            encoder_resolution_rad: cfg.calibration.encoder_resolution_rad(),
            ..cfg.controller
        };
        Ok(Self {
            controller: GitImpedanceController::new(controller, cfg.model, cfg.reference)?,
            monitor: SafetyMonitor::new(cfg.safety)?,
            heat: MotorHeat::cold(cfg.safety.thermal, cfg.safety.torque.continuous_nm)?,
            hold: StaleHold::new(cfg.stale_timeout_ns, period_ns)?,
            watch: PlantWatch::new(period_ns),
            conversions: cfg.calibration.conversions(),
            calibration_id: cfg.calibration_id,
            pinned_calibration_id: cfg.pinned_calibration_id,
            limits: cfg.limits,
            combination: Combination::new(&cfg.model, &cfg.safety, &cfg.controller, &cfg.limits)?,
            lockstep: cfg.lockstep,
            period,
            status: CycleStatus {
                mode: Mode::Waiting,
                fault_bits: 0,
                fault: None,
                fault_cycle: 0,
                cycles: 0,
                stale_cycles: 0,
                last_sample_cycle: 0,
                plant_restarts: 0,
                foreign_samples: 0,
                foreign_calibration_id: None,
                set_point_m,
            },
            stopping: false,
            stop_since_ns: 0,
            reset_monitor: false,
            ramp: Ramp::new(cfg.ramp_cycles, period.periods_in(STOP_RAMP_S)),
            last_command: LastCommand::default(),
            last_output: None,
            last_record: Record::default(),
            control_steps: 0,
            last_cycle_ns: None,
            settled_steps: 0,
        })
    }

    /// The control period the cycle runs at.
    pub fn period(&self) -> Period {
        self.period
    }

    pub fn status(&self) -> &CycleStatus {
        &self.status
    }

    pub fn controller(&self) -> &GitImpedanceController {
        &self.controller
    }

    pub fn calibration(&self) -> (&Calibration, u64) {
        (self.conversions.calibration(), self.calibration_id)
    }

    /// The last control step's output (None before the first).
    pub fn last_output(&self) -> Option<&ControlOutput> {
        self.last_output.as_ref()
    }

    /// The motors' heat model, as the last cycle left it.
    pub fn heat(&self) -> &MotorHeat {
        &self.heat
    }

    /// A calibration the plant published, `id` its fingerprint. Taken only while the arm
    /// is not driven (no plant yet, or a fault latched): a running loop never changes how
    /// it reads counts; and only the pinned one, if one is.
    pub fn offer_calibration(&mut self, id: u64, calibration: Calibration) -> Offer {
        if self.pinned_calibration_id.is_some_and(|pin| pin != id) {
            return Offer::NotPinned;
        }
        if !matches!(self.status.mode, Mode::Waiting | Mode::Fault) {
            return Offer::Driving;
        }
        if self
            .controller
            .set_encoder_resolution(calibration.encoder_resolution_rad())
            .is_err()
        {
            return Offer::Unusable;
        }
        self.conversions = calibration.conversions();
        self.calibration_id = id;
        self.status.foreign_calibration_id = None;
        Offer::Adopted
    }

    /// One cycle.
    pub fn step(&mut self, input: &CycleInput) -> CycleOutput {
        if input.stop && !self.stopping {
            self.stopping = true;
            self.stop_since_ns = input.now_ns;
            self.status.mode = Mode::ShuttingDown;
        }
        self.check_stall(input.now_ns);
        let reply = input.command.map(|c| self.apply(c, input.now_ns));
        if let Some(s) = &input.sample {
            self.watch.heard(s);
        }
        let mut out = match input.sample {
            Some(sample) if sample.calibration_id == self.calibration_id => {
                self.sampled(&sample, input.now_ns)
            }
            Some(sample) => {
                self.status.foreign_samples += 1;
                self.status.foreign_calibration_id = Some(sample.calibration_id);
                self.latch(Fault::Calibration {
                    plant_id: sample.calibration_id,
                    adopted_id: self.calibration_id,
                });
                self.missed(input.now_ns)
            }
            None => self.missed(input.now_ns),
        };
        out.reply = reply;
        out
    }

    /// The arm is driven: not waiting for a plant, not faulted, not shutting down.
    pub fn driving(&self) -> bool {
        !matches!(
            self.status.mode,
            Mode::Waiting | Mode::Fault | Mode::ShuttingDown
        )
    }

    /// A free-running loop whose cycle starts more than the stale timeout after the
    /// previous one was itself stopped (SIGSTOP, a starved host): the plant's watchdog had
    /// let the arm go meanwhile, so whatever the next sample shows (often the box, as the
    /// arm fell) is a consequence; the stall is named. The same silence the profile allows
    /// the plant is allowed the loop. A lockstep plant waits for the loop, so it has none.
    fn check_stall(&mut self, now_ns: i64) {
        let last = self.last_cycle_ns.replace(now_ns);
        if self.lockstep {
            return;
        }
        if let Some(last) = last {
            let gap_ns = now_ns - last;
            if gap_ns > self.hold.timeout_ns() {
                self.latch(Fault::DaemonStalled {
                    gap_ns,
                    limit_ns: self.hold.timeout_ns(),
                });
            }
        }
    }

    /// Latches the first fault while the arm is driven; later ones only add their bit.
    fn latch(&mut self, fault: Fault) {
        if !self.driving() {
            return;
        }
        self.status.fault_bits |= fault.bit();
        self.status.fault = Some(fault);
        // The number this cycle's record will carry (cycles count from 1).
        self.status.fault_cycle = self.status.cycles + 1;
        self.status.mode = Mode::Fault;
    }

    /// Stopping for longer than STOP_DEADLINE_S: end now.
    fn stop_overdue(&self, now_ns: i64) -> bool {
        self.stopping && now_ns - self.stop_since_ns >= (STOP_DEADLINE_S * 1e9) as i64
    }

    /// A cycle without a usable sample: the last torque is held (or ramped), nothing is
    /// learned, and a silence past the timeout latches the stale fault.
    fn missed(&mut self, now_ns: i64) -> CycleOutput {
        self.status.stale_cycles += 1;
        let silent_ns = match self.hold.miss(now_ns) {
            Miss::Held { silent_ns, .. } => silent_ns,
            Miss::TimedOut { silent_ns, .. } => {
                self.latch(Fault::Stale {
                    silent_ns,
                    timeout_ns: self.hold.timeout_ns(),
                });
                silent_ns
            }
        };
        // The ramp runs on time, not on samples: torque that comes back with a new plant
        // must not be the old one.
        if self.status.mode == Mode::Fault || self.stopping {
            self.ramp.fade(self.stopping);
        }
        self.status.cycles += 1;
        let finished = self.stop_finished_unanswered(silent_ns, now_ns);
        CycleOutput {
            actuation: self.unanswered_actuation(finished),
            reply: None,
            record: self.stale_record(now_ns),
            mode: self.status.mode,
            finished,
        }
    }

    /// Stopping with no plant to answer (none ever, or silent for a few periods, not the
    /// stale timeout: that may be a second), the ramp run out on time, or the stop's
    /// deadline passed: one last zero command.
    fn stop_finished_unanswered(&self, silent_ns: i64, now_ns: i64) -> bool {
        self.stopping
            && (self.watch.last_seq() == 0
                || silent_ns >= STOP_SILENT_PERIODS * self.period.ns()
                || self.ramp.is_out()
                || self.stop_overdue(now_ns))
    }

    /// The command of a cycle without a sample: the last zero one at a stop's end, or the
    /// last one again for a lockstep plant, which waits for the command answering its
    /// sample (if that one was lost, a port still connecting); otherwise none.
    fn unanswered_actuation(&self, finished: bool) -> Option<Actuation> {
        if finished {
            Some(Actuation {
                answers_seq: 0,
                dac_codes: [0; 3],
                tau_nm: Vector3::zeros(),
                last: true,
                driving: false,
            })
        } else if self.lockstep && self.watch.last_seq() > 0 && self.status.mode != Mode::Fault {
            Some(Actuation {
                answers_seq: self.watch.last_seq(),
                dac_codes: self.last_command.dac_codes(),
                tau_nm: self.last_command.tau_nm(),
                last: false,
                driving: self.driving(),
            })
        } else {
            None
        }
    }

    /// The last sampled cycle's record, marked stale, with this cycle's time and state.
    fn stale_record(&self, now_ns: i64) -> Record {
        Record {
            cycle: self.status.cycles,
            time_ns: now_ns,
            mode: self.status.mode as u32,
            fault_bits: self.status.fault_bits,
            flags: self.flags(self.last_record.flags) | status_flags::STALE_CYCLE,
            sensor_to_actuator_ns: 0,
            control_step: self.control_steps,
            stale: true,
            ..self.last_record
        }
    }

    /// A cycle with a sample: check it, measure, run the controller, actuate, record.
    fn sampled(&mut self, sample: &PlantSample, now_ns: i64) -> CycleOutput {
        let checked = self.check_sample(sample);
        let measurement = self.measurement(sample, checked.sample_periods);
        let output = self.control(&measurement, now_ns);
        let sent = self.actuate(&output, now_ns);
        let record = Record {
            cycle: self.status.cycles,
            time_ns: now_ns,
            mode: self.status.mode as u32,
            fault_bits: self.status.fault_bits,
            flags: self.flags(sample.flags.status_flags()),
            q_rad: measurement.q_rad,
            x_m: output.x_m,
            x_d_m: output.desired.x_m,
            tau_nm: sent.tau_sent_nm,
            learned_force_n: output.learned_force_n,
            payload_estimate_kg: self.controller.payload_estimate_kg(),
            sensor_to_actuator_ns: checked.sensor_to_actuator_ns,
            control_step: self.control_steps,
            winding_heat: self.heat.winding_fraction(),
            stale: false,
        };
        self.last_record = record;
        self.last_output = Some(output);
        CycleOutput {
            actuation: Some(Actuation {
                answers_seq: sample.seq,
                dac_codes: sent.dac_codes,
                tau_nm: sent.tau_nm,
                last: sent.finished,
                driving: self.driving(),
            }),
            reply: None,
            record,
            mode: self.status.mode,
            finished: sent.finished,
        }
    }

    /// The sample's sequence, period and clock against the loop's: a first sample starts
    /// the loop, a restarted plant, a plant on another period or clock latches its fault.
    fn check_sample(&mut self, sample: &PlantSample) -> Seen {
        let seen = self.watch.see(sample);
        self.status.last_sample_cycle = self.status.cycles + 1;
        // The first sample starts the loop; the checks below then apply to it too.
        if self.status.mode == Mode::Waiting {
            self.status.mode = Mode::Starting;
            self.controller.re_anchor();
            // An earlier loop drove this plant: it stopped, and the arm fell (it may be in
            // someone's hands now). Only an operator may power it again, as after a plant
            // restart.
            if sample.flags.driven {
                self.latch(Fault::DaemonRestarted);
            }
        }
        if seen.restarted {
            // Another process's arm, read after an unknown time: no earlier reading says
            // anything of its velocity.
            self.controller.restart_velocity();
            self.status.plant_restarts += 1;
            self.latch(Fault::PlantRestarted);
        }
        if let Some(plant_period_ns) = seen.period_mismatch_ns {
            self.latch(Fault::PlantPeriod {
                plant_period_ns,
                period_ns: self.period.ns(),
            });
        }
        // A lockstep plant waits for each command and a free one keeps its own clock:
        // mixed with the other kind of loop, it would run unpaced or stall.
        if sample.flags.lockstep != self.lockstep {
            self.latch(Fault::PlantClock {
                plant_lockstep: sample.flags.lockstep,
            });
        }
        seen
    }

    /// The reading in the controller's terms, with the torque the motors held since the
    /// last one: the last command, as the DAC sent it.
    fn measurement(&self, sample: &PlantSample, sample_periods: u32) -> Measurement {
        let tau_applied_nm = self
            .conversions
            .torque_from_dac(&self.last_command.dac_codes());
        match sample.reading {
            Reading::Counts(counts) => Measurement {
                sample_periods,
                tau_applied_nm,
                ..Measurement::angles(self.conversions.angle_from_counts(&counts))
            },
            Reading::Angles {
                q_rad,
                qd_rad_per_s,
            } => Measurement {
                q_rad,
                qd_rad_per_s,
                sample_periods,
                tau_applied_nm,
            },
        }
    }

    /// One controller step (through the stale rule), learning frozen while not driven.
    fn control(&mut self, measurement: &Measurement, now_ns: i64) -> ControlOutput {
        // Not driven (a fault ramping out, a shutdown): the error is the arm falling or
        // being let go, not a weight; u stays what it was.
        let held = !self.driving();
        self.controller.learner_mut().set_held(held);
        let output = self.hold.step(&mut self.controller, measurement, now_ns);
        self.control_steps += 1;
        output
    }

    /// The torque to send: the safety monitor's verdict while driving, the ramp out of the
    /// last good torque otherwise, zero once a stop has finished; then the DAC codes, the
    /// mode, the hold's settling and the motors' heat.
    fn actuate(&mut self, output: &ControlOutput, now_ns: i64) -> Sent {
        if self.reset_monitor {
            self.monitor
                .reset(self.last_command.faded_nm(self.ramp.level()));
            self.reset_monitor = false;
        }
        let verdict = self.monitor.check(output, self.period.s());
        // While shutting down the torque is already ramping out: an arm speeding up as it
        // is let go is not a new fault (latch ignores it).
        if let Some(fault) = verdict.fault {
            self.latch(Fault::Safety(fault));
        }
        let tau_nm = if self.driving() {
            self.ramp.full();
            self.last_command.passed(verdict.tau_nm);
            verdict.tau_nm
        } else {
            // A fault or a shutdown never makes the arm jump: the last good torque fades.
            self.ramp.fade(self.stopping);
            self.last_command.faded_nm(self.ramp.level())
        };
        // The ramp out, or the stop's deadline: the last command is zero.
        let finished = self.stopping && (self.ramp.is_out() || self.stop_overdue(now_ns));
        let tau_nm = if finished { Vector3::zeros() } else { tau_nm };
        let dac_codes = self.conversions.dac_from_torque(&tau_nm).codes;
        self.last_command.sent(dac_codes, tau_nm);
        if self.driving() {
            self.status.mode = self.running_mode(output);
        }
        self.settled_steps = if self.settled(output) {
            self.settled_steps + 1
        } else {
            0
        };
        self.status.cycles += 1;
        let tau_sent_nm = self.conversions.torque_from_dac(&dac_codes);
        self.heat.step(&tau_sent_nm, self.period.s());
        let (joint, fraction) = self.heat.hottest();
        if fraction >= 1.0 {
            let thermal = self.heat.thermal();
            self.latch(Fault::Safety(SafetyFault::MotorHot {
                joint,
                winding_c: self.heat.winding_c()[joint],
                max_c: thermal.max_winding_c,
            }));
        }
        Sent {
            tau_nm,
            dac_codes,
            tau_sent_nm,
            finished,
        }
    }

    fn running_mode(&self, output: &ControlOutput) -> Mode {
        let c = &self.controller;
        if c.phri_enabled() {
            Mode::Interaction
        } else if output.flags.startup_active {
            Mode::Starting
        } else if matches!(c.reference(), StandardReference::ConcaveSquare(_))
            && c.hold_point_m().is_none()
        {
            Mode::Tracking
        } else {
            Mode::Holding
        }
    }

    /// The cycle's status flags; `plant` carries the plant's own bits of the last sample.
    fn flags(&self, plant: u32) -> u32 {
        let mut f = plant
            & (status_flags::PLANT_SIMULATED
                | status_flags::PLANT_WATCHDOG_TRIPPED
                | status_flags::PLANT_DAC_SATURATED);
        if self.controller.phri_enabled() {
            f |= status_flags::PHRI_ENABLED;
        }
        if self.controller.learner().is_enabled() {
            f |= status_flags::LEARNING_ENABLED;
        }
        if self.lockstep {
            f |= status_flags::LOCKSTEP;
        }
        if self.phri_gate().is_ok() {
            f |= status_flags::HOLD_SETTLED;
        }
        if self.heat.hottest().1 >= MOTOR_WARM_FRACTION {
            f |= status_flags::MOTOR_WARM;
        }
        f
    }
}

/// One cycle's command: the torque, its DAC codes, the torque those codes are, and
/// whether it is the last.
struct Sent {
    tau_nm: Vector3<f64>,
    dac_codes: [i32; 3],
    tau_sent_nm: Vector3<f64>,
    finished: bool,
}
