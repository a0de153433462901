//! The non-RT side: serves the command service, validates every request, hands valid ones
//! to the RT thread, and publishes telemetry (decimated for views, every cycle for
//! recorders). It may allocate and block; the RT thread never waits for it.

use crate::command::{Envelope, Reply};
use crate::request::Refused;
use crate::snapshot::{Outbound, Snapshot};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::services::{self, BoxError};
use steady_ipc::*;
use steady_model::{Calibration, PhantomModel};

/// How long a request waits for the RT thread to take it at a cycle boundary.
const REPLY_TIMEOUT: Duration = Duration::from_millis(500);

/// What the RT thread sends this thread, each through its own wait-free queue.
pub struct FromRt {
    pub outbound: rtrb::Consumer<Outbound>,
    pub timings: rtrb::Consumer<steady_ipc::timing::CycleRecord>,
    /// Every cycle, for the black box and the `cycles` stream.
    pub cycles: rtrb::Consumer<Telemetry>,
}

/// What this thread sends the RT thread.
pub struct ToRt {
    pub commands: rtrb::Producer<Envelope>,
    /// The plant's calibrations, checked, as (fingerprint, calibration).
    pub calibrations: rtrb::Producer<(u64, Calibration)>,
    /// Offer only this one ([plant] calibration_id).
    pub pinned_calibration_id: Option<u64>,
}

