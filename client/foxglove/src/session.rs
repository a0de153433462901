//! One client's connection: the handshake (either name of the protocol), a refusal with
//! its sentence in the close frame, or the session: what is served is advertised, the
//! client's subscriptions fill its queue, its service calls go to the daemon and back.

use crate::commands::{self, CallError};
use crate::deadline::Deadlined;
use crate::peer::NotServed;
use crate::protocol::{self, ClientMessage, Malformed};
use crate::server::{Hub, Outbox, QUEUE_MESSAGES, Site};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;
use steady_ipc::DaemonStatus;
use steady_ipc::access::user_name;
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::HeaderValue;
use tungstenite::protocol::WebSocketConfig;
use tungstenite::protocol::frame::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Error, Message, WebSocket};

/// How long a client may take over its whole handshake, over a refusal's close, and over
/// taking what one pass of its session sends.
const HANDSHAKE_WAIT: Duration = Duration::from_secs(5);
const REFUSAL_WAIT: Duration = Duration::from_secs(1);
const WRITE_WAIT: Duration = Duration::from_secs(2);
/// Queued messages sent in one pass, so that the pass ends (and sees a stop) even when a
/// client reads just as fast as its channels fill.
const FRAMES_PER_PASS: usize = 512;
/// How often an idle session looks at its queue.
const POLL: Duration = Duration::from_millis(2);
/// A client's messages are small (subscriptions, calls): anything bigger is refused.
const MAX_CLIENT_MESSAGE: usize = 64 * 1024;
/// Calls of one client waiting for the daemon at once.
const MAX_PENDING_CALLS: usize = 8;
/// Subscriptions of one client (there are 11 channels).
const MAX_SUBSCRIPTIONS: usize = 64;

type Answer = mpsc::Receiver<Result<DaemonStatus, CallError>>;

struct Pending {
    service_id: u32,
    call_id: u32,
    answer: Answer,
}

pub fn run(
    stream: TcpStream,
    peer: SocketAddr,
    uid: Option<u32>,
    verdict: Result<(), NotServed>,
    site: &Site,
    hub: &Hub,
    stop: &AtomicBool,
) {
    let who = uid.map_or_else(
        || peer.to_string(),
        |uid| format!("{} ({peer})", user_name(uid)),
    );
    let Some(mut socket) = handshake(stream, &who) else {
        return;
    };
    if let Err(sentence) = verdict {
        eprintln!("steadyctl foxglove: refused {who}: {sentence}");
        refuse(&mut socket, &sentence.to_string());
        return;
    }
    let (frames, queue) = mpsc::sync_channel(QUEUE_MESSAGES);
    let outbox = Arc::new(Outbox {
        subscriptions: Mutex::new(Vec::new()),
        frames,
        dropped: AtomicU64::new(0),
    });
    hub.join(Arc::clone(&outbox));
    let mut session = Session {
        socket,
        site,
        outbox: &outbox,
        pending: Vec::new(),
        who: &who,
    };
    let ended = session.serve(&queue, stop);
    hub.leave(&outbox);
    let dropped = outbox.dropped.load(Ordering::Relaxed);
    if let Err(e) = ended {
        eprintln!("steadyctl foxglove: {who} ended: {e} ({dropped} messages dropped for it)");
    }
}

fn handshake(stream: TcpStream, who: &str) -> Option<WebSocket<Deadlined>> {
    let timeouts = stream
        .set_read_timeout(Some(Duration::from_secs(1)))
        .and_then(|()| stream.set_write_timeout(Some(WRITE_WAIT)))
        .and_then(|()| stream.set_nodelay(true));
    if let Err(e) = timeouts {
        eprintln!("steadyctl foxglove: {who}: {e}");
        return None;
    }
    let choose = |request: &Request, mut response: Response| -> Result<Response, ErrorResponse> {
        let offered = request
            .headers()
            .get_all("sec-websocket-protocol")
            .iter()
            .flat_map(|h| h.to_str().unwrap_or_default().split(','));
        match protocol::choose_subprotocol(offered) {
            Some(chosen) => {
                response
                    .headers_mut()
                    .insert("sec-websocket-protocol", HeaderValue::from_static(chosen));
                Ok(response)
            }
            None => {
                let mut refusal = ErrorResponse::new(Some(format!(
                    "offer one of the WebSocket subprotocols {}: no other is served",
                    protocol::SUBPROTOCOLS.join(", ")
                )));
                *refusal.status_mut() = tungstenite::http::StatusCode::BAD_REQUEST;
                Err(refusal)
            }
        }
    };
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_CLIENT_MESSAGE))
        .max_frame_size(Some(MAX_CLIENT_MESSAGE));
    let mut stream = Deadlined::new(stream);
    stream.set(Some(HANDSHAKE_WAIT));
    // A read that times out (1 s) interrupts the handshake; it goes on until the deadline.
    let mut attempt = tungstenite::accept_hdr_with_config(stream, choose, Some(config));
    loop {
        match attempt {
            Ok(mut socket) => {
                socket.get_mut().set(None);
                let _ = socket.get_ref().stream.set_read_timeout(Some(POLL));
                return Some(socket);
            }
            Err(tungstenite::HandshakeError::Interrupted(mid)) => attempt = mid.handshake(),
            Err(tungstenite::HandshakeError::Failure(e)) => {
                eprintln!("steadyctl foxglove: no WebSocket with {who}: {e}");
                return None;
            }
        }
    }
}

