//! The plant process loop: the loop's one clock. At start it publishes its PlantInfo (the
//! calibration its counts and codes are in). Each period it publishes an encoder sample
//! and wakes the daemon; it applies the command answering sample k the moment it comes
//! (before it takes sample k+1), serves simulation events, and zeroes the output when
//! commands stop (the plant watchdog). Each cycle's timing goes to the stats thread
//! through a wait-free queue.

use crate::backend::{Backend, RequestError};
use crate::error::PlantError;
use crate::gate::{Admitted, CommandGate};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_ipc::IpcError;
use steady_ipc::iceoryx2::port::update_connections::UpdateConnections;
use steady_ipc::services;
use steady_ipc::timing::CycleRecord;
use steady_ipc::wakeup::{WakeListener, Waker};
use steady_ipc::*;
use steady_rt::{Pacer, now_ns};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Integrate exactly one period per DAC command: deterministic.
    Lockstep,
    /// Integrate on the wall clock with a zero-order hold on the last command.
    Free,
}

pub struct PlantConfig {
    pub clock: Clock,
    pub period_s: f64,
    pub watchdog_ns: i64,
    pub names: ServiceNames,
    /// Pin the loop to this core.
    pub core: Option<usize>,
    /// Run the loop SCHED_FIFO at this priority, with memory locked.
    pub priority: Option<i32>,
    /// Hold /dev/cpu_dma_latency at this bound while running (None: do not).
    pub cpu_dma_latency_us: Option<u32>,
    /// Strict: a refused SCHED_FIFO or mlockall ends the plant; general: one line each.
    pub profile: steady_rt::TimingProfile,
    /// Where `steadyctl stats --plant --hdr NAME` has the histogram log written.
    pub hdr_dir: steady_ipc::files::OutputDir,
}

#[derive(Default)]
struct Counters {
    samples: u64,
    commands: u64,
    watchdog_trips: u64,
    rejected: u64,
}

/// When the plant read its recent samples, by seq, to time the answers to them: 256
/// periods, longer than any stale timeout, so a late answer is timed, not lost.
struct PublishTimes([(u64, i64); PUBLISH_TIMES]);

const PUBLISH_TIMES: usize = 256;

impl Default for PublishTimes {
    fn default() -> Self {
        Self([(0, 0); PUBLISH_TIMES])
    }
}

impl PublishTimes {
    fn insert(&mut self, seq: u64, t_ns: i64) {
        self.0[(seq % PUBLISH_TIMES as u64) as usize] = (seq, t_ns);
    }

    fn get(&self, seq: u64) -> Option<i64> {
        let (s, t) = self.0[(seq % PUBLISH_TIMES as u64) as usize];
        (s == seq && seq != 0).then_some(t)
    }
}

/// Lockstep republishes its current sample at this interval while it waits, so a daemon
/// that starts later still finds it.
const REPUBLISH_NS: i64 = 10_000_000;

pub fn run(
    mut backend: Box<dyn Backend>,
    cfg: &PlantConfig,
    stop: Arc<AtomicBool>,
) -> Result<(), PlantError> {
    let (mut records, records_rx) = rtrb::RingBuffer::new(crate::stats_service::QUEUE_RECORDS);
    let stats_thread = crate::stats_service::spawn(
        &cfg.names,
        records_rx,
        Arc::clone(&stop),
        cfg.core,
        cfg.hdr_dir.clone(),
    )
    .map_err(PlantError::StatsThread)?;
    // After the spawn, so the stats thread inherits neither the core nor the priority.
    if let Err(refused) = make_real_time(cfg) {
        stop.store(true, Ordering::Relaxed);
        let _ = stats_thread.join();
        return Err(refused.into());
    }
    let pm_qos = cfg.cpu_dma_latency_us.and_then(|us| {
        steady_rt::hold_cpu_dma_latency(us)
            .map_err(|e| eprintln!("steady-plant: PM QoS refused: {e}"))
            .ok()
    });
    let result = run_loop(backend.as_mut(), cfg, &stop, &mut records);
    drop(pm_qos);
    stop.store(true, Ordering::Relaxed);
    let stats_result = stats_thread.join().map_err(|_| PlantError::StatsPanicked)?;
    backend.write_dac(&[0; 3]);
    result?;
    stats_result?;
    Ok(())
}

