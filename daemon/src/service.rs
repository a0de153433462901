//! The non-RT side: serves the command service, validates every request, hands valid ones
//! to the RT thread, and publishes telemetry (decimated for views, every cycle for
//! recorders). It may allocate; it never blocks on a client or on the RT thread, so that
//! under any client load it keeps draining the RT thread's queues (timings, cycles, the
//! black box). `status` is answered here from the latest snapshot, in every mode; a
//! command is answered once the cycle that took it has answered, and every command taken
//! is answered: applied, refused, or not taken because the loop ended.

use crate::blackbox::{BlackBox, Writer};
use crate::client_errors::ClientErrors;
use crate::command::{Command, Envelope, Reply};
use crate::rate_limit::RateLimit;
use crate::request::Refused;
use crate::snapshot::{Outbound, Snapshot};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::iceoryx2::active_request::ActiveRequest;
use steady_ipc::services::{self, BoxError, Ipc};
use steady_ipc::*;
use steady_model::{Calibration, PhantomModel};

/// Commands handed to the RT thread and not yet answered, at most: the RT thread takes
/// one a cycle, and its reply queue (as long) can never overflow.
pub const PENDING: usize = 64;
/// A reply whose cycle's snapshot has not come this long after it is sent as it stands.
const SNAPSHOT_WAIT: Duration = Duration::from_millis(100);

/// What the RT thread sends this thread, each through its own wait-free queue.
pub struct FromRt {
    pub outbound: rtrb::Consumer<Outbound>,
    /// The cycle's answer to each command, `PENDING` long: never full.
    pub replies: rtrb::Consumer<Reply>,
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

type CommandRequest = ActiveRequest<Ipc, DaemonRequest, (), DaemonStatus, ()>;

/// A command the RT thread has, its client's request kept open for the answer.
struct Pending {
    id: u64,
    request: CommandRequest,
    /// The cycle's answer, and when it came.
    reply: Option<(Reply, Instant)>,
}

/// The state the replies show.
struct Replies {
    latest: Snapshot,
    /// The last fault's sentence, kept past a reset: the black box closes 250 cycles after
    /// its fault, by when a quick reset has cleared the snapshot's.
    last_fault_reason: String,
    stats: steady_ipc::timing::LoopStatsCollector,
    rejected: u64,
}

impl Replies {
    fn status(&mut self, result: Result<(), Refused>) -> DaemonStatus {
        let LoopStats {
            wake_latency: wake,
            compute,
            ..
        } = self.stats.stats();
        self.latest.wake_latency_ns = [wake.p50, wake.p99, wake.p999, wake.max];
        self.latest.compute_ns = [compute.p50, compute.p99, compute.p999, compute.max];
        status(&self.latest, result, self.rejected)
    }

    /// Sends the answer; a client gone before it is not this thread's failure.
    fn answer(&mut self, request: &CommandRequest, result: Result<(), Refused>) {
        let _ = request.send_copy(self.status(result));
    }

    fn snapshot(&mut self, s: Snapshot) {
        // The RT thread's last word carries only the final cycle count.
        if s.protocol_version == 0 {
            self.latest.cycle = s.cycle;
        } else {
            if s.fault_cycle != self.latest.fault_cycle && s.fault_cycle != 0 {
                self.last_fault_reason = s.fault_reason.text();
            }
            self.latest = s;
        }
    }
}

fn refusal(r: &Reply) -> Result<(), Refused> {
    r.result.map_err(|refusal| Refused {
        code: refusal.code(),
        reason: refusal.to_string(),
    })
}

/// What the service thread writes files with: the black box's writer and the folder of
/// the histogram logs clients ask for.
pub struct Outputs {
    pub blackbox: Writer,
    pub hdr_dir: steady_ipc::files::OutputDir,
    /// The telemetry view's relay (`view_root`), if configured: handed each record
    /// published here. A full queue drops the record for the view only.
    pub view: Option<rtrb::Producer<crate::view::Relayed>>,
}

pub fn run(
    names: ServiceNames,
    to_rt: ToRt,
    from_rt: FromRt,
    outputs: Outputs,
    stop: Arc<AtomicBool>,
    rt_done: Arc<AtomicBool>,
    ready: std::sync::mpsc::SyncSender<()>,
) -> Result<(), BoxError> {
    let Outputs {
        blackbox: blackbox_writer,
        hdr_dir,
        mut view,
    } = outputs;
    let mut relay = |item| {
        if let Some(view) = view.as_mut() {
            let _ = view.push(item);
        }
    };
    let node = services::node("steadyd-service")?;
    let ToRt {
        mut commands,
        calibrations,
        pinned_calibration_id,
    } = to_rt;
    let rt_node = services::rt_node("steadyd-plant-info")?;
    let plant_info = services::plant_info_subscriber(&rt_node, &names)?;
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
        mut outbound,
        mut replies,
        mut timings,
        cycles: mut cycle_records,
    } = from_rt;
    let stats_server = services::loop_stats(&node, &names.daemon_stats)?
        .server_builder()
        .create()?;
    // Opening the ports maps and (memory locked) populates their segments: milliseconds of
    // CPU that must be spent before the RT loop's first cycle, not on the plant's core during it.
    // The operators' services shared with the root's group now, not at the keeper's
    // next pass (steady_ipc::access).
    services::share_now();
    let _ = ready.send(());
    let mut out = Replies {
        latest: Snapshot::default(),
        last_fault_reason: String::new(),
        stats: steady_ipc::timing::LoopStatsCollector::default(),
        rejected: 0,
    };
    let mut blackbox = BlackBox::new();
    let mut pending: Vec<Pending> = Vec::with_capacity(PENDING);
    let mut command_limit = RateLimit::default();
    let mut stats_limit = RateLimit::default();
    let mut next_id = 1u64;
    let model = PhantomModel::default();
    let mut errors = ClientErrors::default();

