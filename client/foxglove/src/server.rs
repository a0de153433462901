//! The port: accepts connections, lets in whom the door admits (peer.rs), and serves each
//! admitted client in a thread of its own (session.rs). The live loop hands every encoded
//! message to the `Hub`, which queues it for each session subscribed to its channel; a
//! slow client loses its own messages (counted), never anyone else's.

use crate::commands::Call;
use crate::peer::{Door, NotServed};
use crate::protocol::{self, ChannelInfo, ServiceInfo};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::Duration;

/// Connections served at once; more are told so and closed.
pub const MAX_SESSIONS: usize = 16;
/// Refusals under way at once (each finishes a handshake to give its sentence, 5 s at
/// most); connections beyond are closed unanswered.
pub const MAX_REFUSING: usize = 8;
/// Messages queued for one client before its newest are dropped (a second of /pose).
pub const QUEUE_MESSAGES: usize = 4096;

/// What every session serves.
pub struct Site {
    pub name: String,
    pub channels: Vec<ChannelInfo>,
    /// Empty when read-only.
    pub services: Vec<ServiceInfo>,
    /// The thread that sends commands to the daemon, with `--allow-commands`.
    pub commands: Option<mpsc::Sender<Call>>,
    pub urdf: String,
    /// None beyond loopback: whoever reaches the port (said at start).
    pub door: Option<Door>,
    pub session_id: String,
}

/// One session's subscriptions and queue, as the live loop sees them.
pub struct Outbox {
    /// (subscription id, channel id).
    pub subscriptions: Mutex<Vec<(u32, u32)>>,
    pub frames: mpsc::SyncSender<Vec<u8>>,
    pub dropped: AtomicU64,
}

#[derive(Default)]
pub struct Hub {
    sessions: Mutex<Vec<Arc<Outbox>>>,
}

impl Hub {
    /// Queues `payload` for every subscription to `channel_id`.
    pub fn publish(&self, channel_id: u32, log_time_ns: u64, payload: &[u8]) {
        let sessions = self.sessions.lock().unwrap_or_else(|e| e.into_inner());
        for outbox in sessions.iter() {
            let subscriptions = outbox
                .subscriptions
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            for &(subscription, _) in subscriptions.iter().filter(|(_, c)| *c == channel_id) {
                let frame = protocol::message_data(subscription, log_time_ns, payload);
                if outbox.frames.try_send(frame).is_err() {
                    outbox.dropped.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
    }

    /// Whether any session subscribes to anything (else encoding is skipped).
    pub fn any_subscription(&self) -> bool {
        let sessions = self.sessions.lock().unwrap_or_else(|e| e.into_inner());
        sessions.iter().any(|o| {
            !o.subscriptions
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .is_empty()
        })
    }

    pub(crate) fn join(&self, outbox: Arc<Outbox>) {
        self.sessions
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(outbox);
    }

    pub(crate) fn leave(&self, outbox: &Arc<Outbox>) {
        self.sessions
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|o| !Arc::ptr_eq(o, outbox));
    }
}

/// The listening port and its threads.
pub struct Server {
    pub port: u16,
    pub hub: Arc<Hub>,
    stop: Arc<AtomicBool>,
    accept: JoinHandle<()>,
}

impl Server {
    pub fn start(bind: &str, port: u16, site: Site) -> std::io::Result<Self> {
        let listener = TcpListener::bind((bind, port))?;
        listener.set_nonblocking(true)?;
        let port = listener.local_addr()?.port();
        let hub = Arc::new(Hub::default());
        let stop = Arc::new(AtomicBool::new(false));
        let accept = {
            let (hub, stop, site) = (Arc::clone(&hub), Arc::clone(&stop), Arc::new(site));
            std::thread::Builder::new()
                .name("foxglove-accept".into())
                .spawn(move || accept_until_stopped(&listener, &site, &hub, &stop))?
        };
        Ok(Self {
            port,
            hub,
            stop,
            accept,
        })
    }

    /// Closes every session and the port.
    pub fn stop(self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.accept.join();
    }
}

fn accept_until_stopped(
    listener: &TcpListener,
    site: &Arc<Site>,
    hub: &Arc<Hub>,
    stop: &Arc<AtomicBool>,
) {
    let serving = Arc::new(AtomicUsize::new(0));
    let refusing = Arc::new(AtomicUsize::new(0));
    let mut dropped: u64 = 0;
    let mut threads: Vec<JoinHandle<()>> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        let (stream, peer) = match listener.accept() {
            Ok(accepted) => accepted,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
                continue;
            }
            Err(e) => {
                eprintln!("steadyctl foxglove: accept: {e}");
                std::thread::sleep(Duration::from_millis(100));
                continue;
            }
        };
        threads.retain(|t| !t.is_finished());
        // Who it is, before any thread or handshake is spent on it.
        let uid = site.door.as_ref().and_then(|_| {
            stream
                .local_addr()
                .ok()
                .and_then(|local| crate::peer::peer_uid(peer, local))
        });
        let admitted = match &site.door {
            Some(door) => door.admit(uid),
            None => Ok(()),
        };
        let (verdict, count) = match admitted {
            Ok(()) if serving.load(Ordering::SeqCst) < MAX_SESSIONS => (Ok(()), &serving),
            Ok(()) => (Err(NotServed::Full(MAX_SESSIONS)), &refusing),
            Err(sentence) => (Err(sentence), &refusing),
        };
        // A flood of refused peers gets no thread and no sentence: the port stays the
        // admitted users'.
        if verdict.is_err() && refusing.load(Ordering::SeqCst) >= MAX_REFUSING {
            dropped += 1;
            if dropped.is_power_of_two() {
                eprintln!(
                    "steadyctl foxglove: {dropped} connections closed unanswered while {MAX_REFUSING} refusals were under way"
                );
            }
            continue;
        }
        count.fetch_add(1, Ordering::SeqCst);
        let count = Arc::clone(count);
        let (site, hub, stop) = (Arc::clone(site), Arc::clone(hub), Arc::clone(stop));
        let spawned = std::thread::Builder::new()
            .name("foxglove-client".into())
            .spawn(move || {
                crate::session::run(stream, peer, uid, verdict, &site, &hub, &stop);
                count.fetch_sub(1, Ordering::SeqCst);
            });
        match spawned {
            Ok(handle) => threads.push(handle),
            Err(e) => eprintln!("steadyctl foxglove: no thread for {peer}: {e}"),
        }
    }
    for thread in threads {
        let _ = thread.join();
    }
}