pub fn run(
    names: ServiceNames,
    to_rt: ToRt,
    from_rt: FromRt,
    mut blackbox: crate::blackbox::BlackBox,
    stop: Arc<AtomicBool>,
    rt_done: Arc<AtomicBool>,
    ready: std::sync::mpsc::SyncSender<()>,
) -> Result<(), BoxError> {
    let node = services::node("steadyd-service")?;
    let ToRt {
        mut commands,
        calibrations,
        pinned_calibration_id,
    } = to_rt;
    let plant_info = services::plant_info_subscriber(&node, &names)?;
    let mut offer = CalibrationOffer {
        to_rt: calibrations,
        pinned: pinned_calibration_id,
    };
    let server = services::daemon_command(&node, &names)?
        .server_builder()
        .create()?;
    let telemetry = services::publisher(&services::telemetry(&node, &names)?)?;
    let cycles = services::publisher(&services::cycles(&node, &names)?)?;
    let FromRt {
        outbound: mut inbound,
        mut timings,
        cycles: mut cycle_records,
    } = from_rt;
    // Every cycle goes to the black box and to the recorders' stream.
    let mut take_cycles = |blackbox: &mut crate::blackbox::BlackBox| -> Result<(), BoxError> {
        while let Ok(t) = cycle_records.pop() {
            blackbox.record(t);
            cycles.send_copy(t)?;
        }
        Ok(())
    };
    let stats_server = services::loop_stats(&node, &names.daemon_stats)?
        .server_builder()
        .create()?;
    // Opening the ports maps and (memory locked) populates their segments: milliseconds of
    // CPU that must be spent before the RT loop's first cycle, not on the plant's core during it.
    let _ = ready.send(());
    let mut stats = steady_ipc::timing::LoopStatsCollector::default();
    let mut latest = Snapshot::default();
    let mut next_id = 1u64;
    let mut rejected = 0u64;
    let model = PhantomModel::default();

    let drain = |inbound: &mut rtrb::Consumer<Outbound>,
                 latest: &mut Snapshot,
                 want: Option<u64>|
     -> Result<Option<Reply>, BoxError> {
        let mut answer = None;
        while let Ok(msg) = inbound.pop() {
            match msg {
                Outbound::Telemetry(t) => {
                    telemetry.send_copy(t)?;
                }
                Outbound::Snapshot(s) => *latest = s,
                Outbound::Reply(r) if Some(r.id) == want => answer = Some(r),
                Outbound::Reply(_) => {}
            }
        }
        Ok(answer)
    };

    while !rt_done.load(Ordering::Relaxed) {
        if let Some(info) = services::latest_plant_info(&plant_info)? {
            offer.consider(&info);
        }
        drain(&mut inbound, &mut latest, None)?;
        while let Ok(record) = timings.pop() {
            stats.record(&record);
        }
        take_cycles(&mut blackbox)?;
        let reason = latest.fault_reason.text();
        report_blackbox(blackbox.observe(latest.mode, latest.fault_cycle, latest.cycle, &reason));
        while let Some(request) = stats_server.receive()? {
            let r = *request.payload();
            if r.protocol_version != PROTOCOL_VERSION {
                rejected += 1;
            }
            request.send_copy(steady_ipc::timing::answer(
                &mut stats,
                &r,
                "steadyd RT loop",
            ))?;
        }
        while let Some(request) = server.receive()? {
            let r = *request.payload();
            let result = match crate::request::command(&r, &model) {
                Err(refused) => {
                    rejected += 1;
                    Err(refused)
                }
                Ok(_) if stop.load(Ordering::Relaxed) => Err(Refused {
                    code: result_code::SHUTTING_DOWN,
                    reason: "the daemon is shutting down".into(),
                }),
                Ok(command) => {
                    let id = next_id;
                    next_id += 1;
                    if commands.push(Envelope { id, command }).is_err() {
                        Err(Refused {
                            code: result_code::BUSY,
                            reason: "the daemon is busy: too many pending commands".into(),
                        })
                    } else {
                        await_reply(&drain, &mut inbound, &mut latest, id, &rt_done)?
                    }
                }
            };
            let LoopStats {
                wake_latency: wake,
                compute,
                ..
            } = stats.stats();
            latest.wake_latency_ns = [wake.p50, wake.p99, wake.p999, wake.max];
            latest.compute_ns = [compute.p50, compute.p99, compute.p999, compute.max];
            request.send_copy(status(&latest, result, rejected))?;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    drain(&mut inbound, &mut latest, None)?;
    take_cycles(&mut blackbox)?;
    let reason = latest.fault_reason.text();
    report_blackbox(blackbox.observe(latest.mode, latest.fault_cycle, latest.cycle, &reason));
    report_blackbox(blackbox.flush());
    Ok(())
}

type Drain<'a> = dyn Fn(&mut rtrb::Consumer<Outbound>, &mut Snapshot, Option<u64>) -> Result<Option<Reply>, BoxError>
    + 'a;

/// Waits for the cycle's answer to command `id`, then for the snapshot of that cycle, so
/// the reply shows the state the command left.
fn await_reply(
    drain: &Drain,
    inbound: &mut rtrb::Consumer<Outbound>,
    latest: &mut Snapshot,
    id: u64,
    rt_done: &AtomicBool,
) -> Result<Result<(), Refused>, BoxError> {
    let since = Instant::now();
    let mut reply: Option<Reply> = None;
    loop {
        if reply.is_none() {
            reply = drain(inbound, latest, Some(id))?;
        } else {
            drain(inbound, latest, None)?;
        }
        if let Some(r) = reply
            && latest.cycle >= r.cycle
        {
            return Ok(r.result.map_err(|refusal| Refused {
                code: refusal.code(),
                reason: refusal.to_string(),
            }));
        }
        if since.elapsed() > REPLY_TIMEOUT || rt_done.load(Ordering::Relaxed) {
            return Ok(match reply {
                // Taken, but its snapshot did not come: the answer stands.
                Some(r) => r.result.map_err(|refusal| Refused {
                    code: refusal.code(),
                    reason: refusal.to_string(),
                }),
                None => Err(Refused {
                    code: result_code::NOT_TAKEN,
                    reason: "the control loop did not take the command in time".into(),
                }),
            });
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// A plant's published calibration, checked and passed to the RT thread (which adopts it
/// while the arm is not driven), or refused: one line either way.
struct CalibrationOffer {
    to_rt: rtrb::Producer<(u64, Calibration)>,
    pinned: Option<u64>,
}

impl CalibrationOffer {
    fn consider(&mut self, info: &PlantInfo) {
        let id = info.calibration_id;
        match info.calibration() {
            Err(e) => eprintln!("steadyd: refused the plant's calibration: {e}"),
            Ok(_) if self.pinned.is_some_and(|pin| pin != id) => eprintln!(
                "steadyd: refused the plant's calibration {id:#018x}: [plant] calibration_id pins {:#018x}",
                self.pinned.unwrap_or_default()
            ),
            Ok(calibration) => {
                eprintln!(
                    "steadyd: the plant's calibration {id:#018x} ({}), adopted while the arm is not driven",
                    if info.backend == plant_backend::HARDWARE {
                        "hardware"
                    } else {
                        "simulation"
                    }
                );
                if self.to_rt.push((id, calibration)).is_err() {
                    eprintln!("steadyd: the RT thread did not take the plant's calibration");
                }
            }
        }
    }
}

/// One line per black-box file (on the edge: once per fault), or why it failed.
fn report_blackbox(written: Result<Option<crate::blackbox::Written>, String>) {
    match written {
        Ok(Some(w)) => eprintln!(
            "steadyd: fault at cycle {} ({}): black box written to {}",
            w.fault_cycle,
            w.reason,
            w.path.display()
        ),
        Ok(None) => {}
        Err(e) => eprintln!("steadyd: black box not written: {e}"),
    }
}

fn status(s: &Snapshot, result: Result<(), Refused>, rejected: u64) -> DaemonStatus {
    let (code, reason) = match &result {
        Ok(()) => (result_code::OK, Reason::default()),
        Err(e) => (e.code, Reason::new(&e.reason)),
    };
    DaemonStatus {
        protocol_version: PROTOCOL_VERSION,
        result: code,
        reason,
        rejected_messages: s.rejected_messages + rejected,
        ..*s
    }
}
