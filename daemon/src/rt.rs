//! The RT thread: pinned, SCHED_FIFO when permitted, its cycles started by the plant's
//! samples (sample_source). Each cycle: the newest encoder sample, counts -> angles, the
//! control step, torque -> DAC codes, publish, wake the plant. It allocates nothing of
//! its own after start-up (iceoryx2's per-publish block comes from the RT pool), takes no
//! lock and logs nothing in the loop; commands arrive and state leaves through wait-free
//! SPSC queues.

use crate::alloc_count::{thread_allocations, thread_pool_allocations, thread_system_calls};
use crate::command::{Command, Envelope, Reply};
use crate::plant_period::{PlantPeriodCheck, Verdict};
use crate::sample_source::{SampleSource, Sync};
use crate::snapshot::{Outbound, Snapshot};
use nalgebra::Vector3;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_control::safety::{SafetyFault, SafetyLimits, SafetyMonitor};
use steady_control::stale::{Miss, StaleHold};
use steady_control::{
    ControllerConfig, GitImpedanceController, Measurement, SetPoint, StandardReference, Transition,
};
use steady_ipc::services::{self, BoxError};
use steady_ipc::timing::{self as timing_hist, CycleRecord, LoopTiming};
use steady_ipc::wakeup::{WakeListener, Waker};
use steady_ipc::*;
use steady_model::{Calibration, PhantomModel};
use steady_rt::now_ns;

pub struct RtConfig {
    pub controller: ControllerConfig,
    pub set_point_m: Vector3<f64>,
    pub calibration: Calibration,
    pub names: ServiceNames,
    /// What starts each cycle: the plant's sample (event), a timer locked to it (phase),
    /// or the answer to the last command (lockstep).
    pub sync: Sync,
    /// No sample for this long latches the stale fault; shorter gaps hold the torque.
    pub stale_timeout_ns: i64,
    pub telemetry_every: u32,
    /// Cycles over which torque ramps to zero on a fault or at shutdown.
    pub ramp_cycles: u32,
    pub sched_fifo: bool,
    pub safety: SafetyLimits,
}

impl RtConfig {
    pub fn lockstep(&self) -> bool {
        matches!(self.sync, Sync::Lockstep { .. })
    }
}

pub struct RtSummary {
    pub cycles: u64,
    /// Allocations on this thread after warm-up, outside and inside iceoryx2 calls.
    pub project_allocations: u64,
    pub ipc_allocations: u64,
    /// After warm-up: calls into the system allocator (the goal is 0) and blocks the RT
    /// pool served.
    pub system_allocator_calls: u64,
    pub pool_allocations: u64,
    pub measured_cycles: u64,
    pub overruns: u64,
    pub stale_samples: u64,
    pub timing: LoopTiming,
    pub final_command_zero: bool,
}

struct State {
    mode: Mode,
    fault_bits: u32,
    overruns: u64,
    stale: u64,
    rejected: u64,
    last_sample_cycle: u64,
    fault_cycle: u64,
    fault_reason: Reason,
    plant_restarts: u32,
    /// Set by a reset: the monitor restarts from the torque being sent, and the silence
    /// clock from now.
    reset_monitor: bool,
    set_point_m: Vector3<f64>,
    /// Scale on the torque: 1 in normal running, falling to 0 on a fault or at shutdown.
    ramp: f64,
}

/// Allocation accounting after warm-up (iceoryx2 connects lazily in the first cycles).
#[derive(Default)]
struct AllocAccount {
    ipc: u64,
    from: Option<(u64, u64, u64, u64)>,
}

impl AllocAccount {
    const WARM_UP_CYCLES: u64 = 1000;

    fn tick(&mut self, cycle: u64) {
        if self.from.is_none() && cycle >= Self::WARM_UP_CYCLES {
            self.from = Some((
                thread_allocations(),
                thread_system_calls(),
                thread_pool_allocations(),
                cycle,
            ));
            self.ipc = 0;
        }
    }

    /// Runs an IPC call, its allocations counted apart from the project's.
    #[inline]
    fn ipc<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let a0 = thread_allocations();
        let r = f();
        self.ipc += thread_allocations() - a0;
        r
    }

    /// (system allocator calls, pool blocks) since warm-up.
    fn since_warm_up(&self) -> (u64, u64) {
        self.from.map_or((0, 0), |(_, s, p, _)| {
            (thread_system_calls() - s, thread_pool_allocations() - p)
        })
    }
}