/// Under the general profile each refusal is one line and the loop runs on without it;
/// under the strict one a refused SCHED_FIFO or mlockall is an error.
fn make_real_time(cfg: &PlantConfig) -> Result<(), steady_rt::RightRefused> {
    if let Some(core) = cfg.core
        && !steady_rt::pin_to_core(core)
    {
        eprintln!("steady-plant: could not pin to core {core}; running unpinned");
    }
    if let Some(priority) = cfg.priority {
        let demand = |right: &str, fallback: &str, result| {
            steady_rt::demand_right(cfg.profile, "steady-plant", right, fallback, result)
        };
        demand("mlockall", "memory is not locked", steady_rt::lock_memory())?;
        demand(
            &format!("SCHED_FIFO {priority}"),
            "running SCHED_OTHER",
            steady_rt::set_fifo_priority(priority),
        )?;
    }
    Ok(())
}

/// The loop's ports and counters.
struct Io<'a> {
    backend: &'a mut dyn Backend,
    /// PlantInfo, sent once; its history reaches later subscribers through
    /// `update_connections`, every period.
    info: iceoryx2::port::publisher::Publisher<services::Ipc, PlantInfo, ()>,
    info_failed: bool,
    /// The backend calibration's fingerprint, in every sample.
    calibration_id: u64,
    period_ns: i64,
    encoder: iceoryx2::port::publisher::Publisher<services::Ipc, EncoderSample, ()>,
    encoder_wake: Waker,
    dac: iceoryx2::port::subscriber::Subscriber<services::Ipc, DacCommand, ()>,
    dac_wake: WakeListener,
    server: iceoryx2::port::server::Server<services::Ipc, PlantRequest, (), PlantStatus, ()>,
    counts: Counters,
    clock: Clock,
    seq: u64,
    plant_time_ns: i64,
    /// The last command applied: its answers_seq and its sensor-to-actuator time.
    applied: u64,
    applied_latency_ns: i64,
    last_command_ns: i64,
    /// The plant watchdog zeroed the output and no command came since.
    tripped: bool,
    /// The output holds a command with a joint at the DAC's full scale.
    saturated: bool,
    published: PublishTimes,
    last_publish_ns: i64,
    /// The newest sample published (0: none): a command answering a later one is refused.
    last_sent_seq: u64,
    gate: CommandGate,
}

impl<'a> Io<'a> {
    /// The plant's ports under `cfg.names`, for `backend`: the loop's on `node` (the
    /// loop's root), the clients' server on `clients`.
    fn open(
        node: &iceoryx2::prelude::Node<services::Ipc>,
        clients: &iceoryx2::prelude::Node<services::Ipc>,
        backend: &'a mut dyn Backend,
        cfg: &PlantConfig,
    ) -> Result<Self, PlantError> {
        Ok(Io {
            info: services::publisher(&services::plant_info(node, &cfg.names)?)?,
            info_failed: false,
            calibration_id: backend.calibration().fingerprint(),
            period_ns: steady_model::Period::from_s(cfg.period_s)?.ns(),
            encoder: services::publisher(&services::encoder(node, &cfg.names)?)?,
            encoder_wake: Waker::new(node, &cfg.names.encoder)?,
            dac: services::subscriber(&services::dac(node, &cfg.names)?, 4)?,
            dac_wake: WakeListener::new(node, &cfg.names.dac)?,
            server: services::server(&services::plant_command(clients, &cfg.names)?)?,
            backend,
            counts: Counters::default(),
            clock: cfg.clock,
            seq: 1,
            plant_time_ns: 0,
            applied: 0,
            applied_latency_ns: 0,
            last_command_ns: now_ns(),
            tripped: false,
            saturated: false,
            published: PublishTimes::default(),
            last_publish_ns: 0,
            last_sent_seq: 0,
            gate: CommandGate::default(),
        })
    }

    fn backend_code(&self) -> u32 {
        if self.backend.is_simulated() {
            plant_backend::SIMULATION
        } else {
            plant_backend::HARDWARE
        }
    }

