//! The RT thread: pinned, SCHED_FIFO when permitted. Each cycle is
//! pace -> receive -> cycle -> send: wait for the plant's sample (sample_source), take
//! one pending command, run the pure control cycle, publish its command and wake the
//! plant. It allocates nothing of its own after start-up (iceoryx2's per-publish block
//! comes from the RT pool), takes no lock and logs nothing; commands arrive and state
//! leaves through wait-free SPSC queues (outlets).

mod alloc_account;
mod outlets;

use crate::command::Envelope;
use crate::error::{ConfigError, DaemonError};
use crate::sample_source::{SampleSource, Sync, Wake};
use crate::snapshot::Outbound;
use alloc_account::AllocAccount;
use outlets::{Outlets, Seen};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_control::cycle::{Actuation, ControlCycle, CycleConfig, CycleInput, CycleOutput};
use steady_ipc::iceoryx2::port::publisher::Publisher;
use steady_ipc::iceoryx2::prelude::Node;
use steady_ipc::services::{self, Ipc};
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

pub fn run(cfg: RtConfig, queues: Queues, stop: Arc<AtomicBool>) -> Result<RtSummary, DaemonError> {
    let period_ns = steady_model::Period::from_s(cfg.cycle.controller.period_s)
        .map_err(ConfigError::from)?
        .ns();
    // From here on this thread's blocks come from the fixed pool, the ports' own included:
    // a port's connection state is freed on this thread when a plant goes, and a block
    // the system allocated would then be a call into it (a 40 s soak with the pool started
    // after the set-up counted one).
    crate::alloc_count::use_rt_pool();
    let ports = Ports::open(&cfg.names, cfg.sync, period_ns)?;
    let mut rt = Loop::new(cfg, queues, ports)?;
    loop {
        let wake = rt.pace()?;
        let received_ns = now_ns();
        let (envelope, sample) = rt.receive(&wake);
        let output = rt.cycle.step(&CycleInput {
            now_ns: wake.wake_ns,
            sample: sample.as_ref().map(crate::wire::plant_sample),
            command: envelope.map(|e| e.command),
            stop: stop.load(Ordering::Relaxed),
        });
        let step_ns = now_ns() - received_ns;
        rt.send(output.actuation)?;
        let compute_ns = if output.record.stale {
            0
        } else {
            now_ns() - received_ns
        };
        rt.account(&wake, &output, envelope, compute_ns, step_ns);
        if output.finished {
            let final_zero = output.actuation.is_some_and(|a| a.dac_codes == [0; 3]);
            return Ok(rt.finish(final_zero));
        }
    }
}

/// The loop's ports, made on the thread that uses them (ipc::Service ports are not Send).
/// The plant's services live in the loop's own root, which no client can open.
struct Ports {
    source: SampleSource,
    dac: Publisher<Ipc, DacCommand, ()>,
    dac_wake: Waker,
    /// Wakes the link thread after a cycle that answered a command.
    replied_wake: Waker,
    /// Last: dropped after its ports.
    _node: Node<Ipc>,
}

impl Ports {
    fn open(names: &ServiceNames, sync: Sync, period_ns: i64) -> Result<Self, DaemonError> {
        let node = services::rt_node("steadyd-rt")?;
        let source = SampleSource::new(
            services::subscriber(&services::encoder(&node, names)?, 4)?,
            WakeListener::new(&node, &names.encoder)?,
            sync,
            period_ns,
        )?;
        Ok(Self {
            source,
            dac: services::publisher(&services::dac(&node, names)?)?,
            dac_wake: Waker::new(&node, &names.dac)?,
            replied_wake: Waker::new(&node, &steady_ipc::link::LinkNames::new(names).replied)?,
            _node: node,
        })
    }
}

/// What the loop carries from one cycle to the next.
struct Loop {
    ports: Ports,
    cycle: ControlCycle,
    commands: rtrb::Consumer<Envelope>,
    calibrations: rtrb::Consumer<(u64, Calibration)>,
    outlets: Outlets,
    /// `status_flags` the daemon adds to every snapshot.
    flags: u32,
    session_id: u64,
    timing: LoopTiming,
    allocs: AllocAccount,
    overruns: u64,
    /// The newest calibration the plant published, checked.
    offered: Option<(u64, Calibration)>,
    /// A sample kept until its calibration comes (`adopt`).
    deferred: Option<EncoderSample>,
}

