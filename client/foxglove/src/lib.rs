//! `steadyctl foxglove`: the running daemon, live, in the Foxglove app, over the Foxglove
//! WebSocket protocol (`foxglove.sdk.v1`, and its older name `foxglove.websocket.v1`). The
//! server is steady's own (server.rs, session.rs, protocol.rs) because the SDK's does not
//! show who connected: on loopback the port admits only users the IPC root admits
//! (peer.rs). The channels are the recording's, encoded by the same code
//! (steady_record::channels: topics, protobuf schemas, messages), the arm in 3D among them:
//! `/tf` (a frame per link, the set-point) and `/scene` (the learned force as an arrow, the
//! set-point as a sphere), and the PHANTOM's URDF on `/robot_description` (also served as
//! an asset). Read-only unless `allow_commands` (commands.rs). The telemetry is the
//! daemon's here (`serve`) or any `TelemetrySource`'s, a remote bridge's say, read-only
//! (`serve_from`; source.rs). docs/foxglove.md.

pub mod commands;
mod deadline;
pub mod peer;
pub mod protocol;
pub mod server;
mod session;
mod source;

use protocol::ChannelInfo;
use server::{Hub, Server, Site};
use source::DaemonTelemetry;
pub use source::TelemetrySource;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::IpcError;
use steady_ipc::services;
use steady_ipc::{PROTOCOL_VERSION, ServiceNames, Telemetry};
use steady_record::channels::{self as ch, CycleEncoder};
use steady_record::{arm, urdf};

/// Why the server could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    #[error("cannot serve on {bind}:{port}: {reason}")]
    Bind {
        bind: String,
        port: u16,
        reason: String,
    },
    #[error(
        "--allow-commands with --bind {bind} would hand the arm to anyone who reaches the port (the Foxglove protocol has no authentication here): refused; commands are served on a loopback address only"
    )]
    CommandsBeyondLoopback { bind: String },
    #[error("no telemetry under prefix '{prefix}' within {wait_s} s: is steadyd running?")]
    NoDaemon { prefix: String, wait_s: f64 },
    #[error("no telemetry from {origin} within {wait_s} s: does it serve that arm?")]
    NoTelemetry { origin: String, wait_s: f64 },
    /// A source other than the daemon's service (a bridge) failed.
    #[error("{origin}: {reason}")]
    Source { origin: String, reason: String },
    #[error("{0}")]
    Ipc(String),
    /// A step on the IPC path (a node, a port, a receive) failed.
    #[error(transparent)]
    Iceoryx(#[from] IpcError),
}

pub struct Options {
    pub names: ServiceNames,
    pub bind: String,
    /// 0: any free port (the one taken is passed to `on_listening`).
    pub port: u16,
    pub allow_commands: bool,
    /// A command's wait for the daemon's answer.
    pub timeout: Duration,
    /// How long to wait for the daemon's telemetry at start.
    pub wait_for_daemon: Duration,
}

/// What a session served.
#[derive(Debug, Clone, Copy, Default)]
pub struct Served {
    pub records: u64,
    pub rejected: u64,
}

/// The recording's channels, with their schemas, ids from 1.
fn recording_channels() -> Vec<ChannelInfo> {
    ch::channels()
        .into_iter()
        .zip(1..)
        .map(|(c, id)| ChannelInfo {
            id,
            topic: c.topic,
            encoding: c.message_encoding.to_string(),
            schema_name: c.schema.name,
            schema_encoding: c.schema.encoding,
            schema: c.schema.data.into_owned(),
        })
        .collect()
}

/// One telemetry record on every channel, at its cycle's time, as a recording writes it.
struct Live {
    channel_ids: BTreeMap<&'static str, u32>,
    encoder: CycleEncoder,
    /// CLOCK_REALTIME minus CLOCK_MONOTONIC: telemetry carries the monotonic clock.
    realtime_offset_ns: i64,
}

impl Live {
    fn publish(&mut self, hub: &Hub, t: &Telemetry, fault_reason: impl FnOnce() -> String) {
        let log_time = (t.time_ns as i64 + self.realtime_offset_ns).max(0) as u64;
        let ids = &self.channel_ids;
        let _ = self
            .encoder
            .encode(t, log_time, fault_reason, |topic, bytes| {
                if let Some(&id) = ids.get(topic) {
                    hub.publish(id, log_time, bytes);
                }
                Ok::<(), ()>(())
            });
    }
}

pub use steady_ipc::access::is_loopback;

/// Serves until `stop` is set. `on_listening` is told the port once clients may connect.
pub fn serve(
    o: &Options,
    stop: &AtomicBool,
    on_listening: impl FnOnce(u16),
) -> Result<Served, FoxgloveError> {
    // Checked before anything is opened.
    if !is_loopback(&o.bind) && o.allow_commands {
        return Err(FoxgloveError::CommandsBeyondLoopback {
            bind: o.bind.clone(),
        });
    }
    say_if_beyond_loopback(&o.bind);
    // The daemon's telemetry first: without it there is nothing to serve.
    let node = services::node("steadyctl-foxglove")?;
    let telemetry = services::open_within(o.wait_for_daemon, || {
        services::subscriber(&services::telemetry(&node, &o.names)?, 4096)
    })
    .map_err(|_| FoxgloveError::NoDaemon {
        prefix: o.names.prefix.clone(),
        wait_s: o.wait_for_daemon.as_secs_f64(),
    })?;
    let mut source = DaemonTelemetry {
        names: &o.names,
        telemetry,
        status: None,
        _node: node,
    };
    let door = door(&o.bind)?;
    let sender = if o.allow_commands {
        Some(
            commands::start_sender(o.names.clone(), o.timeout)
                .map_err(|e| FoxgloveError::Ipc(format!("cannot start the command thread: {e}")))?,
        )
    } else {
        None
    };
    let mut site = read_only_site(format!("steady (prefix '{}')", o.names.prefix), door);
    if let Some((sender, _)) = &sender {
        site.services = commands::service_infos();
        site.commands = Some(sender.clone());
    }
    let served = serve_site(&mut source, site, &o.bind, o.port, stop, on_listening);
    if let Some((sender, thread)) = sender {
        drop(sender);
        let _ = thread.join();
    }
    served
}

