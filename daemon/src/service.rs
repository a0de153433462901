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
use crate::command::Command;
use crate::error::DaemonError;
use crate::link::PENDING;
use crate::rate_limit::RateLimit;
use crate::request::Refused;
use crate::snapshot::Snapshot;
use crate::view::Relayed;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::iceoryx2::active_request::ActiveRequest;
use steady_ipc::iceoryx2::identifiers::UniqueClientId;
use steady_ipc::iceoryx2::port::publisher::Publisher;
use steady_ipc::iceoryx2::port::server::Server;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::iceoryx2::prelude::Node;
use steady_ipc::link::{self, LinkCommand, LinkNames, LinkReply};
use steady_ipc::services::{self, Ipc};
use steady_ipc::timing::{CycleRecord, percentiles};
use steady_ipc::wakeup::{self, Fanout, WakeListener, Waker};
use steady_ipc::*;
use steady_model::PhantomModel;

/// A reply whose cycle's snapshot has not come this long after it is sent as it stands.
const SNAPSHOT_WAIT: Duration = Duration::from_millis(100);
/// A command the loop has not answered this long after it was passed on is answered as
/// not taken: a link that lost it (the loop's root replaced, a loop gone) must not hold
/// the client's request, or the pending slots, for ever.
const REPLY_WAIT: Duration = Duration::from_secs(5);
/// The longest the services sleep between passes with nothing woken: the link's telemetry
/// is passed on within it.
const PASS_EVERY: Duration = Duration::from_millis(1);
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
    /// Answers sent since the clients were last told.
    sent: bool,
    /// The status's wake-latency and compute figures, and when they were read.
    timing: ([i64; 4], [i64; 4]),
    timing_at: Option<Instant>,
}

/// The oldest a status's timing figures may be.
const TIMING_AGE: Duration = Duration::from_millis(20);

impl Replies {
    fn status(&mut self, result: Result<(), Refused>) -> DaemonStatus {
        // Reading percentiles walks the histograms (tens of microseconds): a status shows
        // figures at most TIMING_AGE old rather than making every client wait for them.
        if self.timing_at.is_none_or(|t| t.elapsed() > TIMING_AGE) {
            let t = &self.stats.timing;
            let (wake, compute) = (percentiles(&t.wake_latency), percentiles(&t.compute));
            self.timing = (
                [wake.p50, wake.p99, wake.p999, wake.max],
                [compute.p50, compute.p99, compute.p999, compute.max],
            );
            self.timing_at = Some(Instant::now());
        }
        (self.latest.wake_latency_ns, self.latest.compute_ns) = self.timing;
        status(&self.latest, result, self.rejected)
    }