/// The sentence in a close frame (at most 123 bytes), then the close handshake: a second
/// at most, whatever the peer sends meanwhile (none of it is acted on).
fn refuse(socket: &mut WebSocket<Deadlined>, sentence: &str) {
    let mut reason = sentence.to_string();
    while reason.len() > 123 {
        reason.pop();
    }
    socket.get_mut().set(Some(REFUSAL_WAIT));
    let _ = socket.close(Some(CloseFrame {
        code: CloseCode::Policy,
        reason: reason.into(),
    }));
    while socket.read().is_ok() {}
    let _ = socket.get_ref().stream.shutdown(std::net::Shutdown::Both);
}

struct Session<'a> {
    socket: WebSocket<Deadlined>,
    site: &'a Site,
    outbox: &'a Outbox,
    pending: Vec<Pending>,
    who: &'a str,
}

fn would_block(e: &Error) -> bool {
    matches!(e, Error::Io(io) if matches!(io.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut))
}

impl Session<'_> {
    fn serve(&mut self, queue: &mpsc::Receiver<Vec<u8>>, stop: &AtomicBool) -> Result<(), Error> {
        let site = self.site;
        let capabilities: Vec<&str> = if site.services.is_empty() {
            vec!["assets"]
        } else {
            vec!["assets", "services"]
        };
        let encodings: &[&str] = if site.services.is_empty() {
            &[]
        } else {
            &["json"]
        };
        self.text(protocol::server_info(
            &site.name,
            &capabilities,
            encodings,
            &site.session_id,
        ))?;
        self.text(protocol::advertise(&site.channels))?;
        if !site.services.is_empty() {
            self.text(protocol::advertise_services(&site.services))?;
        }
        self.socket.flush()?;
        loop {
            // What this pass sends must be taken within WRITE_WAIT, or the client is
            // dropped: it no longer reads.
            self.socket.get_mut().set(Some(WRITE_WAIT));
            if stop.load(Ordering::Relaxed) {
                let _ = self.socket.close(None);
                let _ = self.socket.flush();
                return Ok(());
            }
            for frame in queue.try_iter().take(FRAMES_PER_PASS) {
                self.socket.write(Message::binary(frame))?;
            }
            self.answer_pending()?;
            match self.socket.flush() {
                Err(e) if !would_block(&e) => return Err(e),
                _ => {}
            }
            self.socket.get_mut().set(None);
            match self.socket.read() {
                Ok(Message::Text(text)) => {
                    let asked = protocol::parse_text(&text);
                    self.handle(asked)?;
                }
                Ok(Message::Binary(bytes)) => {
                    let asked = protocol::parse_binary(&bytes);
                    self.handle(asked)?;
                }
                Ok(_) => {}
                Err(e) if would_block(&e) => {}
                Err(Error::ConnectionClosed | Error::AlreadyClosed) => return Ok(()),
                Err(e) => return Err(e),
            }
        }
    }

    fn text(&mut self, text: String) -> Result<(), Error> {
        self.socket.write(Message::text(text))
    }

    fn handle(&mut self, asked: Result<ClientMessage, Malformed>) -> Result<(), Error> {
        match asked {
            Ok(ClientMessage::Subscribe(pairs)) => self.subscribe(&pairs),
            Ok(ClientMessage::Unsubscribe(ids)) => {
                self.outbox
                    .subscriptions
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .retain(|(s, _)| !ids.contains(s));
                Ok(())
            }
            Ok(ClientMessage::FetchAsset { uri, request_id }) => {
                let answer = if uri == steady_record::urdf::URL {
                    protocol::fetch_asset_response(request_id, Ok(self.site.urdf.as_bytes()))
                } else {
                    let reason =
                        format!("no asset {uri}: steady serves {}", steady_record::urdf::URL);
                    protocol::fetch_asset_response(request_id, Err(&reason))
                };
                self.socket.write(Message::binary(answer))
            }
            Ok(ClientMessage::ServiceCall {
                service_id,
                call_id,
                encoding,
                payload,
            }) => match self.call(service_id, &encoding, &payload) {
                Ok(answer) => {
                    self.pending.push(Pending {
                        service_id,
                        call_id,
                        answer,
                    });
                    Ok(())
                }
                Err(reason) => self.text(protocol::service_call_failure(
                    service_id,
                    call_id,
                    &reason.to_string(),
                )),
            },
            Err(reason) => self.text(protocol::status(2, &format!("{reason}: ignored"))),
        }
    }

    fn subscribe(&mut self, pairs: &[(u32, u32)]) -> Result<(), Error> {
        let unknown: Vec<u32> = pairs
            .iter()
            .map(|&(_, channel)| channel)
            .filter(|c| !self.site.channels.iter().any(|info| info.id == *c))
            .collect();
        let mut over = 0;
        {
            let mut subscriptions = self
                .outbox
                .subscriptions
                .lock()
                .unwrap_or_else(|e| e.into_inner());
            for &(id, channel) in pairs.iter().filter(|(_, c)| !unknown.contains(c)) {
                subscriptions.retain(|(s, _)| *s != id);
                if subscriptions.len() < MAX_SUBSCRIPTIONS {
                    subscriptions.push((id, channel));
                } else {
                    over += 1;
                }
            }
        }
        if !unknown.is_empty() {
            self.text(protocol::status(
                2,
                &format!("channels {unknown:?} are not advertised: not subscribed"),
            ))?;
        }
        if over > 0 {
            self.text(protocol::status(
                2,
                &format!(
                    "{over} subscriptions past {MAX_SUBSCRIPTIONS} per client: not subscribed"
                ),
            ))?;
        }
        Ok(())
    }

    /// The call sent to the daemon's command thread, or why not.
    fn call(
        &mut self,
        service_id: u32,
        encoding: &str,
        payload: &[u8],
    ) -> Result<Answer, CallError> {
        let (Some(sender), Some(service)) = (
            &self.site.commands,
            self.site.services.iter().find(|s| s.id == service_id),
        ) else {
            return Err(if self.site.commands.is_none() {
                CallError::ReadOnly
            } else {
                CallError::NotAdvertised(service_id)
            });
        };
        if encoding != "json" {
            return Err(CallError::Encoding(encoding.into()));
        }
        if self.pending.len() >= MAX_PENDING_CALLS {
            return Err(CallError::TooManyWaiting(MAX_PENDING_CALLS));
        }
        let request = commands::request(service.name, payload)?;
        eprintln!(
            "steadyctl foxglove: {} asks {} {:?}",
            self.who, service.name, request
        );
        let (reply, answer) = mpsc::sync_channel(1);
        sender
            .send((request, reply))
            .map_err(|_| CallError::ThreadEnded)?;
        Ok(answer)
    }

    fn answer_pending(&mut self) -> Result<(), Error> {
        let mut i = 0;
        while i < self.pending.len() {
            let outcome = match self.pending[i].answer.try_recv() {
                Err(mpsc::TryRecvError::Empty) => {
                    i += 1;
                    continue;
                }
                Err(mpsc::TryRecvError::Disconnected) => Err(CallError::ThreadEnded),
                Ok(answer) => commands::outcome(answer),
            };
            let Pending {
                service_id,
                call_id,
                ..
            } = self.pending.swap_remove(i);
            match outcome {
                Ok(json) => self
                    .socket
                    .write(Message::binary(protocol::service_call_response(
                        service_id, call_id, &json,
                    )))?,
                Err(reason) => self.text(protocol::service_call_failure(
                    service_id,
                    call_id,
                    &reason.to_string(),
                ))?,
            }
        }
        Ok(())
    }
}