pub fn run(
    cfg: RtConfig,
    mut commands: rtrb::Consumer<Envelope>,
    mut out: rtrb::Producer<Outbound>,
    mut timings: rtrb::Producer<CycleRecord>,
    mut blackbox: rtrb::Producer<Telemetry>,
    stop: Arc<AtomicBool>,
) -> Result<RtSummary, BoxError> {
    let mut dropped_timings = 0u64;
    let period_ns = (cfg.controller.period_s * 1e9).round() as i64;
    // From here on this thread's blocks come from the fixed pool, the ports' own included:
    // a port's connection state is freed on this thread when a plant goes, and a block
    // the system allocated would then be a call into it (a 40 s soak with the pool started
    // after the set-up counted one).
    crate::alloc_count::use_rt_pool();
    // Ports are created on the thread that uses them (ipc::Service ports are not Send).
    let node = services::node("steadyd-rt")?;
    let mut source = SampleSource::new(
        services::subscriber(&services::encoder(&node, &cfg.names)?, 4)?,
        WakeListener::new(&node, &cfg.names.encoder)?,
        cfg.sync,
        period_ns,
    )?;
    let dac = services::publisher(&services::dac(&node, &cfg.names)?)?;
    let dac_wake = Waker::new(&node, &cfg.names.dac)?;

    let mut controller = GitImpedanceController::new(
        cfg.controller,
        PhantomModel::default(),
        StandardReference::SetPoint(SetPoint(cfg.set_point_m)),
    )?;
    let mut timing = LoopTiming::default();
    let mut monitor = SafetyMonitor::new(cfg.safety)?;
    let mut hold = StaleHold::new(cfg.stale_timeout_ns, period_ns)?;
    let mut st = State {
        mode: Mode::Waiting,
        fault_bits: 0,
        overruns: 0,
        stale: 0,
        rejected: 0,
        last_sample_cycle: 0,
        fault_cycle: 0,
        fault_reason: Reason::default(),
        plant_restarts: 0,
        reset_monitor: false,
        set_point_m: cfg.set_point_m,
        ramp: 1.0,
    };
    let mut plant_period = PlantPeriodCheck::new(period_ns);
    let ramp_step = 1.0 / cfg.ramp_cycles.max(1) as f64;
    let mut last_tau = Vector3::zeros();
    let mut last_codes = [0i32; 3];
    let mut last_output = None;
    let mut cycle = 0u64;
    let mut control_steps = 0u64;
    let mut last_record = Telemetry::default();
    let mut snapshot_state = (Mode::Waiting, 0u32);
    let mut stopping = false;
    let final_command_zero;
    let mut allocs = AllocAccount::default();
    let mut last_applied_seq = 0u64;
    let stale_timeout_ms = cfg.stale_timeout_ns as f64 / 1e6;

    loop {
        allocs.tick(cycle);
        if stop.load(Ordering::Relaxed) && !stopping {
            stopping = true;
            st.mode = Mode::ShuttingDown;
        }
        let previous_seq = source.last_seq();
        let wake = allocs.ipc(|| source.wait_for_cycle())?;
        st.rejected = source.rejected;
        if wake.latency_ns != 0 {
            timing_hist::record(&mut timing.wake_latency, wake.latency_ns);
        }
        if wake.period_ns != 0 {
            timing_hist::record(&mut timing.period, wake.period_ns);
        }
        st.overruns += wake.overrun as u64;
        let alloc_totals = allocs.since_warm_up();

        while let Ok(env) = commands.pop() {
            let is_reset = matches!(env.command, Command::ResetFault);
            let result = apply(&mut controller, &mut st, env.command);
            // A reset gives a silent plant one more timeout; no other command does.
            if is_reset && result.is_ok() {
                hold.restart(wake.wake_ns);
            }
            let _ = out.push(Outbound::Reply(Reply { id: env.id, result }));
        }

        let Some(sample) = wake.sample else {
            st.stale += 1;
            let silent_ns = match hold.miss(wake.wake_ns) {
                Miss::Held { silent_ns, .. } => silent_ns,
                Miss::TimedOut { silent_ns, .. } => {
                    if st.mode != Mode::Waiting && st.mode != Mode::Fault && !stopping {
                        st.fault_bits |= fault_bits::STALE_SAMPLES;
                        st.mode = Mode::Fault;
                        st.fault_cycle = cycle;
                        st.fault_reason = Reason::from_display(&format_args!(
                            "no encoder sample for {:.1} ms (stale_timeout_ms = {stale_timeout_ms})",
                            silent_ns as f64 / 1e6
                        ));
                    }
                    silent_ns
                }
            };
            // The ramp runs on time, not on samples: torque that comes back with a new
            // plant must not be the old one.
            if st.mode == Mode::Fault || stopping {
                st.ramp = (st.ramp - ramp_step).max(0.0);
            }
            // In lockstep the plant waits for the command answering its sample; if that
            // one was lost (a port still connecting), send it again.
            if cfg.lockstep() && previous_seq > 0 && st.mode != Mode::Fault {
                allocs.ipc(|| {
                    send(
                        &dac,
                        &dac_wake,
                        previous_seq,
                        &last_codes,
                        dac_flags::ENABLE,
                    )
                })?;
            }
            cycle += 1;
            // The black box sees the cycles without a sample too, the last known values
            // marked stale.
            let _ = blackbox.push(Telemetry {
                protocol_version: PROTOCOL_VERSION,
                mode: st.mode as u32,
                cycle,
                time_ns: wake.wake_ns as u64,
                fault_bits: st.fault_bits,
                flags: status_bits(&controller, &cfg) | status_flags::STALE_CYCLE,
                wake_latency_ns: wake.latency_ns,
                period_ns: wake.period_ns,
                sensor_to_actuator_ns: 0,
                control_step: control_steps,
                ..last_record
            });
            push_record(
                &mut timings,
                CycleRecord {
                    wake_latency_ns: wake.latency_ns,
                    period_ns: wake.period_ns,
                    overrun: wake.overrun,
                    stale: true,
                    system_allocations_total: alloc_totals.0,
                    pool_allocations_total: alloc_totals.1,
                    ..CycleRecord::default()
                },
                &mut dropped_timings,
            );
            // Shutting down with no plant to answer (none ever, or silent for the timeout):
            // nothing more to ramp.
            if stopping && (source.last_seq() == 0 || silent_ns >= cfg.stale_timeout_ns) {
                allocs.ipc(|| send(&dac, &dac_wake, 0, &[0; 3], dac_flags::FINAL))?;
                final_command_zero = true;
                break;
            }
            if snapshot_due(cycle, &st, &mut snapshot_state)
                && let Some(o) = &last_output
            {
                let flags = status_bits(&controller, &cfg);
                let _ = out.push(Outbound::Snapshot(snapshot(
                    &controller,
                    &st,
                    cycle,
                    flags,
                    o,
                )));
            }
            continue;
        };
        let t0 = now_ns();
        // Reported by the plant for the last command it applied, once per command.
        let sensor_to_actuator_ns = if sample.applied_command_seq != last_applied_seq {
            last_applied_seq = sample.applied_command_seq;
            sample.command_latency_ns.max(0)
        } else {
            0
        };
        if sensor_to_actuator_ns > 0 {
            timing_hist::record(&mut timing.sensor_to_actuator, sensor_to_actuator_ns);
        }
        st.last_sample_cycle = cycle;
        if previous_seq > 0 && sample.seq < previous_seq {
            plant_period.restart();
            st.plant_restarts += 1;
            if st.mode != Mode::Fault && st.mode != Mode::Waiting {
                st.fault_bits |= fault_bits::PLANT_RESTARTED;
                st.fault_cycle = cycle;
                st.fault_reason =
                    Reason::new("the plant restarted: its sample sequence began again");
                st.mode = Mode::Fault;
            }
        }
        // The plant counts one seq per period: a jump of n means n - 1 samples were
        // missed, and the velocity must be taken over n periods.
        let sample_periods = if previous_seq > 0 && sample.seq > previous_seq {
            u32::try_from(sample.seq - previous_seq).unwrap_or(u32::MAX)
        } else {
            1
        };
        if let Verdict::Mismatch { plant_period_ns } =
            plant_period.observe(sample.seq, sample.plant_time_ns)
            && st.mode != Mode::Fault
            && st.mode != Mode::Waiting
            && !stopping
        {
            st.fault_bits |= fault_bits::PLANT_PERIOD;
            st.fault_cycle = cycle;
            st.fault_reason = Reason::from_display(&format_args!(
                "the plant samples every {:.0} us, the controller runs every {} us: velocities would be wrong",
                plant_period_ns / 1e3,
                period_ns / 1000
            ));
            st.mode = Mode::Fault;
        }
        // A lockstep plant waits for each command and a free one keeps its own clock:
        // mixed with the other kind of daemon, the loop would run unpaced or stall.
        let plant_lockstep = sample.status & encoder_status::LOCKSTEP != 0;
        if plant_lockstep != cfg.lockstep()
            && st.mode != Mode::Fault
            && st.fault_bits & fault_bits::PLANT_PERIOD == 0
        {
            st.fault_bits |= fault_bits::PLANT_PERIOD;
            st.fault_cycle = cycle;
            st.fault_reason = Reason::new(if plant_lockstep {
                "the plant runs lockstep and steadyd free: start both with the same --clock"
            } else {
                "the plant runs free and steadyd lockstep: start both with the same --clock"
            });
            st.mode = Mode::Fault;
        }
        if st.mode == Mode::Waiting {
            st.mode = Mode::Starting;
            controller.re_anchor();
        }

        let q = cfg.calibration.angle_from_counts(&sample.counts);
        let step_start = now_ns();
        let output = hold.step(
            &mut controller,
            &Measurement {
                sample_periods,
                ..Measurement::angles(q)
            },
            wake.wake_ns,
        );
        let step_ns = now_ns() - step_start;
        control_steps += 1;
        if st.reset_monitor {
            monitor.reset(last_tau * st.ramp);
            st.reset_monitor = false;
        }
        let verdict = monitor.check(&output, cfg.controller.period_s);
        // While shutting down the torque is already ramping out: an arm speeding up as it
        // is let go is not a new fault.
        if let Some(fault) = verdict.fault
            && st.mode != Mode::Fault
            && !stopping
        {
            st.fault_bits |= fault_bit(&fault);
            st.fault_cycle = cycle;
            st.fault_reason = Reason::from_display(&fault);
            st.mode = Mode::Fault;
        }
        let running = st.mode != Mode::Fault && !stopping;
        let tau = if running {
            st.ramp = 1.0;
            last_tau = verdict.tau_nm;
            verdict.tau_nm
        } else {
            // A fault or a shutdown never makes the arm jump: the last good torque fades out.
            st.ramp = (st.ramp - ramp_step).max(0.0);
            last_tau * st.ramp
        };
        let codes = cfg.calibration.dac_from_torque(&tau).codes;
        last_codes = codes;
        let done = stopping && st.ramp <= 0.0;
        let flags = if done {
            dac_flags::FINAL
        } else {
            dac_flags::ENABLE
        };
        allocs.ipc(|| send(&dac, &dac_wake, sample.seq, &codes, flags))?;
        let sent = now_ns();
        timing_hist::record(&mut timing.compute, sent - t0);
        timing_hist::record(&mut timing.step, step_ns);

        if st.mode != Mode::Fault && st.mode != Mode::ShuttingDown {
            st.mode = if controller.phri_enabled() {
                Mode::Interaction
            } else if output.flags.startup_active {
                Mode::Starting
            } else if matches!(controller.reference(), StandardReference::ConcaveSquare(_))
                && controller.hold_point_m().is_none()
            {
                Mode::Tracking
            } else {
                Mode::Holding
            };
        }
        let flags = status_bits(&controller, &cfg);
        cycle += 1;
        let record = Telemetry {
            protocol_version: PROTOCOL_VERSION,
            mode: st.mode as u32,
            cycle,
            time_ns: t0 as u64,
            q_rad: q.into(),
            x_m: output.x_m.into(),
            x_d_m: output.desired.x_m.into(),
            // What the amplifiers are told: the torque after DAC quantisation.
            tau_nm: cfg.calibration.torque_from_dac(&codes).into(),
            learned_force_n: output.learned_force_n.into(),
            payload_estimate_kg: controller.payload_estimate_kg(),
            fault_bits: st.fault_bits,
            flags,
            wake_latency_ns: wake.latency_ns,
            compute_ns: sent - t0,
            sensor_to_actuator_ns,
            period_ns,
            control_step: control_steps,
        };
        // Every cycle to the black box; a full queue loses the record, never waits.
        let _ = blackbox.push(record);
        last_record = record;
        if cycle.is_multiple_of(cfg.telemetry_every as u64) {
            let _ = out.push(Outbound::Telemetry(record));
        }
        if snapshot_due(cycle, &st, &mut snapshot_state) {
            let _ = out.push(Outbound::Snapshot(snapshot(
                &controller,
                &st,
                cycle,
                flags,
                &output,
            )));
        }
        last_output = Some(output);
        push_record(
            &mut timings,
            CycleRecord {
                wake_latency_ns: wake.latency_ns,
                compute_ns: sent - t0,
                step_ns,
                sensor_to_actuator_ns,
                period_ns: wake.period_ns,
                overrun: wake.overrun,
                stale: false,
                dropped_total: 0,
                system_allocations_total: alloc_totals.0,
                pool_allocations_total: alloc_totals.1,
            },
            &mut dropped_timings,
        );
        // The last cycle is recorded like any other before the loop ends.
        if done {
            final_command_zero = codes == [0; 3];
            break;
        }
    }
    let _ = out.push(Outbound::Snapshot(Snapshot {
        cycle,
        ..Snapshot::default()
    }));
    let (system_allocator_calls, pool_allocations) = allocs.since_warm_up();
    let (project_allocations, measured_cycles) = match allocs.from {
        Some((start, _, _, from_cycle)) => (
            thread_allocations() - start - allocs.ipc,
            cycle - from_cycle,
        ),
        None => (0, 0),
    };
    Ok(RtSummary {
        cycles: cycle,
        project_allocations,
        ipc_allocations: allocs.ipc,
        system_allocator_calls,
        pool_allocations,
        measured_cycles,
        overruns: st.overruns,
        stale_samples: st.stale,
        timing,
        final_command_zero,
    })
}

