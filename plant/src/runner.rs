//! The plant process loop: publish encoder samples, apply DAC commands, serve simulation
//! events, and zero the output when commands stop (the plant watchdog). Each cycle's
//! timing goes to the stats thread through a wait-free queue.

use crate::backend::Backend;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_ipc::services::{self, BoxError};
use steady_ipc::timing::CycleRecord;
use steady_ipc::*;
use steady_rt::{now_ns, sleep_until_ns};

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
}

#[derive(Default)]
struct Counters {
    samples: u64,
    commands: u64,
    watchdog_trips: u64,
    rejected: u64,
}

/// When the plant published its recent samples, by seq, to time the answers to them.
#[derive(Default)]
struct PublishTimes([(u64, i64); 16]);

impl PublishTimes {
    fn insert(&mut self, seq: u64, t_ns: i64) {
        self.0[(seq % 16) as usize] = (seq, t_ns);
    }

    fn get(&self, seq: u64) -> Option<i64> {
        let (s, t) = self.0[(seq % 16) as usize];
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
    let result = run_loop(backend.as_mut(), cfg, &stop, &mut records);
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

fn run_loop(
    backend: &mut dyn Backend,
    cfg: &PlantConfig,
    stop: &AtomicBool,
    records: &mut rtrb::Producer<CycleRecord>,
) -> Result<(), BoxError> {
    let node = services::node("steady-plant")?;
    let encoder = services::publisher(&services::encoder(&node, &cfg.names)?)?;
    let dac = services::subscriber(&services::dac(&node, &cfg.names)?, 4)?;
    let server = services::plant_command(&node, &cfg.names)?
        .server_builder()
        .create()?;

    let period_ns = (cfg.period_s * 1e9).round() as i64;
    let mut counts = Counters::default();
    let mut seq = 1u64;
    let mut applied = 0u64;
    let mut plant_time_ns = 0i64;
    let mut last_command_ns = now_ns();
    let mut tripped = false;
    let mut saturated = false;
    let simulated = if backend.is_simulated() {
        encoder_status::SIMULATED
    } else {
        0
    };
    let publish = |backend: &dyn Backend, seq: u64, applied: u64, t_ns: i64, status: u32| {
        encoder.send_copy(EncoderSample {
            protocol_version: PROTOCOL_VERSION,
            status,
            seq,
            applied_command_seq: applied,
            plant_time_ns: t_ns as u64,
            counts: backend.read_counts(),
        })
    };
    let status_bits = |tripped: bool, saturated: bool| {
        simulated
            | if tripped {
                encoder_status::WATCHDOG_TRIPPED
            } else {
                0
            }
            | if saturated {
                encoder_status::DAC_SATURATED
            } else {
                0
            }
    };
    publish(
        &*backend,
        seq,
        applied,
        plant_time_ns,
        status_bits(false, false),
    )?;
    counts.samples += 1;
    let mut last_publish_ns = now_ns();
    let mut published = PublishTimes::default();
    published.insert(seq, last_publish_ns);
    let mut next_tick_ns = now_ns() + period_ns;
    let mut last_wake_ns = 0i64;
    let mut dropped_records = 0u64;
    let mut push = |mut r: CycleRecord| {
        r.dropped_total = dropped_records;
        if records.push(r).is_err() {
            dropped_records += 1;
        }
    };

    while !stop.load(Ordering::Relaxed) {
        while let Some(request) = server.receive()? {
            let r = *request.payload();
            let result = if r.protocol_version != PROTOCOL_VERSION {
                counts.rejected += 1;
                Err(format!(
                    "protocol_version {} is not {PROTOCOL_VERSION}",
                    r.protocol_version
                ))
            } else {
                backend.event(&r)
            };
            let (code, reason) = match &result {
                Ok(()) => (RESULT_OK, Reason::default()),
                Err(e) => (RESULT_REJECTED, Reason::new(e)),
            };
            let q = backend.q_rad();
            let x = backend.x_m();
            request.send_copy(PlantStatus {
                protocol_version: PROTOCOL_VERSION,
                result: code,
                reason,
                backend: if backend.is_simulated() { 1 } else { 2 },
                clock: if cfg.clock == Clock::Lockstep { 1 } else { 2 },
                plant_time_ns: plant_time_ns as u64,
                samples: counts.samples,
                commands: counts.commands,
                watchdog_trips: counts.watchdog_trips,
                rejected_messages: counts.rejected,
                payload_kg: backend.payload_kg(),
                q_rad: [q.x, q.y, q.z],
                x_m: [x.x, x.y, x.z],
            })?;
        }

        // The newest command wins; in lockstep only the one answering our sample counts.
        let mut newest: Option<DacCommand> = None;
        while let Some(sample) = dac.receive()? {
            let c = *sample.payload();
            if c.protocol_version != PROTOCOL_VERSION {
                counts.rejected += 1;
                continue;
            }
            newest = Some(c);
        }
        let now = now_ns();
        let mut round_trip_ns = 0;
        if let Some(c) = newest {
            // The daemon stamps its send time on the same CLOCK_MONOTONIC.
            if let Some(t) = published.get(c.answers_seq) {
                round_trip_ns = (c.daemon_time_ns as i64).saturating_sub(t).max(0);
            }
            applied = c.answers_seq;
            let enabled = c.flags & dac_flags::ENABLE != 0;
            backend.write_dac(if enabled { &c.dac } else { &[0; 3] });
            saturated = c.dac.iter().any(|d| d.unsigned_abs() >= 32767);
            last_command_ns = now;
            if tripped {
                tripped = false;
            }
            counts.commands += 1;
            if cfg.clock == Clock::Lockstep && c.answers_seq == seq {
                backend.advance(cfg.period_s)?;
                let step_ns = now_ns() - now;
                plant_time_ns += period_ns;
                seq += 1;
                publish(
                    &*backend,
                    seq,
                    applied,
                    plant_time_ns,
                    status_bits(tripped, saturated),
                )?;
                counts.samples += 1;
                last_publish_ns = now_ns();
                published.insert(seq, last_publish_ns);
                push(CycleRecord {
                    compute_ns: last_publish_ns - now,
                    step_ns,
                    round_trip_ns,
                    ..CycleRecord::default()
                });
                continue;
            }
        }
        if !tripped && now - last_command_ns > cfg.watchdog_ns {
            backend.write_dac(&[0; 3]);
            tripped = true;
            counts.watchdog_trips += 1;
            eprintln!(
                "steady-plant: no DAC command for {} ms: output zeroed",
                cfg.watchdog_ns / 1_000_000
            );
        }
        match cfg.clock {
            Clock::Lockstep => {
                if now - last_publish_ns > REPUBLISH_NS {
                    publish(
                        &*backend,
                        seq,
                        applied,
                        plant_time_ns,
                        status_bits(tripped, saturated),
                    )?;
                    last_publish_ns = now;
                }
                std::thread::sleep(std::time::Duration::from_micros(20));
            }
            Clock::Free => {
                sleep_until_ns(next_tick_ns);
                let wake = now_ns();
                let wake_latency_ns = wake - next_tick_ns;
                next_tick_ns += period_ns;
                let overrun = wake > next_tick_ns;
                if wake - next_tick_ns > 10 * period_ns {
                    next_tick_ns = wake + period_ns; // far behind: resynchronise, do not burst
                }
                // The command taken before the sleep holds over the period just ended. Until
                // the first command ever, the arm rests where it started (as a real one
                // rests on its stop before the controller is up).
                let step_start = now_ns();
                backend.poll()?;
                if counts.commands > 0 {
                    backend.advance(cfg.period_s)?;
                }
                let step_ns = now_ns() - step_start;
                plant_time_ns += period_ns;
                seq += 1;
                publish(
                    &*backend,
                    seq,
                    applied,
                    plant_time_ns,
                    status_bits(tripped, saturated),
                )?;
                counts.samples += 1;
                let done = now_ns();
                published.insert(seq, done);
                push(CycleRecord {
                    wake_latency_ns,
                    compute_ns: done - wake,
                    step_ns,
                    round_trip_ns,
                    period_ns: if last_wake_ns > 0 {
                        wake - last_wake_ns
                    } else {
                        0
                    },
                    overrun,
                    stale: newest.is_none(),
                    dropped_total: 0,
                });
                last_wake_ns = wake;
            }
        }
    }
    eprintln!(
        "steady-plant: stopped; {} samples, {} commands, {} watchdog trips, {} rejected messages",
        counts.samples, counts.commands, counts.watchdog_trips, counts.rejected
    );
    Ok(())
}