/// Where `serve_from` listens, and how long it waits for the source's first record.
pub struct ViewOptions {
    pub bind: String,
    /// 0: any free port (the one taken is passed to `on_listening`).
    pub port: u16,
    pub wait_for_telemetry: Duration,
}

/// Serves what `source` brings (a remote bridge's cycles), read-only, until `stop` is
/// set; as `serve` does the daemon's. On loopback the port admits only this user (and
/// root): what the source brings is this user's, fetched with this user's certificate.
pub fn serve_from(
    source: &mut dyn TelemetrySource,
    o: &ViewOptions,
    stop: &AtomicBool,
    on_listening: impl FnOnce(u16),
) -> Result<Served, FoxgloveError> {
    say_if_beyond_loopback(&o.bind);
    if !first_within(source, o.wait_for_telemetry, stop)? {
        return Ok(Served::default());
    }
    let origin = source.origin();
    let door = is_loopback(&o.bind).then(|| peer::Door::this_user(format!("the view of {origin}")));
    let site = read_only_site(format!("steady ({origin})"), door);
    serve_site(source, site, &o.bind, o.port, stop, on_listening)
}

/// Beyond loopback no door guards the port: said at start, as the operator's only warning.
fn say_if_beyond_loopback(bind: &str) {
    if !is_loopback(bind) {
        eprintln!(
            "steadyctl foxglove: serving read-only on {bind}: anyone who reaches this port sees the arm's telemetry and its faults"
        );
    }
}

/// Waits for the source's first record (dropped: no client is connected yet); false if
/// stopped meanwhile. A bridge that serves no such arm is silent, not refused.
fn first_within(
    source: &mut dyn TelemetrySource,
    wait: Duration,
    stop: &AtomicBool,
) -> Result<bool, FoxgloveError> {
    let since = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        if source.try_next()?.is_some() {
            return Ok(true);
        }
        if since.elapsed() > wait {
            return Err(FoxgloveError::NoTelemetry {
                origin: source.origin(),
                wait_s: wait.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(false)
}

/// What every session serves, no services yet.
fn read_only_site(name: String, door: Option<peer::Door>) -> Site {
    Site {
        name,
        channels: recording_channels(),
        services: Vec::new(),
        commands: None,
        urdf: urdf::phantom(&arm::Links::of_the_model()),
        door,
        session_id: steady_rt::now_ns().to_string(),
    }
}

/// Opens the port for `site` and relays `source` to it until `stop` is set.
fn serve_site(
    source: &mut dyn TelemetrySource,
    site: Site,
    bind: &str,
    port: u16,
    stop: &AtomicBool,
    on_listening: impl FnOnce(u16),
) -> Result<Served, FoxgloveError> {
    let live = Live {
        channel_ids: site.channels.iter().map(|c| (c.topic, c.id)).collect(),
        encoder: CycleEncoder::default(),
        realtime_offset_ns: steady_rt::realtime_offset_ns(),
    };
    let server = Server::start(bind, port, site).map_err(|e| FoxgloveError::Bind {
        bind: bind.to_string(),
        port,
        reason: e.to_string(),
    })?;
    on_listening(server.port);
    let served = relay(source, stop, &server.hub, live);
    server.stop();
    served
}

/// On loopback, whom the IPC root admits; beyond it, whoever reaches the port (said at
/// start).
fn door(bind: &str) -> Result<Option<peer::Door>, FoxgloveError> {
    if !is_loopback(bind) {
        return Ok(None);
    }
    let root = steady_ipc::access::ipc_root();
    peer::Door::of(root)
        .map(Some)
        .map_err(|e| FoxgloveError::Ipc(format!("{}: {e}", root.path.display())))
}

/// Passes the source's telemetry on to the clients until `stop` is set; encoded only
/// while some client subscribes.
fn relay(
    source: &mut dyn TelemetrySource,
    stop: &AtomicBool,
    hub: &Hub,
    mut live: Live,
) -> Result<Served, FoxgloveError> {
    let mut served = Served::default();
    while !stop.load(Ordering::Relaxed) {
        let mut got = false;
        while let Some(t) = source.try_next()? {
            if t.protocol_version != PROTOCOL_VERSION {
                served.rejected += 1;
                continue;
            }
            got = true;
            served.records += 1;
            if hub.any_subscription() {
                live.publish(hub, &t, || source.fault_reason());
            }
        }
        if !got {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    Ok(served)
}

#[cfg(test)]
mod loopback_tests {
    #[test]
    fn only_loopback_addresses_keep_the_port_to_this_machine() {
        for bind in ["127.0.0.1", "127.0.0.2", "::1", "localhost"] {
            assert!(super::is_loopback(bind), "{bind}");
        }
        for bind in ["0.0.0.0", "::", "192.168.1.5", "example.org"] {
            assert!(!super::is_loopback(bind), "{bind}");
        }
    }
}