    fn clock_code(&self) -> u32 {
        match self.clock {
            Clock::Lockstep => plant_clock::LOCKSTEP,
            Clock::Free => plant_clock::FREE,
        }
    }

    /// Publishes the PlantInfo, once, before the first sample; refused if a receiver
    /// would refuse it.
    fn announce(&mut self) -> Result<(), PlantError> {
        let period_ns = u64::try_from(self.period_ns)
            .ok()
            .filter(|p| *p > 0)
            .ok_or(PlantError::Period(self.period_ns))?;
        let info = PlantInfo::from_calibration(
            self.backend.calibration(),
            self.backend_code(),
            self.clock_code(),
            period_ns,
        );
        info.calibration()?;
        self.info
            .send_copy(info)
            .map_err(IpcError::sending("the plant's PlantInfo"))?;
        Ok(())
    }

    /// Hands the PlantInfo to subscribers that came since the last call (iceoryx2
    /// delivers history when the publisher updates its connections). A subscriber it
    /// cannot reach is said once and the loop runs on: samples do not depend on it.
    fn deliver_info(&mut self) {
        if let Err(e) = self.info.update_connections()
            && !self.info_failed
        {
            self.info_failed = true;
            eprintln!("steady-plant: PlantInfo not delivered to a new subscriber: {e}");
        }
    }

    fn status_bits(&self) -> u32 {
        PlantFlags {
            lockstep: self.clock == Clock::Lockstep,
            simulated: self.backend.is_simulated(),
            watchdog_tripped: self.tripped,
            dac_saturated: self.saturated,
            driven: self.gate.session_id() != 0,
        }
        .bits()
    }

    /// One period of the arm, for both clocks: the board read (hardware), the arm advanced
    /// over the period if it `moves`, the period counted and its sample published. A free
    /// plant's sample is read at the tick; a lockstep simulation's reading is its state
    /// after the step. The time the step took.
    fn tick(&mut self, period_s: f64, moves: bool) -> Result<i64, PlantError> {
        let step_start = now_ns();
        self.backend.poll()?;
        if moves {
            self.backend.advance(period_s)?;
        }
        let step_end = now_ns();
        self.plant_time_ns += self.period_ns;
        self.seq += 1;
        self.publish(match self.clock {
            Clock::Free => step_start,
            Clock::Lockstep => step_end,
        })?;
        Ok(step_end - step_start)
    }

    /// Publishes the current counts as sample `seq`, read at `t` (before the board was
    /// read, so sensor to actuator covers the read), and wakes the daemon for it.
    fn publish(&mut self, t: i64) -> Result<(), IpcError> {
        self.encoder
            .send_copy(EncoderSample {
                protocol_version: PROTOCOL_VERSION,
                status: self.status_bits(),
                seq: self.seq,
                applied_command_seq: self.applied,
                plant_time_ns: self.plant_time_ns as u64,
                counts: self.backend.read_counts(),
                publish_time_ns: t as u64,
                command_latency_ns: self.applied_latency_ns,
                calibration_id: self.calibration_id,
            })
            .map_err(IpcError::sending("an encoder sample"))?;
        self.encoder_wake.wake()?;
        self.counts.samples += 1;
        self.published.insert(self.seq, t);
        self.last_sent_seq = self.seq;
        self.last_publish_ns = now_ns();
        Ok(())
    }

