//! The bridge's queryables: each query answered from the daemon's or the plant's command
//! and stats services, as any local client asks them. The queries of every key come in
//! on one channel, so the thread that answers sleeps until one arrives.

use crate::RemoteError;
use crate::keys::Keys;
use crate::ros2::services::{self as ros2_services, Incoming, Ros2Request};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::time::Duration;
use steady_ipc::client::Clients;
use steady_ipc::{
    Command, DaemonRequest, IpcError, PROTOCOL_VERSION, PlantRequest, ServiceNames, plant_request,
};
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::query::{Query, Queryable};

/// How often the answering thread looks at `stop` while no query comes.
const STOP_CHECK: Duration = Duration::from_millis(100);

/// Requests waiting for the daemon at most: each takes a round trip, so a flood is
/// answered "busy" at once rather than queued to be carried out seconds late.
pub const REQUESTS_WAITING: usize = 64;

/// What a query asks, by the key it came on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Asked {
    Status,
    Stats { plant: bool },
    PlantStatus,
    Command,
    PlantCommand,
}

/// A request as it comes to the answering thread: a query on one of steady's keys, or
/// a ROS 2 service call or goal (ros2/services.rs).
pub enum Request {
    Native(Asked, Query),
    Ros2(Ros2Request, String, Incoming),
}

/// The declared queryables (undeclared when dropped) and the channel their queries come
/// on, where the ROS 2 services' come too.
pub struct Queryables {
    _declared: Vec<Queryable<()>>,
    requests: SyncSender<Request>,
    queries: Receiver<Request>,
}

/// Hands a request to the answering thread, or refuses it at once when
/// `REQUESTS_WAITING` already wait (a goal, which has no reply, is dropped and logged).
pub fn enqueue(sender: &SyncSender<Request>, request: Request) {
    let full = match sender.try_send(request) {
        Ok(()) => return,
        // The receiver gone: the bridge is ending, the request goes unanswered.
        Err(TrySendError::Disconnected(_)) => return,
        Err(TrySendError::Full(r)) => r,
    };
    let busy = format!("the bridge is busy: {REQUESTS_WAITING} requests wait for the daemon");
    match full {
        Request::Native(_, query) | Request::Ros2(_, _, Incoming::Call(query)) => {
            let _ = query.reply_err(busy).wait();
        }
        Request::Ros2(_, caller, Incoming::Goal(_)) => {
            eprintln!("steadyctl remote: a set-point goal from {caller} dropped: {busy}");
        }
    }
}

/// What the queries asked, for the bridge's last line.
#[derive(Debug, Default, Clone, Copy)]
pub struct Answered {
    pub queries: u64,
    pub commands: u64,
}

/// The schema of a reply: one of the daemon's or the plant's messages, its bytes as
/// docs/ipc.md lays them out.
pub fn encoding(message: &str) -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(format!("steady.{message}/{PROTOCOL_VERSION}"))
}

impl Queryables {
    /// Declares the read-only keys, and the command keys with `allow_commands`.
    pub fn declare(
        session: &zenoh::Session,
        keys: &Keys,
        allow_commands: bool,
    ) -> Result<Self, RemoteError> {
        let (sender, queries) = mpsc::sync_channel(REQUESTS_WAITING);
        let mut asked = vec![
            (keys.status(), Asked::Status),
            (keys.stats(false), Asked::Stats { plant: false }),
            (keys.stats(true), Asked::Stats { plant: true }),
            (keys.plant_status(), Asked::PlantStatus),
        ];
        if allow_commands {
            asked.push((keys.commands(), Asked::Command));
            asked.push((keys.plant_commands(), Asked::PlantCommand));
        }
        let mut declared = Vec::new();
        for (key, what) in asked {
            let sender = sender.clone();
            declared.push(
                session
                    .declare_queryable(key)
                    .callback(move |query| enqueue(&sender, Request::Native(what, query)))
                    .wait()?,
            );
        }
        Ok(Self {
            _declared: declared,
            requests: sender,
            queries,
        })
    }

    /// Where other requests join these, to be answered on the same thread.
    pub fn requests(&self) -> SyncSender<Request> {
        self.requests.clone()
    }

