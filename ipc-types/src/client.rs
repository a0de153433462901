//! A blocking client for the daemon's and the plant's command services, with a bound on
//! every wait: no daemon running is an error within the timeout, never a hang.

use crate::error::{IpcError, PortKind};
use crate::messages::*;
use crate::names::ServiceNames;
use crate::services::{self, Ipc};
use crate::wakeup::{self, Fanout, WakeListener, Waker};
use iceoryx2::port::client::Client as IoxClient;
use iceoryx2::prelude::*;
use std::cell::RefCell;
use std::time::{Duration, Instant};
use steady_control::cycle::Command;

type Factory<Req, Resp> =
    iceoryx2::service::port_factory::request_response::PortFactory<Ipc, Req, (), Resp, ()>;
type Port<Req, Resp> = IoxClient<Ipc, Req, (), Resp, ()>;
type Opener<Req, Resp> = fn(&Node<Ipc>, &ServiceNames) -> Result<Factory<Req, Resp>, IpcError>;

/// A client port opened when first used, and again until its service exists: a client
/// never makes a service (services::settle), so one started before the daemon or the
/// plant waits for it within its timeout.
struct Lazy<
    Req: std::fmt::Debug + ZeroCopySend + 'static,
    Resp: std::fmt::Debug + ZeroCopySend + 'static,
> {
    open: Opener<Req, Resp>,
    port: RefCell<Option<Port<Req, Resp>>>,
}

impl<Req, Resp> Lazy<Req, Resp>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    Resp: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    fn new(open: Opener<Req, Resp>) -> Self {
        Self {
            open,
            port: RefCell::new(None),
        }
    }

    /// The port, opened now if its service exists; None while it does not.
    fn ensure(&self, node: &Node<Ipc>, names: &ServiceNames) -> Result<bool, IpcError> {
        if self.port.borrow().is_some() {
            return Ok(true);
        }
        let Ok(factory) = (self.open)(node, names) else {
            return Ok(false);
        };
        let port = factory
            .client_builder()
            .create()
            .map_err(IpcError::creating(
                PortKind::Client,
                factory.name().as_str(),
            ))?;
        crate::access::note_port(port.id().value());
        services::share_and_nudge(|| {
            let nudge = factory.client_builder().create().ok()?;
            crate::access::note_port(nudge.id().value());
            Some(nudge)
        });
        *self.port.borrow_mut() = Some(port);
        Ok(true)
    }
}

/// The daemon's wake-ups: a request sent wakes its server, and the server's answers wake
/// this client. Either missing (its slots taken, or no server yet), the client looks for
/// its answer every 0.5 ms instead.
#[derive(Default)]
struct Wakes {
    requests: Option<Waker>,
    answers: Option<WakeListener>,
}

impl Wakes {
    fn open(node: &Node<Ipc>, names: &ServiceNames) -> Self {
        let event = |name: &str, fanout| wakeup::served_event(node, name, fanout).ok();
        let requests = event(&names.daemon_command, Fanout::TO_SERVER)
            .and_then(|e| Waker::on(&e, &names.daemon_command).ok());
        let answers = event(&names.daemon_answers, Fanout::TO_CLIENTS)
            .and_then(|e| WakeListener::on(&e, &names.daemon_answers).ok());
        if answers.is_some() {
            // The server notifies this listener's socket: shared as the ports are.
            services::share_now();
        }
        Self { requests, answers }
    }

    fn complete(&self) -> bool {
        self.requests.is_some() && self.answers.is_some()
    }
}

/// How long a client waits on its listener before it looks again anyway: a wake-up the
/// server could not deliver costs at most this.
const LOOK_AGAIN: Duration = Duration::from_millis(1);

pub struct Clients {
    node: Node<Ipc>,
    wakes: RefCell<Wakes>,
    names: ServiceNames,
    daemon: Lazy<DaemonRequest, DaemonStatus>,
    plant: Lazy<PlantRequest, PlantStatus>,
    daemon_stats: Lazy<StatsRequest, LoopStats>,
    plant_stats: Lazy<StatsRequest, LoopStats>,
    timeout: Duration,
}

/// Why a request got no answer: nothing serves it, or the answer did not come in time.
enum Unanswered {
    NotServed,
    Late,
    Failed(IpcError),
}

impl Clients {
    pub fn new(names: &ServiceNames, timeout: Duration) -> Result<Self, IpcError> {
        // A telemetry view serves none of these: said at once, not after the timeout.
        crate::access::ipc_root().refuse_view()?;
        let clients = Self {
            wakes: RefCell::default(),
            node: services::node("steady-client")?,
            names: names.clone(),
            daemon: Lazy::new(services::daemon_command),
            plant: Lazy::new(services::plant_command),
            daemon_stats: Lazy::new(|node, names| services::loop_stats(node, &names.daemon_stats)),
            plant_stats: Lazy::new(|node, names| services::loop_stats(node, &names.plant_stats)),
            timeout,
        };
        // The daemon's port at once, when it runs: most commands are its.
        clients.daemon.ensure(&clients.node, &clients.names)?;
        Ok(clients)
    }

