//! The client services, in a process of their own (steadyd's child, `gate`): serves the
//! command service, validates every request, hands valid ones over the link to the loop
//! (`steady_ipc::link`), and publishes telemetry (decimated for views, every cycle for
//! recorders) and the loop's statistics. It is the only steady process that maps memory
//! clients can touch: a client that corrupts its own connection ends this process at
//! worst, which steadyd restarts while the loop holds the arm. It never blocks on a client
//! or on the loop. `status` is answered from the latest snapshot, in every mode; a command
//! is answered once the cycle that took it has answered, and every command taken is
//! answered: applied, refused, or not taken because the loop ended.
use crate::client_errors::ClientErrors;
use crate::link::PENDING;
use crate::rate_limit::RateLimit;
use crate::request::Refused;
use crate::snapshot::Snapshot;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::iceoryx2::active_request::ActiveRequest;
use steady_ipc::iceoryx2::port::publisher::Publisher;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::link::{self, LinkCommand, LinkNames, LinkReply};
use steady_ipc::services::{self, BoxError, Ipc};
use steady_ipc::*;
use steady_model::PhantomModel;

/// A reply whose cycle's snapshot has not come this long after it is sent as it stands.
const SNAPSHOT_WAIT: Duration = Duration::from_millis(100);
/// A command the loop has not answered this long after it was passed on is answered as
/// not taken: a link that lost it (the loop's root replaced, a loop gone) must not hold
/// the client's request, or the pending slots, for ever.
const REPLY_WAIT: Duration = Duration::from_secs(5);
/// After SIGTERM, how long the services wait for the loop's last word (steadyd's stop
/// ramp is at most 0.5 s), answering as they go.
const STOP_WAIT: Duration = Duration::from_secs(3);

type CommandRequest = ActiveRequest<Ipc, DaemonRequest, (), DaemonStatus, ()>;

/// A command the loop has, its client's request kept open for the answer.
struct Pending {
    id: u64,
    request: CommandRequest,
    sent: Instant,
    /// The cycle's answer, and when it came.
    reply: Option<(LinkReply, Instant)>,
}

/// The state the replies show.
struct Replies {
    latest: Snapshot,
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

    /// Sends the answer; a client gone before it is not this process's failure.
    fn answer(&mut self, request: &CommandRequest, result: Result<(), Refused>) {
        let _ = request.send_copy(self.status(result));
    }

    /// Returns whether it is the loop's last word (which carries only the final cycle).
    fn snapshot(&mut self, s: Snapshot) -> bool {
        if s.protocol_version == 0 {
            self.latest.cycle = s.cycle;
            true
        } else {
            self.latest = s;
            false
        }
    }
}

fn refusal(r: &LinkReply) -> Result<(), Refused> {
    if r.code == result_code::OK {
        Ok(())
    } else {
        Err(Refused {
            code: r.code,
            reason: r.reason.text(),
        })
    }
}

/// What the client services write files with: the folder of the histogram logs clients
/// ask for, and the telemetry view's relay (`view_root`), if configured, handed each
/// record published here (a full queue drops the record for the view only).
pub struct Outputs {
    pub hdr_dir: steady_ipc::files::OutputDir,
    pub view: Option<rtrb::Producer<crate::view::Relayed>>,
}

