//! The RT thread: pinned, SCHED_FIFO when permitted. Each cycle is
//! pace -> receive -> cycle -> send: wait for the plant's sample (sample_source), take
//! one pending command, run the pure control cycle, publish its command and wake the
//! plant. It allocates nothing of its own after start-up (iceoryx2's per-publish block
//! comes from the RT pool), takes no lock and logs nothing; commands arrive and state
//! leaves through wait-free SPSC queues (outlets).

mod alloc_account;
mod outlets;

use crate::command::Envelope;
use crate::sample_source::{SampleSource, Sync};
use crate::snapshot::Outbound;
use alloc_account::AllocAccount;
use outlets::{Outlets, Seen};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_control::cycle::{ControlCycle, CycleConfig, CycleInput};
use steady_ipc::services::{self, BoxError};
use steady_ipc::timing::{self as timing_hist, CycleRecord, LoopTiming};
use steady_ipc::wakeup::{WakeListener, Waker};
use steady_ipc::*;
use steady_model::Calibration;
use steady_rt::now_ns;

pub struct RtConfig {
    pub cycle: CycleConfig,
    pub names: ServiceNames,
    /// What starts each cycle: the plant's sample (event), a timer locked to it (phase),
    /// or the answer to the last command (lockstep).
    pub sync: Sync,
    pub telemetry_every: u32,
    pub sched_fifo: bool,
    /// mlockall was granted.
    pub memory_locked: bool,
    /// This daemon's session, in every command it sends (nonzero).
    pub session_id: u64,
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

/// The queues between this thread and the service thread.
pub struct Queues {
    pub commands: rtrb::Consumer<Envelope>,
    /// The plant's calibrations as it publishes them, checked: (fingerprint, calibration).
    pub calibrations: rtrb::Consumer<(u64, Calibration)>,
    pub out: rtrb::Producer<Outbound>,
    /// The cycle's answer to each command taken: as long as the command queue, never full.
    pub replies: rtrb::Producer<crate::command::Reply>,
    pub timings: rtrb::Producer<CycleRecord>,
    pub blackbox: rtrb::Producer<Telemetry>,
}

pub fn run(cfg: RtConfig, queues: Queues, stop: Arc<AtomicBool>) -> Result<RtSummary, BoxError> {
    let period_ns = steady_model::Period::from_s(cfg.cycle.controller.period_s)?.ns();
    // From here on this thread's blocks come from the fixed pool, the ports' own included:
    // a port's connection state is freed on this thread when a plant goes, and a block
    // the system allocated would then be a call into it (a 40 s soak with the pool started
    // after the set-up counted one).
    crate::alloc_count::use_rt_pool();
    // Ports are created on the thread that uses them (ipc::Service ports are not Send).
    // The plant's services live in the loop's own root, which no client can open.
    let node = services::rt_node("steadyd-rt")?;
    let mut source = SampleSource::new(
        services::subscriber(&services::encoder(&node, &cfg.names)?, 4)?,
        WakeListener::new(&node, &cfg.names.encoder)?,
        cfg.sync,
        period_ns,
    )?;
    let dac = services::publisher(&services::dac(&node, &cfg.names)?)?;
    let dac_wake = Waker::new(&node, &cfg.names.dac)?;
    let mut cycle = ControlCycle::new(cfg.cycle)?;
    let Queues {
        mut commands,
        mut calibrations,
        out,
        replies,
        timings,
        blackbox,
    } = queues;
    let mut outlets = Outlets::new(out, replies, timings, blackbox, cfg.telemetry_every);
    let daemon_flags = if cfg.sched_fifo {
        status_flags::SCHED_FIFO
    } else {
        0
    } | if cfg.memory_locked {
        status_flags::MEMORY_LOCKED
    } else {
        0
    };
    let mut timing = LoopTiming::default();
    let mut allocs = AllocAccount::default();
    let mut overruns = 0u64;
    let mut offered: Option<(u64, Calibration)> = None;
    let mut deferred: Option<EncoderSample> = None;
    let final_command_zero;

    loop {
        allocs.tick(cycle.status().cycles);
        // Pace and receive.
        let wake = allocs.ipc(|| source.wait_for_cycle())?;
        let received_ns = now_ns();
        overruns += wake.missed;
        let envelope = commands.pop().ok();
        while let Ok(c) = calibrations.pop() {
            offered = Some(c);
        }
        let sample = adopt(&mut cycle, wake.sample, &mut deferred, offered);
        // The pure cycle.
        let output = cycle.step(&CycleInput {
            now_ns: wake.wake_ns,
            sample: sample.as_ref().map(crate::wire::plant_sample),
            command: envelope.map(|e| e.command),
            stop: stop.load(Ordering::Relaxed),
        });
        let step_ns = now_ns() - received_ns;
        // Send.
        if let Some(a) = output.actuation {
            let flags = if a.last {
                dac_flags::FINAL
            } else if a.driving {
                dac_flags::ENABLE | dac_flags::DRIVING
            } else {
                dac_flags::ENABLE
            };
            let session = cfg.session_id;
            allocs.ipc(|| send(&dac, &dac_wake, session, a.answers_seq, &a.dac_codes, flags))?;
        }
        let compute_ns = if output.record.stale {
            0
        } else {
            now_ns() - received_ns
        };

        record_timing(&mut timing, &wake, &output.record, compute_ns, step_ns);
        if let (Some(e), Some(result)) = (envelope, output.reply) {
            outlets.reply(e.id, result, output.record.cycle);
        }
        outlets.cycle(
            &cycle,
            &output,
            &Seen {
                wake: &wake,
                compute_ns,
                step_ns,
                flags: daemon_flags,
                overruns,
                rejected: source.rejected,
                allocations: allocs.since_warm_up(),
            },
            envelope.is_some(),
        );
        if output.finished {
            final_command_zero = output.actuation.is_some_and(|a| a.dac_codes == [0; 3]);
            break;
        }
    }
    let cycles = cycle.status().cycles;
    outlets.finish(cycles);
    let (system_allocator_calls, pool_allocations) = allocs.since_warm_up();
    let (project_allocations, measured_cycles) = allocs.project(cycles);
    Ok(RtSummary {
        cycles,
        project_allocations,
        ipc_allocations: allocs.ipc,
        system_allocator_calls,
        pool_allocations,
        measured_cycles,
        overruns,
        stale_samples: cycle.status().stale_cycles,
        timing,
        final_command_zero,
    })
}

/// The sample this cycle reads. One in a calibration not yet adopted is read with the
/// calibration its plant published, if that has come (the cycle takes it only while the
/// arm is not driven). If it has not, the cycle still sees the sample (it counts it and
/// says why it waits, or faults if driving), and a not-driven loop keeps it: a lockstep
/// plant sends its sample once and waits for the answer, so the sample is read once its
/// PlantInfo reaches this thread.
fn adopt(
    cycle: &mut ControlCycle,
    received: Option<EncoderSample>,
    deferred: &mut Option<EncoderSample>,
    offered: Option<(u64, Calibration)>,
) -> Option<EncoderSample> {
    let matching = |s: &EncoderSample| offered.filter(|(id, _)| *id == s.calibration_id);
    if let Some(s) = received {
        *deferred = None;
        if s.calibration_id != cycle.calibration().1 {
            match matching(&s) {
                Some((id, calibration)) => {
                    cycle.offer_calibration(id, calibration);
                }
                None if !cycle.driving() => *deferred = Some(s),
                None => {}
            }
        }
        return Some(s);
    }
    let (s, (id, calibration)) = deferred.and_then(|s| matching(&s).map(|o| (s, o)))?;
    *deferred = None;
    cycle.offer_calibration(id, calibration);
    Some(s)
}

/// The run's own histograms, for the summary line at exit.
fn record_timing(
    t: &mut LoopTiming,
    wake: &crate::sample_source::Wake,
    r: &steady_control::cycle::Record,
    compute_ns: i64,
    step_ns: i64,
) {
    if wake.latency_ns != 0 {
        timing_hist::record(&mut t.wake_latency, wake.latency_ns);
    }
    if wake.period_ns != 0 {
        timing_hist::record(&mut t.period, wake.period_ns);
    }
    if r.sensor_to_actuator_ns > 0 {
        timing_hist::record(&mut t.sensor_to_actuator, r.sensor_to_actuator_ns);
    }
    if !r.stale {
        timing_hist::record(&mut t.compute, compute_ns);
        timing_hist::record(&mut t.step, step_ns);
    }
}

/// Publishes a command, then wakes the plant for it.
fn send(
    dac: &iceoryx2::port::publisher::Publisher<services::Ipc, DacCommand, ()>,
    wake: &Waker,
    session_id: u64,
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
        session_id,
    })?;
    wake.wake()
}
