//! The plant process loop: the loop's one clock. Each period it publishes an encoder sample
//! and wakes the daemon; it applies the command answering sample k the moment it comes
//! (before it takes sample k+1), serves simulation events, and zeroes the output when
//! commands stop (the plant watchdog). Each cycle's timing goes to the stats thread
//! through a wait-free queue.

use crate::backend::Backend;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_ipc::services::{self, BoxError};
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
) -> Result<(), BoxError> {
    let (mut records, records_rx) = rtrb::RingBuffer::new(crate::stats_service::QUEUE_RECORDS);
    let stats_thread =
        crate::stats_service::spawn(&cfg.names, records_rx, Arc::clone(&stop), cfg.core)?;
    // After the spawn, so the stats thread inherits neither the core nor the priority.
    make_real_time(cfg);
    let pm_qos = cfg.cpu_dma_latency_us.and_then(|us| {
        steady_rt::hold_cpu_dma_latency(us)
            .map_err(|e| eprintln!("steady-plant: PM QoS refused: {e}"))
            .ok()
    });
    let result = run_loop(backend.as_mut(), cfg, &stop, &mut records);
    drop(pm_qos);
    stop.store(true, Ordering::Relaxed);
    let stats_result = stats_thread
        .join()
        .map_err(|_| "the stats thread panicked".to_string())?;
    backend.write_dac(&[0; 3]);
    result?;
    stats_result?;
    Ok(())
}

/// Each refusal is one line and the loop runs on without it.
fn make_real_time(cfg: &PlantConfig) {
    if let Some(core) = cfg.core
        && !steady_rt::pin_to_core(core)
    {
        eprintln!("steady-plant: could not pin to core {core}; running unpinned");
    }
    if let Some(priority) = cfg.priority {
        if let Err(e) = steady_rt::lock_memory() {
            eprintln!("steady-plant: mlockall refused ({e}); memory is not locked");
        }
        if let Err(e) = steady_rt::set_fifo_priority(priority) {
            eprintln!("steady-plant: SCHED_FIFO {priority} refused ({e}); running SCHED_OTHER");
        }
    }
}

/// The loop's ports and counters.
struct Io<'a> {
    backend: &'a mut dyn Backend,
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
    tripped: bool,
    saturated: bool,
    published: PublishTimes,
    last_publish_ns: i64,
}