/// Every 20 cycles, and at once when the mode or the fault bits change: a status asked
/// for just after a fault shows it even when each cycle waits 50 ms for a dead plant.
fn snapshot_due(cycle: u64, st: &State, last: &mut (Mode, u32)) -> bool {
    let now = (st.mode, st.fault_bits);
    let changed = now != *last;
    *last = now;
    changed || cycle.is_multiple_of(20)
}

fn fault_bit(fault: &SafetyFault) -> u32 {
    match fault {
        SafetyFault::NonFinite => fault_bits::NON_FINITE,
        SafetyFault::TorqueBudget { .. } => fault_bits::TORQUE_BUDGET,
        SafetyFault::Force { .. } => fault_bits::FORCE,
        SafetyFault::Workspace { .. } => fault_bits::WORKSPACE,
        SafetyFault::Speed { .. } => fault_bits::SPEED,
        SafetyFault::LearnedForce { .. } => fault_bits::LEARNED_FORCE,
    }
}

/// Queues one cycle's record for the service thread's histograms; a full queue counts it
/// as dropped (the loop never waits).
fn push_record(q: &mut rtrb::Producer<CycleRecord>, mut record: CycleRecord, dropped: &mut u64) {
    record.dropped_total = *dropped;
    if q.push(record).is_err() {
        *dropped += 1;
    }
}