    /// Applies the newest command the gate admits at once (one writer per plant: the
    /// bound daemon session, answering a sample sent). Returns the sensor-to-actuator time
    /// if it answers the current sample.
    fn take_command(&mut self) -> Result<Option<i64>, IpcError> {
        let mut newest: Option<(DacCommand, Admitted)> = None;
        // Silent until a command is admitted: then its session is the one driving.
        let mut silent = self.tripped;
        while let Some(sample) = self
            .dac
            .receive()
            .map_err(IpcError::receiving("a DAC command"))?
        {
            let c = *sample.payload();
            if c.protocol_version != PROTOCOL_VERSION {
                self.counts.rejected += 1;
                continue;
            }
            match self.gate.admit(&c, self.last_sent_seq, silent) {
                Ok(admitted) => {
                    newest = Some((c, admitted));
                    silent = false;
                }
                Err(_) => self.counts.rejected += 1,
            }
        }
        let Some((c, admitted)) = newest else {
            return Ok(None);
        };
        let enabled = admitted == Admitted::Apply && c.flags & dac_flags::ENABLE != 0;
        self.backend
            .write_dac(if enabled { &c.dac } else { &[0; 3] });
        if enabled && c.flags & dac_flags::DRIVING != 0 {
            self.backend.driven();
        }
        // After the write: on hardware the command has then reached the board.
        let now = now_ns();
        // At or beyond the calibration's full scale, on an enabled output: clipped.
        let max = self.backend.calibration().dac_max_code().unsigned_abs();
        self.saturated = enabled && c.dac.iter().any(|d| d.unsigned_abs() >= max);
        self.last_command_ns = now;
        self.tripped = false;
        self.counts.commands += 1;
        let latency = self.published.get(c.answers_seq).map(|t| now - t);
        if c.answers_seq != self.applied {
            self.applied = c.answers_seq;
            self.applied_latency_ns = latency.unwrap_or(0);
        }
        Ok(latency.filter(|_| c.answers_seq == self.seq))
    }

    /// Answers the clients' requests. An error a client causes (iceoryx2's receive or send
    /// failing on its connection) drops that request and is counted with the rejected
    /// messages: it never ends the loop that drives the arm.
    fn serve_requests(&mut self) {
        loop {
            let request = match self.server.receive() {
                Ok(Some(request)) => request,
                Ok(None) => break,
                Err(_) => {
                    self.counts.rejected += 1;
                    break;
                }
            };
            let r = *request.payload();
            let result = if r.protocol_version != PROTOCOL_VERSION {
                self.counts.rejected += 1;
                Err(RequestError::Protocol(r.protocol_version))
            } else {
                self.backend.event(&r)
            };
            let (code, reason) = match &result {
                Ok(()) => (RESULT_OK, Reason::default()),
                Err(e) => (RESULT_REJECTED, Reason::from_display(e)),
            };
            let q = self.backend.q_rad();
            let x = self.backend.x_m();
            let sent = request.send_copy(PlantStatus {
                protocol_version: PROTOCOL_VERSION,
                result: code,
                reason,
                backend: self.backend_code(),
                clock: self.clock_code(),
                plant_time_ns: self.plant_time_ns as u64,
                samples: self.counts.samples,
                commands: self.counts.commands,
                watchdog_trips: self.counts.watchdog_trips,
                rejected_messages: self.counts.rejected,
                payload_kg: self.backend.payload_kg(),
                q_rad: [q.x, q.y, q.z],
                x_m: [x.x, x.y, x.z],
                session_id: self.gate.session_id(),
                session_refusals: self.gate.counts.session_refusals,
                unsent_seq_refusals: self.gate.counts.unsent_seq_refusals,
            });
            if sent.is_err() {
                self.counts.rejected += 1;
            }
        }
    }

    /// Zeroes the output once no command came for `watchdog_ns`.
    fn watchdog(&mut self, now: i64, watchdog_ns: i64) {
        if !self.tripped && now - self.last_command_ns > watchdog_ns {
            self.backend.write_dac(&[0; 3]);
            self.tripped = true;
            self.saturated = false;
            self.counts.watchdog_trips += 1;
            eprintln!(
                "steady-plant: no DAC command for {} ms: output zeroed",
                watchdog_ns / 1_000_000
            );
        }
    }
}

fn run_loop(
    backend: &mut dyn Backend,
    cfg: &PlantConfig,
    stop: &AtomicBool,
    records: &mut rtrb::Producer<CycleRecord>,
) -> Result<(), PlantError> {
    // The loop's services with steadyd in the loop's own root; the clients' (payload,
    // push) in the IPC root.
    let rt_node = services::rt_node("steady-plant")?;
    let node = services::node("steady-plant-clients")?;
    let mut io = Io::open(&rt_node, &node, backend, cfg)?;
    // Before the loop: the operators' services shared with the root's group now.
    services::share_now();
    let mut records = RecordSink {
        records,
        dropped: 0,
    };
    // The calibration first: every sample after it is in it.
    io.announce()?;
    io.publish(now_ns())?;
    match cfg.clock {
        Clock::Lockstep => run_lockstep(&mut io, cfg, stop, &mut records)?,
        Clock::Free => run_free(&mut io, cfg, stop, &mut records)?,
    }
    log_stopped(&io);
    Ok(())
}