impl Io<'_> {
    fn status_bits(&self) -> u32 {
        let mut bits = 0;
        if self.clock == Clock::Lockstep {
            bits |= encoder_status::LOCKSTEP;
        }
        if self.backend.is_simulated() {
            bits |= encoder_status::SIMULATED;
        }
        if self.tripped {
            bits |= encoder_status::WATCHDOG_TRIPPED;
        }
        if self.saturated {
            bits |= encoder_status::DAC_SATURATED;
        }
        bits
    }

    /// Publishes the current counts as sample `seq`, read at `t` (before the board was
    /// read, so sensor to actuator covers the read), and wakes the daemon for it.
    fn publish(&mut self, t: i64) -> Result<(), BoxError> {
        self.encoder.send_copy(EncoderSample {
            protocol_version: PROTOCOL_VERSION,
            status: self.status_bits(),
            seq: self.seq,
            applied_command_seq: self.applied,
            plant_time_ns: self.plant_time_ns as u64,
            counts: self.backend.read_counts(),
            publish_time_ns: t as u64,
            command_latency_ns: self.applied_latency_ns,
        })?;
        self.encoder_wake.wake()?;
        self.counts.samples += 1;
        self.published.insert(self.seq, t);
        self.last_publish_ns = now_ns();
        Ok(())
    }

    /// Applies the newest valid command at once. Returns the sensor-to-actuator time if it
    /// answers the current sample.
    fn take_command(&mut self) -> Result<Option<i64>, BoxError> {
        let mut newest: Option<DacCommand> = None;
        while let Some(sample) = self.dac.receive()? {
            let c = *sample.payload();
            if c.protocol_version != PROTOCOL_VERSION {
                self.counts.rejected += 1;
                continue;
            }
            newest = Some(c);
        }
        let Some(c) = newest else {
            return Ok(None);
        };
        let enabled = c.flags & dac_flags::ENABLE != 0;
        self.backend
            .write_dac(if enabled { &c.dac } else { &[0; 3] });
        // After the write: on hardware the command has then reached the board.
        let now = now_ns();
        self.saturated = c.dac.iter().any(|d| d.unsigned_abs() >= 32767);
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

    fn serve_requests(&mut self) -> Result<(), BoxError> {
        while let Some(request) = self.server.receive()? {
            let r = *request.payload();
            let result = if r.protocol_version != PROTOCOL_VERSION {
                self.counts.rejected += 1;
                Err(format!(
                    "protocol_version {} is not {PROTOCOL_VERSION}",
                    r.protocol_version
                ))
            } else {
                self.backend.event(&r)
            };
            let (code, reason) = match &result {
                Ok(()) => (RESULT_OK, Reason::default()),
                Err(e) => (RESULT_REJECTED, Reason::new(e)),
            };
            let q = self.backend.q_rad();
            let x = self.backend.x_m();
            request.send_copy(PlantStatus {
                protocol_version: PROTOCOL_VERSION,
                result: code,
                reason,
                backend: if self.backend.is_simulated() { 1 } else { 2 },
                clock: if self.clock == Clock::Lockstep { 1 } else { 2 },
                plant_time_ns: self.plant_time_ns as u64,
                samples: self.counts.samples,
                commands: self.counts.commands,
                watchdog_trips: self.counts.watchdog_trips,
                rejected_messages: self.counts.rejected,
                payload_kg: self.backend.payload_kg(),
                q_rad: [q.x, q.y, q.z],
                x_m: [x.x, x.y, x.z],
            })?;
        }
        Ok(())
    }

    /// Zeroes the output once no command came for `watchdog_ns`.
    fn watchdog(&mut self, now: i64, watchdog_ns: i64) {
        if !self.tripped && now - self.last_command_ns > watchdog_ns {
            self.backend.write_dac(&[0; 3]);
            self.tripped = true;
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
) -> Result<(), BoxError> {
    let node = services::node("steady-plant")?;
    let mut io = Io {
        encoder: services::publisher(&services::encoder(&node, &cfg.names)?)?,
        encoder_wake: Waker::new(&node, &cfg.names.encoder)?,
        dac: services::subscriber(&services::dac(&node, &cfg.names)?, 4)?,
        dac_wake: WakeListener::new(&node, &cfg.names.dac)?,
        server: services::plant_command(&node, &cfg.names)?
            .server_builder()
            .create()?,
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
    };
    let period_ns = (cfg.period_s * 1e9).round() as i64;
    let mut dropped_records = 0u64;
    let mut push = |mut r: CycleRecord| {
        r.dropped_total = dropped_records;
        if records.push(r).is_err() {
            dropped_records += 1;
        }
    };
    io.publish(now_ns())?;
    match cfg.clock {
        Clock::Lockstep => {
            while !stop.load(Ordering::Relaxed) {
                io.serve_requests()?;
                let start = now_ns();
                if let Some(latency) = io.take_command()? {
                    io.backend.advance(cfg.period_s)?;
                    let step_ns = now_ns() - start;
                    io.plant_time_ns += period_ns;
                    io.seq += 1;
                    io.publish(now_ns())?;
                    push(CycleRecord {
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
        }
        Clock::Free => {
            let mut pacer = Pacer::starting_now(period_ns)?;
            while !stop.load(Ordering::Relaxed) {
                // Until the tick: the command answering this sample, applied as it comes.
                let mut answered = None;
                loop {
                    let woken = io.dac_wake.wait_until(pacer.deadline_ns())?;
                    if let Some(latency) = io.take_command()? {
                        answered = Some(latency);
                    }
                    // Wake-ups with nothing new (another notifier) never hold up the tick.
                    if !woken || answered.is_some() || now_ns() >= pacer.deadline_ns() {
                        break;
                    }
                }
                let tick = pacer.wait();
                io.serve_requests()?;
                io.watchdog(tick.wake_ns, cfg.watchdog_ns);
                // The command taken during the period holds over it. Until the first
                // command ever, the arm rests where it started (as a real one rests on its
                // stop before the controller is up).
                let step_start = now_ns();
                io.backend.poll()?;
                if io.counts.commands > 0 {
                    io.backend.advance(cfg.period_s)?;
                }
                let step_ns = now_ns() - step_start;
                io.plant_time_ns += period_ns;
                io.seq += 1;
                io.publish(step_start)?;
                push(CycleRecord {
                    wake_latency_ns: tick.latency_ns,
                    compute_ns: io.last_publish_ns - tick.wake_ns,
                    step_ns,
                    sensor_to_actuator_ns: answered.unwrap_or(0),
                    period_ns: tick.period_ns,
                    overrun: tick.overrun(),
                    stale: answered.is_none(),
                    ..CycleRecord::default()
                });
            }
        }
    }
    let c = &io.counts;
    eprintln!(
        "steady-plant: stopped; {} samples, {} commands, {} watchdog trips, {} rejected messages",
        c.samples, c.commands, c.watchdog_trips, c.rejected
    );
    Ok(())
}