impl Loop {
    fn new(cfg: RtConfig, queues: Queues, ports: Ports) -> Result<Self, DaemonError> {
        let Queues {
            commands,
            calibrations,
            out,
            replies,
            timings,
            blackbox,
        } = queues;
        let mut flags = 0;
        if cfg.sched_fifo {
            flags |= status_flags::SCHED_FIFO;
        }
        if cfg.memory_locked {
            flags |= status_flags::MEMORY_LOCKED;
        }
        Ok(Self {
            ports,
            cycle: ControlCycle::new(cfg.cycle)?,
            commands,
            calibrations,
            outlets: Outlets::new(out, replies, timings, blackbox, cfg.telemetry_every),
            flags,
            session_id: cfg.session_id,
            timing: LoopTiming::default(),
            allocs: AllocAccount::default(),
            overruns: 0,
            offered: None,
            deferred: None,
        })
    }

    /// Waits for this cycle's start: the plant's sample, or its deadline.
    fn pace(&mut self) -> Result<Wake, IpcError> {
        self.allocs.tick(self.cycle.status().cycles);
        let wake = self.allocs.ipc(|| self.ports.source.wait_for_cycle())?;
        self.overruns += wake.missed;
        Ok(wake)
    }

    /// One pending command, the newest calibration offered, and the sample to read.
    fn receive(&mut self, wake: &Wake) -> (Option<Envelope>, Option<EncoderSample>) {
        let envelope = self.commands.pop().ok();
        while let Ok(c) = self.calibrations.pop() {
            self.offered = Some(c);
        }
        let sample = adopt(
            &mut self.cycle,
            wake.sample,
            &mut self.deferred,
            self.offered,
        );
        (envelope, sample)
    }

    /// Publishes the cycle's command, if it has one, and wakes the plant for it.
    fn send(&mut self, actuation: Option<Actuation>) -> Result<(), IpcError> {
        let Some(a) = actuation else {
            return Ok(());
        };
        let flags = if a.last {
            dac_flags::FINAL
        } else if a.driving {
            dac_flags::ENABLE | dac_flags::DRIVING
        } else {
            dac_flags::ENABLE
        };
        let (ports, session_id) = (&self.ports, self.session_id);
        self.allocs.ipc(|| {
            ports
                .dac
                .send_copy(DacCommand {
                    protocol_version: PROTOCOL_VERSION,
                    flags,
                    answers_seq: a.answers_seq,
                    daemon_time_ns: now_ns() as u64,
                    dac: a.dac_codes,
                    reserved: 0,
                    session_id,
                })
                .map_err(IpcError::sending("a DAC command"))?;
            ports.dac_wake.wake()
        })
    }

    /// The cycle's timings into the run's histograms, and its results onto the queues.
    fn account(
        &mut self,
        wake: &Wake,
        output: &CycleOutput,
        envelope: Option<Envelope>,
        compute_ns: i64,
        step_ns: i64,
    ) {
        record_timing(&mut self.timing, wake, &output.record, compute_ns, step_ns);
        if let (Some(e), Some(result)) = (envelope, output.reply) {
            self.outlets.reply(e.id, result, output.record.cycle);
        }
        let seen = Seen {
            wake,
            compute_ns,
            step_ns,
            flags: self.flags,
            overruns: self.overruns,
            rejected: self.ports.source.rejected,
            allocations: self.allocs.since_warm_up(),
        };
        self.outlets
            .cycle(&self.cycle, output, &seen, envelope.is_some());
        if envelope.is_some() {
            // One notify in a cycle that took a command, so its client is answered now
            // rather than at the link thread's next pass; undelivered, it is that pass.
            let wake = &self.ports.replied_wake;
            let _ = self.allocs.ipc(|| wake.wake());
        }
    }

    /// The loop's last word on the queues, and the run's summary.
    fn finish(mut self, final_command_zero: bool) -> RtSummary {
        let cycles = self.cycle.status().cycles;
        self.outlets.finish(cycles);
        let (system_allocator_calls, pool_allocations) = self.allocs.since_warm_up();
        let (project_allocations, measured_cycles) = self.allocs.project(cycles);
        RtSummary {
            cycles,
            project_allocations,
            ipc_allocations: self.allocs.ipc,
            system_allocator_calls,
            pool_allocations,
            measured_cycles,
            overruns: self.overruns,
            stale_samples: self.cycle.status().stale_cycles,
            timing: self.timing,
            final_command_zero,
        }
    }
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
    wake: &Wake,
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
