//! The plant process loop: publish encoder samples, apply DAC commands, serve simulation
//! events, and zero the output when commands stop (the plant watchdog).

use crate::backend::Backend;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_ipc::rt::{now_ns, sleep_until_ns};
use steady_ipc::services::{self, BoxError};
use steady_ipc::*;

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
}

#[derive(Default)]
struct Counters {
    samples: u64,
    commands: u64,
    watchdog_trips: u64,
    rejected: u64,
}

/// Lockstep republishes its current sample at this interval while it waits, so a daemon
/// that starts later still finds it.
const REPUBLISH_NS: i64 = 10_000_000;

pub fn run(
    mut backend: Box<dyn Backend>,
    cfg: &PlantConfig,
    stop: Arc<AtomicBool>,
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
        backend.as_ref(),
        seq,
        applied,
        plant_time_ns,
        status_bits(false, false),
    )?;
    counts.samples += 1;
    let mut last_publish_ns = now_ns();
    let mut next_tick_ns = now_ns() + period_ns;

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
        if let Some(c) = newest {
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
                plant_time_ns += period_ns;
                applied = c.answers_seq;
                seq += 1;
                publish(
                    backend.as_ref(),
                    seq,
                    applied,
                    plant_time_ns,
                    status_bits(tripped, saturated),
                )?;
                counts.samples += 1;
                last_publish_ns = now;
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
                        backend.as_ref(),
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
                next_tick_ns += period_ns;
                if now_ns() - next_tick_ns > 10 * period_ns {
                    next_tick_ns = now_ns() + period_ns; // far behind: resynchronise, do not burst
                }
                backend.advance(cfg.period_s)?;
                plant_time_ns += period_ns;
                seq += 1;
                publish(
                    backend.as_ref(),
                    seq,
                    applied,
                    plant_time_ns,
                    status_bits(tripped, saturated),
                )?;
                counts.samples += 1;
            }
        }
    }
    backend.write_dac(&[0; 3]);
    eprintln!(
        "steady-plant: stopped; {} samples, {} commands, {} watchdog trips, {} rejected messages",
        counts.samples, counts.commands, counts.watchdog_trips, counts.rejected
    );
    Ok(())
}