    /// Answers every query until `stop`.
    pub fn answer(
        &self,
        names: &ServiceNames,
        timeout: Duration,
        keys: &Keys,
        stop: &AtomicBool,
    ) -> Result<Answered, RemoteError> {
        let clients = Clients::new(names, timeout)?;
        let mut answered = Answered::default();
        while !stop.load(Ordering::Relaxed) {
            let (what, query) = match self.queries.recv_timeout(STOP_CHECK) {
                Ok(Request::Native(what, query)) => (what, query),
                Ok(Request::Ros2(request, caller, incoming)) => {
                    answered.queries += 1;
                    answered.commands += 1;
                    ros2_services::answer(&clients, request, &caller, incoming);
                    continue;
                }
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => break,
            };
            answered.queries += 1;
            match what {
                Asked::Status => reply(&query, "DaemonStatus", clients.request(&Command::Status)),
                Asked::Stats { plant } => {
                    let stats = if plant {
                        clients.plant_stats(false, None)
                    } else {
                        clients.stats(false, None)
                    };
                    reply(&query, "LoopStats", stats)
                }
                Asked::PlantStatus => reply(
                    &query,
                    "PlantStatus",
                    clients.plant(plant_request::STATUS, [0.0; 6]),
                ),
                Asked::Command => {
                    answered.commands += 1;
                    command(keys, &clients, &query)
                }
                Asked::PlantCommand => {
                    answered.commands += 1;
                    plant_command(keys, &clients, &query)
                }
            }
        }
        Ok(answered)
    }
}

/// A message's bytes, and how to put it in the log.
trait Message: Sized {
    const NAME: &'static str;
    fn bytes(&self) -> &[u8];
    fn outcome(&self) -> String;
}

macro_rules! message {
    ($t:ty, $name:literal) => {
        impl Message for $t {
            const NAME: &'static str = $name;
            fn bytes(&self) -> &[u8] {
                self.as_bytes()
            }
            fn outcome(&self) -> String {
                format!("result {} {}", self.result, self.reason.text())
            }
        }
    };
}

message!(steady_ipc::DaemonStatus, "DaemonStatus");
message!(steady_ipc::PlantStatus, "PlantStatus");
message!(steady_ipc::LoopStats, "LoopStats");

fn reply<M: Message>(query: &Query, name: &str, answer: Result<M, IpcError>) {
    let _ = match answer {
        Ok(m) => query
            .reply(query.key_expr().clone(), m.bytes().to_vec())
            .encoding(encoding(name))
            .wait(),
        Err(e) => query.reply_err(e.to_string()).wait(),
    };
}

/// The sender's name (access control lets only that certificate query its key) and the
/// request's bytes.
fn sender_and_bytes(keys: &Keys, query: &Query) -> (String, Vec<u8>) {
    let key = query.key_expr().to_string();
    let sender = keys.sender(&key).unwrap_or("?").to_string();
    let bytes = query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default();
    (sender, bytes)
}

/// A request that is not one, refused with the reason and logged.
fn malformed(query: &Query, sender: &str, e: steady_ipc::WrongSize) {
    eprintln!("steadyctl remote: a command from {sender} refused: {e}");
    let _ = query.reply_err(e.to_string()).wait();
}

/// Logs who asked what and what came of it, then answers.
fn logged<M: Message>(query: &Query, sender: &str, what: String, answer: Result<M, IpcError>) {
    match &answer {
        Ok(m) => eprintln!("steadyctl remote: {what} from {sender}: {}", m.outcome()),
        Err(e) => eprintln!("steadyctl remote: {what} from {sender}: {e}"),
    }
    reply(query, M::NAME, answer);
}

/// A command to the daemon, validated there as any local client's.
fn command(keys: &Keys, clients: &Clients, query: &Query) {
    let (sender, bytes) = sender_and_bytes(keys, query);
    match DaemonRequest::read_bytes(&bytes) {
        Ok(r) => logged(
            query,
            &sender,
            format!("command kind {}", r.kind),
            clients.daemon_raw(r),
        ),
        Err(e) => malformed(query, &sender, e),
    }
}

/// A simulation event to the plant, which refuses it on hardware.
fn plant_command(keys: &Keys, clients: &Clients, query: &Query) {
    let (sender, bytes) = sender_and_bytes(keys, query);
    match PlantRequest::read_bytes(&bytes) {
        Ok(r) => logged(
            query,
            &sender,
            format!("plant command kind {}", r.kind),
            clients.plant_raw(r),
        ),
        Err(e) => malformed(query, &sender, e),
    }
}