    /// Sends the answer; a client gone before it is not this process's failure.
    fn answer(&mut self, request: &CommandRequest, result: Result<(), Refused>) {
        let _ = request.send_copy(self.status(result));
        self.sent = true;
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
) -> Result<(), DaemonError> {
    let mut service = Service::new(Ports::open(&names)?, outputs);
    // The operators' services shared with the root's group now, not at the keeper's
    // next pass (steady_ipc::access).
    services::share_now();
    ready();
    let mut stopping_since: Option<Instant> = None;
    loop {
        // The loop's last word came in an earlier pass: all it sent is in by now.
        let done = service.last_word;
        service.pass(&stop, done);
        if stop.load(Ordering::Relaxed) && stopping_since.is_none() {
            stopping_since = Some(Instant::now());
        }
        if done || stopping_since.is_some_and(|t| t.elapsed() > STOP_WAIT) {
            break;
        }
        service.wait();
    }
    service.answer_the_rest();
    Ok(())
}

/// The link to the loop, in the loop's own root, and the operators' services.
struct Ports {
    commands: Publisher<Ipc, LinkCommand, ()>,
    link_replies: Subscriber<Ipc, LinkReply, ()>,
    link_telemetry: Subscriber<Ipc, Telemetry, ()>,
    link_snapshots: Subscriber<Ipc, Snapshot, ()>,
    link_timings: Subscriber<Ipc, CycleRecord, ()>,
    link_cycles: Subscriber<Ipc, Telemetry, ()>,
    server: Server<Ipc, DaemonRequest, (), DaemonStatus, ()>,
    telemetry: Publisher<Ipc, Telemetry, ()>,
    cycles: Publisher<Ipc, Telemetry, ()>,
    stats_server: Server<Ipc, StatsRequest, (), LoopStats, ()>,
    /// A client sent a request.
    requests: WakeListener,
    /// The loop's process passed replies and their snapshots.
    link_out: WakeListener,
    /// Tells the loop's process a command is on the link.
    link_in: Waker,
    /// Tells the clients answers were sent.
    answers: Waker,
    /// Last: dropped after their ports.
    _rt_node: Node<Ipc>,
    _node: Node<Ipc>,
}

impl Ports {
    fn open(names: &ServiceNames) -> Result<Self, IpcError> {
        let node = services::node("steadyd-clients")?;
        // The dead: a predecessor this process replaces left its ports behind.
        node.try_cleanup_dead_nodes();
        let rt_node = services::rt_node("steadyd-clients-link")?;
        let l = LinkNames::new(names);
        let event = |node, name: &str, fanout| wakeup::served_event(node, name, fanout);
        Ok(Self {
            requests: WakeListener::on(
                &event(&node, &names.daemon_command, Fanout::TO_SERVER)?,
                &names.daemon_command,
            )?,
            answers: Waker::on(
                &event(&node, &names.daemon_answers, Fanout::TO_CLIENTS)?,
                &names.daemon_answers,
            )?,
            link_out: WakeListener::on(&event(&rt_node, &l.replies, Fanout::PAIR)?, &l.replies)?,
            link_in: Waker::on(&event(&rt_node, &l.commands, Fanout::PAIR)?, &l.commands)?,
            commands: services::publisher(&link::commands(&rt_node, &l)?)?,
            link_replies: services::subscriber(
                &link::replies(&rt_node, &l)?,
                link::REPLIES_BUFFER,
            )?,
            link_telemetry: services::subscriber(
                &link::telemetry(&rt_node, &l)?,
                link::TELEMETRY_BUFFER,
            )?,
            link_snapshots: services::subscriber(
                &link::snapshots(&rt_node, &l)?,
                link::SNAPSHOTS_BUFFER,
            )?,
            link_timings: services::subscriber(
                &link::timings(&rt_node, &l)?,
                link::TIMINGS_BUFFER,
            )?,
            link_cycles: services::subscriber(&link::cycles(&rt_node, &l)?, link::CYCLES_BUFFER)?,
            server: services::server(&services::daemon_command(&node, names)?)?,
            telemetry: services::publisher(&services::telemetry(&node, names)?)?,
            cycles: services::publisher(&services::cycles(&node, names)?)?,
            stats_server: services::server(&services::loop_stats(&node, &names.daemon_stats)?)?,
            _rt_node: rt_node,
            _node: node,
        })
    }
}

/// The client services' state between passes.
struct Service {
    /// First: each client's request answered or dropped before the server goes.
    pending: Vec<Pending>,
    ports: Ports,
    out: Replies,
    command_limit: RateLimit<UniqueClientId>,
    stats_limit: RateLimit<UniqueClientId>,
    /// Ids this process hands out: distinct from a predecessor's whose replies may still
    /// be on the link.
    next_id: u64,
    model: PhantomModel,
    errors: ClientErrors,
    last_word: bool,
    hdr_dir: steady_ipc::files::OutputDir,
    view: Option<rtrb::Producer<Relayed>>,
}

impl Service {
    fn new(ports: Ports, outputs: Outputs) -> Self {
        Self {
            pending: Vec::with_capacity(PENDING),
            ports,
            out: Replies {
                latest: Snapshot::default(),
                stats: steady_ipc::timing::LoopStatsCollector::default(),
                rejected: 0,
                sent: false,
                timing: ([0; 4], [0; 4]),
                timing_at: None,
            },
            command_limit: RateLimit::default(),
            stats_limit: RateLimit::default(),
            next_id: (u64::from(std::process::id()) << 32) | 1,
            model: PhantomModel::default(),
            errors: ClientErrors::default(),
            last_word: false,
            hdr_dir: outputs.hdr_dir,
            view: outputs.view,
        }
    }

    /// One pass: what the link brought, then the clients' requests, then the answers due.
    fn pass(&mut self, stop: &AtomicBool, done: bool) {
        // The clients' requests first: a status waits for nothing the link brings.
        self.answer_stats();
        self.take_commands(stop);
        self.tell_clients();
        let (ports, errors, view) = (&self.ports, &mut self.errors, &mut self.view);
        pass_on(
            &ports.link_telemetry,
            &ports.telemetry,
            "telemetry",
            errors,
            |t| relay(view, Relayed::Live(t)),
        );
        while let Some(s) = errors.received(ports.link_snapshots.receive(), "the loop's state") {
            self.last_word |= self.out.snapshot(*s.payload());
        }
        while let Some(r) = errors.received(ports.link_timings.receive(), "a timing from the loop")
        {
            self.out.stats.record(r.payload());
        }
        pass_on(&ports.link_cycles, &ports.cycles, "cycles", errors, |t| {
            relay(view, Relayed::Cycle(t))
        });
        while let Some(r) = errors.received(ports.link_replies.receive(), "a reply from the loop") {
            let r = *r.payload();
            if let Some(p) = self.pending.iter_mut().find(|p| p.id == r.id) {
                p.reply = Some((r, Instant::now()));
            }
        }
        self.answer_due(done);
        self.tell_clients();
        self.errors.note_truncations();
    }

    /// Sleeps until a client's request or the loop's reply, or for one period at most
    /// (the link's telemetry is passed on at least that often).
    fn wait(&mut self) {
        let deadline = steady_rt::now_ns() + PASS_EVERY.as_nanos() as i64;
        let ports = &self.ports;
        if let Err(e) = wakeup::wait_any(&[&ports.requests, &ports.link_out], deadline) {
            self.errors.note("waiting for a request", &e);
            std::thread::sleep(PASS_EVERY);
        }
    }