    loop {
        // Read before the queues are drained: all the RT thread sent is in them then.
        let done = rt_done.load(Ordering::Acquire);
        match services::latest_plant_info(&plant_info) {
            Ok(Some(info)) => offer.consider(&info),
            Ok(None) => {}
            Err(e) => errors.note("reading the plant's calibration", &e),
        }
        while let Ok(msg) = outbound.pop() {
            match msg {
                Outbound::Telemetry(t) => {
                    if let Err(e) = telemetry.send_copy(t) {
                        errors.note("publishing telemetry", &e);
                    }
                    relay(crate::view::Relayed::Live(t));
                }
                Outbound::Snapshot(s) => out.snapshot(s),
            }
        }
        while let Ok(record) = timings.pop() {
            out.stats.record(&record);
        }
        // Every cycle goes to the black box and to the recorders' stream.
        while let Ok(t) = cycle_records.pop() {
            let reason = || out.last_fault_reason.clone();
            blackbox_writer.send(blackbox.record(t, reason));
            if let Err(e) = cycles.send_copy(t) {
                errors.note("publishing cycles", &e);
            }
            relay(crate::view::Relayed::Cycle(t));
        }
        blackbox_writer.send(blackbox.tick(|| out.last_fault_reason.clone()));
        errors.note_truncations();
        while let Ok(r) = replies.pop() {
            if let Some(p) = pending.iter_mut().find(|p| p.id == r.id) {
                p.reply = Some((r, Instant::now()));
            }
        }
        while let Some(request) = errors.received(stats_server.receive(), "a stats request") {
            let r = *request.payload();
            let answer = match stats_limit.admit(request.origin(), Instant::now()) {
                Ok(()) => {
                    if r.protocol_version != PROTOCOL_VERSION {
                        out.rejected += 1;
                    }
                    steady_ipc::timing::answer(&mut out.stats, &r, "steadyd RT loop", &hdr_dir)
                }
                Err(reason) => LoopStats {
                    protocol_version: PROTOCOL_VERSION,
                    result: result_code::RATE_LIMITED,
                    reason: Reason::new(&reason),
                    ..LoopStats::default()
                },
            };
            let _ = request.send_copy(answer);
        }
        while let Some(request) = errors.received(server.receive(), "a command") {
            let r = *request.payload();
            let result = if let Err(reason) = command_limit.admit(request.origin(), Instant::now())
            {
                Err(Refused {
                    code: result_code::RATE_LIMITED,
                    reason,
                })
            } else {
                match crate::request::command(&r, &model) {
                    Err(refused) => {
                        out.rejected += 1;
                        Err(refused)
                    }
                    // The latest snapshot, in every mode (shutting down included).
                    Ok(Command::Status) => Ok(()),
                    Ok(_) if stop.load(Ordering::Relaxed) || done => Err(Refused {
                        code: result_code::SHUTTING_DOWN,
                        reason: "the daemon is shutting down: nothing done".into(),
                    }),
                    Ok(_) if pending.len() >= PENDING => Err(busy()),
                    Ok(command) => {
                        let id = next_id;
                        next_id += 1;
                        if commands.push(Envelope { id, command }).is_ok() {
                            pending.push(Pending {
                                id,
                                request,
                                reply: None,
                            });
                            continue;
                        }
                        Err(busy())
                    }
                }
            };
            out.answer(&request, result);
        }
        // Answered once the snapshot of the cycle that took it is in (the reply shows the
        // state the command left), or as it stands if that snapshot is late.
        let mut k = 0;
        while k < pending.len() {
            match pending[k].reply {
                Some((r, since))
                    if out.latest.cycle >= r.cycle || since.elapsed() > SNAPSHOT_WAIT || done =>
                {
                    let p = pending.remove(k);
                    out.answer(&p.request, refusal(&r));
                }
                _ => k += 1,
            }
        }
        if done {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // The RT thread has ended: the commands it did not take never will be.
    for p in pending.drain(..) {
        out.answer(
            &p.request,
            Err(Refused {
                code: result_code::NOT_TAKEN,
                reason: "the control loop ended before taking the command: not applied".into(),
            }),
        );
    }
    blackbox_writer.send(blackbox.flush(|| out.last_fault_reason.clone()));
    blackbox_writer.finish();
    Ok(())
}

fn busy() -> Refused {
    Refused {
        code: result_code::BUSY,
        reason: format!("the daemon is busy: {PENDING} commands pending; nothing done"),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The soak resets an injected fault within 250 cycles: the black box, closed after
    /// that, still names the fault (its line said "fault at cycle N ()").
    #[test]
    fn a_reset_before_the_black_box_closes_keeps_the_faults_reason() {
        let mut r = Replies {
            latest: Snapshot::default(),
            last_fault_reason: String::new(),
            stats: steady_ipc::timing::LoopStatsCollector::default(),
            rejected: 0,
        };
        let mut s = Snapshot {
            protocol_version: steady_ipc::PROTOCOL_VERSION,
            ..Snapshot::default()
        };
        s.fault_cycle = 5000;
        s.fault_reason = steady_ipc::Reason::new("no encoder sample for 40 ms");
        r.snapshot(s);
        s.fault_cycle = 0;
        s.fault_reason = steady_ipc::Reason::new("");
        r.snapshot(s);
        assert_eq!(r.last_fault_reason, "no encoder sample for 40 ms");
    }
}