/// Publishes a command, then wakes the plant for it.
fn send(
    dac: &iceoryx2::port::publisher::Publisher<services::Ipc, DacCommand, ()>,
    wake: &Waker,
    answers_seq: u64,
    codes: &[i32; 3],
    flags: u32,
) -> Result<(), BoxError> {
    dac.send_copy(DacCommand {
        protocol_version: PROTOCOL_VERSION,
        flags,
        answers_seq,
        daemon_time_ns: now_ns() as u64,
        dac: *codes,
        reserved: 0,
    })?;
    wake.wake()
}

fn status_bits(c: &GitImpedanceController, cfg: &RtConfig) -> u32 {
    let mut f = 0;
    if c.phri_enabled() {
        f |= status_flags::PHRI_ENABLED;
    }
    if c.learner().is_enabled() {
        f |= status_flags::LEARNING_ENABLED;
    }
    if cfg.lockstep() {
        f |= status_flags::LOCKSTEP;
    }
    if cfg.sched_fifo {
        f |= status_flags::SCHED_FIFO;
    }
    f
}

fn snapshot(
    c: &GitImpedanceController,
    st: &State,
    cycle: u64,
    flags: u32,
    o: &steady_control::ControlOutput,
) -> Snapshot {
    let gains = c.config().gains;
    let git = c.config().git;
    Snapshot {
        protocol_version: PROTOCOL_VERSION,
        mode: st.mode as u32,
        flags,
        fault_bits: st.fault_bits,
        cycle,
        overruns: st.overruns,
        stale_samples: st.stale,
        rejected_messages: st.rejected,
        last_sample_cycle: st.last_sample_cycle,
        fault_cycle: st.fault_cycle,
        fault_reason: st.fault_reason,
        plant_restarts: st.plant_restarts,
        x_m: o.x_m.into(),
        x_d_m: o.desired.x_m.into(),
        set_point_m: c.hold_point_m().copied().unwrap_or(st.set_point_m).into(),
        learned_force_n: (*c.learned_force_n()).into(),
        payload_estimate_kg: c.payload_estimate_kg(),
        stiffness_n_per_m: gains.stiffness_n_per_m().x,
        damping_n_s_per_m: gains.damping_n_s_per_m().x,
        eta: git.eta(),
        gamma: git.gamma(),
        t_it_s: git.t_it_s(),
        // Percentiles are read off the service thread's histograms: scanning a histogram
        // here would cost this thread hundreds of microseconds every few cycles.
        ..Snapshot::default()
    }
}