/// The cycle records for the stats thread; a full queue drops a record, counted.
struct RecordSink<'a> {
    records: &'a mut rtrb::Producer<CycleRecord>,
    dropped: u64,
}

impl RecordSink<'_> {
    fn push(&mut self, mut r: CycleRecord) {
        r.dropped_total = self.dropped;
        if self.records.push(r).is_err() {
            self.dropped += 1;
        }
    }
}

/// A step for each command: the plant waits for the daemon.
fn run_lockstep(
    io: &mut Io,
    cfg: &PlantConfig,
    stop: &AtomicBool,
    records: &mut RecordSink,
) -> Result<(), PlantError> {
    while !stop.load(Ordering::Relaxed) {
        io.serve_requests();
        io.deliver_info();
        let start = now_ns();
        if let Some(latency) = io.take_command()? {
            let step_ns = io.tick(cfg.period_s, true)?;
            records.push(CycleRecord {
                compute_ns: io.last_publish_ns - start,
                step_ns,
                sensor_to_actuator_ns: latency,
                ..CycleRecord::default()
            });
            continue;
        }
        io.watchdog(start, cfg.watchdog_ns);
        // A daemon that starts later still finds the current sample.
        if start - io.last_publish_ns > REPUBLISH_NS {
            io.publish(now_ns())?;
        }
        io.dac_wake.wait_until(start + REPUBLISH_NS)?;
    }
    Ok(())
}

/// A step on each tick of the plant's own clock, with whatever command came during it.
fn run_free(
    io: &mut Io,
    cfg: &PlantConfig,
    stop: &AtomicBool,
    records: &mut RecordSink,
) -> Result<(), PlantError> {
    let mut pacer = Pacer::starting_now(io.period_ns)?;
    while !stop.load(Ordering::Relaxed) {
        let answered = commands_until(io, pacer.deadline_ns())?;
        let tick = pacer.wait();
        io.serve_requests();
        io.deliver_info();
        io.watchdog(tick.wake_ns, cfg.watchdog_ns);
        // The command taken during the period holds over it. Until the first command
        // ever, the arm rests where it started (as a real one rests on its stop before the
        // controller is up).
        let moves = io.counts.commands > 0;
        let step_ns = io.tick(cfg.period_s, moves)?;
        records.push(CycleRecord {
            wake_latency_ns: tick.latency_ns,
            compute_ns: io.last_publish_ns - tick.wake_ns,
            step_ns,
            sensor_to_actuator_ns: answered.unwrap_or(0),
            period_ns: tick.period_ns,
            missed_cycles: tick.skipped,
            stale: answered.is_none(),
            ..CycleRecord::default()
        });
    }
    Ok(())
}

/// Until the tick: the command answering this sample, applied as it comes; its latency.
fn commands_until(io: &mut Io, deadline_ns: i64) -> Result<Option<i64>, PlantError> {
    let mut answered = None;
    loop {
        let woken = io.dac_wake.wait_until(deadline_ns)?;
        if let Some(latency) = io.take_command()? {
            answered = Some(latency);
        }
        // Wake-ups with nothing new (another notifier) never hold up the tick.
        if !woken || answered.is_some() || now_ns() >= deadline_ns {
            return Ok(answered);
        }
    }
}

fn log_stopped(io: &Io) {
    let (c, g) = (&io.counts, &io.gate.counts);
    eprintln!(
        "steady-plant: stopped; {} samples, {} commands, {} watchdog trips, {} rejected messages ({} for their session, {} answering a sample never sent)",
        c.samples,
        c.commands,
        c.watchdog_trips,
        c.rejected,
        g.session_refusals,
        g.unsent_seq_refusals
    );
}

#[cfg(test)]
mod tests;