    /// One wake-up for every answer of the pass: each client looks for its own.
    fn tell_clients(&mut self) {
        if std::mem::take(&mut self.out.sent)
            && let Err(e) = self.ports.answers.wake()
        {
            self.errors.note("waking the clients", &e);
        }
    }

    fn answer_stats(&mut self) {
        while let Some(request) = self
            .errors
            .received(self.ports.stats_server.receive(), "a stats request")
        {
            let answer = match self.stats_limit.admit(request.origin(), Instant::now()) {
                Ok(()) => {
                    let r = *request.payload();
                    if r.protocol_version != PROTOCOL_VERSION {
                        self.out.rejected += 1;
                    }
                    let who = "steadyd RT loop";
                    steady_ipc::timing::answer(&mut self.out.stats, &r, who, &self.hdr_dir)
                }
                Err(reason) => LoopStats {
                    protocol_version: PROTOCOL_VERSION,
                    result: result_code::RATE_LIMITED,
                    reason: Reason::from_display(&reason),
                    ..LoopStats::default()
                },
            };
            let _ = request.send_copy(answer);
            self.out.sent = true;
        }
    }

    /// Each command a client sent: answered now, or passed to the loop and kept pending.
    fn take_commands(&mut self, stop: &AtomicBool) {
        while let Some(request) = self
            .errors
            .received(self.ports.server.receive(), "a command")
        {
            match self.admit(&request, stop) {
                // The latest snapshot, in every mode (shutting down included).
                Ok(Command::Status) => self.out.answer(&request, Ok(())),
                Ok(_) => match self.pass_to_loop(*request.payload()) {
                    Ok(id) => self.pending.push(Pending {
                        id,
                        request,
                        sent: Instant::now(),
                        reply: None,
                    }),
                    Err(busy) => self.out.answer(&request, Err(busy)),
                },
                Err(refused) => self.out.answer(&request, Err(refused)),
            }
        }
    }

    /// The command a request carries, if taken now: within its client's rate, valid, and
    /// (but for status) neither while the daemon stops nor with every pending slot full.
    fn admit(&mut self, request: &CommandRequest, stop: &AtomicBool) -> Result<Command, Refused> {
        self.command_limit
            .admit(request.origin(), Instant::now())
            .map_err(|reason| Refused {
                code: result_code::RATE_LIMITED,
                reason: reason.to_string(),
            })?;
        let command = crate::request::command(request.payload(), &self.model)
            .inspect_err(|_| self.out.rejected += 1)?;
        if command == Command::Status {
            Ok(command)
        } else if stop.load(Ordering::Relaxed) || self.last_word {
            Err(Refused {
                code: result_code::SHUTTING_DOWN,
                reason: "the daemon is shutting down: nothing done".into(),
            })
        } else if self.pending.len() >= PENDING {
            Err(Refused::busy())
        } else {
            Ok(command)
        }
    }

    /// The request on the link to the loop, under a new id.
    fn pass_to_loop(&mut self, request: DaemonRequest) -> Result<u64, Refused> {
        let id = self.next_id;
        self.next_id += 1;
        match self.ports.commands.send_copy(LinkCommand { id, request }) {
            Ok(_) => {
                if let Err(e) = self.ports.link_in.wake() {
                    self.errors.note("waking the loop's link", &e);
                }
                Ok(id)
            }
            Err(e) => {
                self.errors.note("passing a command to the loop", &e);
                Err(Refused::busy())
            }
        }
    }

    /// Answered once the snapshot of the cycle that took it is in (the reply shows the
    /// state the command left), or as it stands if that snapshot is late.
    fn answer_due(&mut self, done: bool) {
        let mut k = 0;
        while k < self.pending.len() {
            let result = match self.pending[k].reply {
                Some((r, since))
                    if self.out.latest.cycle >= r.cycle
                        || since.elapsed() > SNAPSHOT_WAIT
                        || done =>
                {
                    refusal(&r)
                }
                None if self.pending[k].sent.elapsed() > REPLY_WAIT => Err(unanswered()),
                _ => {
                    k += 1;
                    continue;
                }
            };
            let p = self.pending.remove(k);
            self.out.answer(&p.request, result);
        }
    }

    /// The loop has ended: a command it answered gets that answer; the others it did not
    /// take never will be.
    fn answer_the_rest(mut self) {
        for p in std::mem::take(&mut self.pending) {
            let result = p
                .reply
                .map_or_else(|| Err(Refused::not_taken()), |(r, _)| refusal(&r));
            self.out.answer(&p.request, result);
        }
    }
}

/// Hands a record to the telemetry view, if there is one; a full queue drops it for the
/// view only.
fn relay(view: &mut Option<rtrb::Producer<Relayed>>, item: Relayed) {
    if let Some(view) = view.as_mut() {
        let _ = view.push(item);
    }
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