/// Applies a validated command at a cycle boundary. Mode checks live here, where the
/// mode is known; the reasons are static so nothing is formatted on this thread.
fn apply(
    c: &mut GitImpedanceController,
    st: &mut State,
    command: Command,
) -> Result<(), &'static str> {
    let in_fault = st.mode == Mode::Fault;
    match command {
        Command::Status => Ok(()),
        Command::ResetFault => {
            if !in_fault {
                return Err("there is no fault to reset");
            }
            st.fault_bits = 0;
            st.fault_cycle = 0;
            st.fault_reason = Reason::default();
            st.reset_monitor = true;
            st.mode = Mode::Starting;
            c.re_anchor();
            c.hold();
            Ok(())
        }
        _ if in_fault => Err("a fault is latched: reset it first"),
        _ if st.mode == Mode::ShuttingDown => Err("the daemon is shutting down"),
        Command::PhriOn => {
            c.set_phri_enabled(true);
            Ok(())
        }
        Command::PhriOff => {
            if !c.phri_enabled() {
                return Err("pHRI is already off");
            }
            c.set_phri_enabled(false);
            Ok(())
        }
        Command::Hold => {
            c.hold();
            Ok(())
        }
        Command::SetPoint { target_m, over_s } => {
            if c.phri_enabled() {
                return Err("pHRI is on: switch it off before moving the set-point");
            }
            let from = c.hold_point_m().copied().unwrap_or(st.set_point_m);
            let reference = if over_s > 0.0 {
                match Transition::new(from, target_m, over_s) {
                    Ok(t) => StandardReference::Transition(t),
                    Err(_) => return Err("invalid transition"),
                }
            } else {
                StandardReference::SetPoint(SetPoint(target_m))
            };
            c.set_reference(reference);
            st.set_point_m = target_m;
            Ok(())
        }
        Command::Track(square) => {
            if c.phri_enabled() {
                return Err("pHRI is on: switch it off before tracking");
            }
            c.set_reference(StandardReference::ConcaveSquare(square));
            Ok(())
        }
        Command::LearnOn => {
            c.learner_mut().set_enabled(true);
            Ok(())
        }
        Command::LearnOff => {
            c.learner_mut().set_enabled(false);
            Ok(())
        }
        Command::LearnReset => {
            c.learner_mut().reset();
            Ok(())
        }
        Command::LearnLoad(u) => c
            .learner_mut()
            .set_learned_force_n(u)
            .map_err(|_| "learned force exceeds its bound"),
        Command::SetGains { gains, git } => {
            // The learning parameters can still be refused (T_it); the gains cannot.
            c.set_git_config(git)
                .map_err(|_| "t_it is not a whole number of periods")?;
            c.set_gains(gains);
            Ok(())
        }
    }
}
