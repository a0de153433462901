//! The port: accepts connections, lets in whom the door admits (peer.rs), and serves each
//! admitted client in a thread of its own (session.rs). The live loop hands every encoded
//! message to the `Hub`, which queues it for each session subscribed to its channel; a
//! slow client loses its own messages (counted), never anyone else's.

use crate::commands::Call;
use crate::peer::Door;
use crate::protocol::{self, ChannelInfo, ServiceInfo};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::Duration;

/// Connections served at once; more are told so and closed.
pub const MAX_SESSIONS: usize = 16;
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
    let live = Arc::new(AtomicUsize::new(0));
    let mut sessions: Vec<JoinHandle<()>> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                sessions.retain(|s| !s.is_finished());
                let (site, hub, stop, live) = (
                    Arc::clone(site),
                    Arc::clone(hub),
                    Arc::clone(stop),
                    Arc::clone(&live),
                );
                let spawned = std::thread::Builder::new()
                    .name("foxglove-client".into())
                    .spawn(move || serve_connection(stream, peer, &site, &hub, &stop, &live));
                match spawned {
                    Ok(handle) => sessions.push(handle),
                    Err(e) => eprintln!("steadyctl foxglove: no thread for {peer}: {e}"),
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => {
                eprintln!("steadyctl foxglove: accept: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
    for session in sessions {
        let _ = session.join();
    }
}

fn serve_connection(
    stream: TcpStream,
    peer: SocketAddr,
    site: &Site,
    hub: &Hub,
    stop: &AtomicBool,
    live: &AtomicUsize,
) {
    let uid = stream
        .local_addr()
        .ok()
        .and_then(|local| crate::peer::peer_uid(peer, local));
    let verdict = match &site.door {
        Some(door) => door.admit(uid),
        None => Ok(()),
    };
    let count = live.fetch_add(1, Ordering::SeqCst) + 1;
    let verdict = verdict.and_then(|()| {
        if count > MAX_SESSIONS {
            Err(format!(
                "{MAX_SESSIONS} clients are served already: refused"
            ))
        } else {
            Ok(())
        }
    });
    crate::session::run(stream, peer, uid, verdict, site, hub, stop);
    live.fetch_sub(1, Ordering::SeqCst);
}