    /// Sends `request` once its service exists and waits for the answer to it (iceoryx2
    /// pairs each answer with its request), all within the timeout.
    /// The daemon's wake-ups, opened when first needed and again until both are there.
    fn daemon_wakes(&self) -> std::cell::Ref<'_, Wakes> {
        if !self.wakes.borrow().complete() {
            *self.wakes.borrow_mut() = Wakes::open(&self.node, &self.names);
        }
        self.wakes.borrow()
    }

    fn ask<Req, Resp>(
        &self,
        lazy: &Lazy<Req, Resp>,
        request: Req,
        daemon: bool,
    ) -> Result<Resp, Unanswered>
    where
        Req: std::fmt::Debug + ZeroCopySend + Copy + 'static,
        Resp: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    {
        let since = Instant::now();
        while !lazy
            .ensure(&self.node, &self.names)
            .map_err(Unanswered::Failed)?
        {
            if since.elapsed() > self.timeout {
                return Err(Unanswered::NotServed);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let port = lazy.port.borrow();
        let port = port.as_ref().ok_or(Unanswered::NotServed)?;
        let pending = port
            .send_copy(request)
            .map_err(IpcError::sending("a request"))
            .map_err(Unanswered::Failed)?;
        // The plant's services have none.
        let wakes = daemon.then(|| self.daemon_wakes());
        let wakes = wakes.as_deref();
        if let Some(w) = wakes.and_then(|w| w.requests.as_ref()) {
            // Undelivered, the server finds the request on its next look.
            let _ = w.wake();
        }
        loop {
            if let Some(answer) = pending
                .receive()
                .map_err(IpcError::receiving("an answer"))
                .map_err(Unanswered::Failed)?
            {
                return Ok(*answer.payload());
            }
            if since.elapsed() > self.timeout {
                return Err(Unanswered::Late);
            }
            match wakes.and_then(|w| w.answers.as_ref()) {
                Some(l) => {
                    let left = self.timeout.saturating_sub(since.elapsed()).min(LOOK_AGAIN);
                    let deadline = steady_rt::now_ns() + left.as_nanos() as i64;
                    l.wait_until(deadline).map_err(Unanswered::Failed)?;
                }
                None => std::thread::sleep(Duration::from_micros(500)),
            }
        }
    }

    /// An answer, or the sentence for its absence.
    fn answered<Resp>(
        &self,
        who: &'static str,
        answer: Result<Resp, Unanswered>,
    ) -> Result<Resp, IpcError> {
        match answer {
            Ok(answer) => Ok(answer),
            Err(Unanswered::Failed(e)) => Err(e),
            Err(_) => Err(IpcError::NoAnswer {
                who,
                ms: self.timeout.as_millis(),
            }),
        }
    }

    /// Sends a request to the daemon and waits for its answer: the one to this request
    /// (iceoryx2 pairs each answer with its request), never another's.
    pub fn request(&self, command: &Command) -> Result<DaemonStatus, IpcError> {
        self.daemon_raw(DaemonRequest::encode(command))
    }

    /// Sends a request exactly as given (a foreign sender's, wrong version and all).
    pub fn daemon_raw(&self, request: DaemonRequest) -> Result<DaemonStatus, IpcError> {
        match self.ask(&self.daemon, request, true) {
            // The daemon answers every command it took; one the client gave up on may
            // still be applied: say so rather than "timed out".
            Err(Unanswered::Late) if request.kind != crate::messages::daemon_request::STATUS => {
                Err(IpcError::NoReply {
                    ms: self.timeout.as_millis(),
                })
            }
            other => self.answered("steadyd", other),
        }
    }

    /// Sends a request to the plant and waits for its answer.
    pub fn plant(&self, kind: u32, values: [f64; 6]) -> Result<PlantStatus, IpcError> {
        self.plant_raw(PlantRequest::new(kind, values))
    }

    /// Sends a plant request exactly as given (a foreign sender's, for the plant to judge).
    pub fn plant_raw(&self, request: PlantRequest) -> Result<PlantStatus, IpcError> {
        let answer = self.ask(&self.plant, request, false);
        self.answered("steady-plant", answer)
    }

    /// The daemon's timing histograms; `reset` clears them after answering; `hdr_name`
    /// asks the daemon to write them as an HdrHistogram interval log, a new file of that
    /// name in its hdr_dir.
    pub fn stats(&self, reset: bool, hdr_name: Option<&str>) -> Result<LoopStats, IpcError> {
        let answer = self.ask(&self.daemon_stats, StatsRequest::new(reset, hdr_name), true);
        self.answered("steadyd", answer)
    }

    /// The same for the plant's loop.
    pub fn plant_stats(&self, reset: bool, hdr_name: Option<&str>) -> Result<LoopStats, IpcError> {
        let answer = self.ask(&self.plant_stats, StatsRequest::new(reset, hdr_name), false);
        self.answered("steady-plant", answer)
    }
}