pub fn run(
    names: ServiceNames,
    outputs: Outputs,
    stop: Arc<AtomicBool>,
    ready: impl FnOnce(),
) -> Result<(), BoxError> {
    let Outputs { hdr_dir, mut view } = outputs;
    let mut relay = |item| {
        if let Some(view) = view.as_mut() {
            let _ = view.push(item);
        }
    };
    let node = services::node("steadyd-clients")?;
    // The dead: a predecessor this process replaces left its ports behind.
    node.try_cleanup_dead_nodes();
    let rt_node = services::rt_node("steadyd-clients-link")?;
    let l = LinkNames::new(&names);
    let commands = services::publisher(&link::commands(&rt_node, &l)?)?;
    let link_replies = services::subscriber(&link::replies(&rt_node, &l)?, link::REPLIES_BUFFER)?;
    let link_telemetry =
        services::subscriber(&link::telemetry(&rt_node, &l)?, link::TELEMETRY_BUFFER)?;
    let link_snapshots =
        services::subscriber(&link::snapshots(&rt_node, &l)?, link::SNAPSHOTS_BUFFER)?;
    let link_timings = services::subscriber(&link::timings(&rt_node, &l)?, link::TIMINGS_BUFFER)?;
    let link_cycles = services::subscriber(&link::cycles(&rt_node, &l)?, link::CYCLES_BUFFER)?;
    let server = services::daemon_command(&node, &names)?
        .server_builder()
        .create()?;
    let telemetry = services::publisher(&services::telemetry(&node, &names)?)?;
    let cycles = services::publisher(&services::cycles(&node, &names)?)?;
    let stats_server = services::loop_stats(&node, &names.daemon_stats)?
        .server_builder()
        .create()?;
    // The operators' services shared with the root's group now, not at the keeper's
    // next pass (steady_ipc::access).
    services::share_now();
    ready();
    let mut out = Replies {
        latest: Snapshot::default(),
        stats: steady_ipc::timing::LoopStatsCollector::default(),
        rejected: 0,
    };
    let mut pending: Vec<Pending> = Vec::with_capacity(PENDING);
    let mut command_limit = RateLimit::default();
    let mut stats_limit = RateLimit::default();
    // Ids this process hands out: distinct from a predecessor's whose replies may still
    // be on the link.
    let mut next_id = (u64::from(std::process::id()) << 32) | 1;
    let model = PhantomModel::default();
    let mut errors = ClientErrors::default();
    let mut last_word = false;
    let mut stopping_since: Option<Instant> = None;

    loop {
        // The loop's last word came in an earlier pass: all it sent is in by now.
        let done = last_word;
        pass_on(&link_telemetry, &telemetry, "telemetry", &mut errors, |t| {
            relay(crate::view::Relayed::Live(t))
        });
        while let Some(s) = errors.received(link_snapshots.receive(), "the loop's state") {
            last_word |= out.snapshot(*s.payload());
        }
        while let Some(r) = errors.received(link_timings.receive(), "a timing from the loop") {
            out.stats.record(r.payload());
        }
        pass_on(&link_cycles, &cycles, "cycles", &mut errors, |t| {
            relay(crate::view::Relayed::Cycle(t))
        });
        while let Some(r) = errors.received(link_replies.receive(), "a reply from the loop") {
            let r = *r.payload();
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
                    reason: Reason::from_display(&reason),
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
                    reason: reason.to_string(),
                })
            } else {
                match crate::request::command(&r, &model) {
                    Err(refused) => {
                        out.rejected += 1;
                        Err(refused)
                    }
                    // The latest snapshot, in every mode (shutting down included).
                    Ok(crate::command::Command::Status) => Ok(()),
                    Ok(_) if stop.load(Ordering::Relaxed) || last_word => Err(Refused {
                        code: result_code::SHUTTING_DOWN,
                        reason: "the daemon is shutting down: nothing done".into(),
                    }),
                    Ok(_) if pending.len() >= PENDING => Err(busy()),
                    Ok(_) => {
                        let id = next_id;
                        next_id += 1;
                        match commands.send_copy(LinkCommand { id, request: r }) {
                            Ok(_) => {
                                pending.push(Pending {
                                    id,
                                    request,
                                    sent: Instant::now(),
                                    reply: None,
                                });
                                continue;
                            }
                            Err(e) => {
                                errors.note("passing a command to the loop", &e);
                                Err(busy())
                            }
                        }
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
                None if pending[k].sent.elapsed() > REPLY_WAIT => {
                    let p = pending.remove(k);
                    out.answer(&p.request, Err(unanswered()));
                }
                _ => k += 1,
            }
        }
        errors.note_truncations();
        if stop.load(Ordering::Relaxed) && stopping_since.is_none() {
            stopping_since = Some(Instant::now());
        }
        if done || stopping_since.is_some_and(|t| t.elapsed() > STOP_WAIT) {
            break;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // The loop has ended: a command it answered gets that answer; the others it did not
    // take never will be.
    for p in pending.drain(..) {
        let result = match p.reply {
            Some((r, _)) => refusal(&r),
            None => Err(Refused {
                code: result_code::NOT_TAKEN,
                reason: "the control loop ended before taking the command: not applied".into(),
            }),
        };
        out.answer(&p.request, result);
    }
    Ok(())
}

/// Every record the link brought, published on its service for clients and handed to the
/// view.
fn pass_on(
    from: &Subscriber<Ipc, Telemetry, ()>,
    to: &Publisher<Ipc, Telemetry, ()>,
    what: &str,
    errors: &mut ClientErrors,
    mut relay: impl FnMut(Telemetry),
) {
    while let Some(t) = errors.received(from.receive(), what) {
        let t = *t.payload();
        if let Err(e) = to.send_copy(t) {
            errors.note(&format!("publishing {what}"), &e);
        }
        relay(t);
    }
}

fn unanswered() -> Refused {
    Refused {
        code: result_code::NOT_TAKEN,
        reason: format!(
            "the control loop did not answer within {} s: not known to be applied; ask status",
            REPLY_WAIT.as_secs()
        ),
    }
}

fn busy() -> Refused {
    Refused {
        code: result_code::BUSY,
        reason: format!("the daemon is busy: {PENDING} commands pending; nothing done"),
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
