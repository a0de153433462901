//! `steadyctl remote serve`: steadyd beyond this machine. Beside steadyd, as a client of
//! its iceoryx2 services: the telemetry is published per recording channel, the status
//! answered to every admitted name, commands (with `--allow-commands`) answered with the
//! daemon's own reply after the daemon's own validation. The loop never waits on it: the
//! bridge reads the telemetry service's buffer and asks the command service as any client.

use crate::RemoteError;
use crate::answer::{self, Queryables};
use crate::endpoint::Endpoint;
use crate::keys::Keys;
use crate::session::{self, TlsDir};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_ipc::client::Clients;
use steady_ipc::{Command, PROTOCOL_VERSION, ServiceNames, Telemetry, services};
use steady_record::channels::{self, CycleEncoder};
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;

pub struct Options {
    pub names: ServiceNames,
    pub arm: String,
    pub listen: Endpoint,
    pub tls_dir: Option<PathBuf>,
    /// Zenoh's `access_control` block (JSON5).
    pub acl: Option<PathBuf>,
    pub allow_commands: bool,
    /// Every cycle (the `cycles` service) instead of the 100 Hz telemetry.
    pub every_cycle: bool,
    pub timeout: Duration,
    pub wait_for_daemon: Duration,
    /// Also a ROS 2 node over rmw_zenoh.
    pub ros2: Option<crate::ros2::Ros2Options>,
}

/// What a serve did, for its last line.
#[derive(Debug, Default, Clone, Copy)]
pub struct Served {
    pub cycles: u64,
    /// Every query answered, commands included.
    pub queries: u64,
    pub commands: u64,
}

/// Refuses, before anything is opened, a door that would let the network in unchecked.
fn check(o: &Options) -> Result<Option<TlsDir>, RemoteError> {
    let endpoint = o.listen.zenoh();
    let tls = match (&o.tls_dir, o.listen.tls) {
        (Some(dir), true) => Some(TlsDir::new(dir)?),
        (None, true) => return Err(RemoteError::NeedsTlsDir { endpoint }),
        (Some(_), false) => {
            return Err(RemoteError::Endpoint {
                endpoint,
                reason: "--tls-dir is for a tls/ endpoint",
            });
        }
        (None, false) => None,
    };
    if !o.listen.is_loopback() && tls.is_none() {
        return Err(RemoteError::NeedsTls { endpoint });
    }
    // Over plain TCP nothing names the sender, and any local user reaches loopback.
    if o.allow_commands && (tls.is_none() || o.acl.is_none()) {
        return Err(RemoteError::CommandsNeedAcl { endpoint });
    }
    Ok(tls)
}

pub fn serve(
    o: &Options,
    stop: &AtomicBool,
    on_ready: impl FnOnce(),
) -> Result<Served, RemoteError> {
    let tls = check(o)?;
    let keys = Keys::new(&o.arm)?;
    if let Some(r) = &o.ros2 {
        crate::ros2::check_namespace(&r.namespace)?;
        crate::ros2::services::check_callers(&r.callers)?;
        if !r.callers.is_empty() && !o.allow_commands {
            return Err(RemoteError::CallersNeedCommands);
        }
    }
    let acl = match &o.acl {
        Some(path) => Some(
            std::fs::read_to_string(path).map_err(|e| RemoteError::File {
                path: path.display().to_string(),
                reason: e.to_string(),
            })?,
        ),
        None => None,
    };
    let node = services::node("steadyctl-remote")?;
    let telemetry = services::open_within(o.wait_for_daemon, || {
        let factory = if o.every_cycle {
            services::cycles(&node, &o.names)?
        } else {
            services::telemetry(&node, &o.names)?
        };
        services::subscriber(&factory, 4096)
    })?;
    if tls.is_none() {
        eprintln!(
            "steadyctl remote: serving read-only on {}: any user of this machine sees the arm's telemetry and status",
            o.listen.zenoh()
        );
    }
    let session = session::listening(&o.listen, tls.as_ref(), acl.as_deref())?;
    // Declared before the bridge says it serves, so that a client it tells finds them.
    let queryables = Queryables::declare(&session, &keys, o.allow_commands)?;
    let _ros2_services = match &o.ros2 {
        Some(r) if o.allow_commands => Some(crate::ros2::services::Ros2Services::declare(
            &session,
            r,
            &queryables.requests(),
        )?),
        _ => None,
    };
    let served = std::thread::scope(|scope| {
        let keys = &keys;
        let requests = scope.spawn(move || {
            let answered = queryables.answer(&o.names, o.timeout, keys, stop);
            // Without its queries the bridge is not what it said it serves: end it all.
            stop.store(true, Ordering::Relaxed);
            answered
        });
        on_ready();
        let cycles = relay(o, &session, keys, &telemetry, stop);
        stop.store(true, Ordering::Relaxed);
        let answered = requests.join().map_err(|_| RemoteError::QueryThread)??;
        Ok::<_, RemoteError>(Served {
            cycles: cycles?,
            queries: answered.queries,
            commands: answered.commands,
        })
    })?;
    let _ = session.close().wait();
    Ok(served)
}

type TelemetrySubscriber =
    steady_ipc::iceoryx2::port::subscriber::Subscriber<services::Ipc, Telemetry, ()>;

/// Publishes each cycle's channels until `stop`; the cycles relayed. A publisher drops
/// what a slow subscriber cannot take, so no reader holds the bridge up.
fn relay(
    o: &Options,
    session: &zenoh::Session,
    keys: &Keys,
    telemetry: &TelemetrySubscriber,
    stop: &AtomicBool,
) -> Result<u64, RemoteError> {
    let mut publishers = HashMap::new();
    for (topic, schema) in channels::TOPICS {
        let encoding = if topic == channels::ROBOT_DESCRIPTION {
            Encoding::APPLICATION_JSON.with_schema(schema)
        } else {
            Encoding::APPLICATION_PROTOBUF.with_schema(schema)
        };
        let publisher = session
            .declare_publisher(keys.channel(topic))
            .encoding(encoding)
            .congestion_control(CongestionControl::Drop)
            .wait()?;
        publishers.insert(topic, publisher);
    }
    let raw = session
        .declare_publisher(keys.cycle())
        .encoding(answer::encoding("Telemetry"))
        .congestion_control(CongestionControl::Drop)
        .wait()?;
    let mut ros2 = o
        .ros2
        .as_ref()
        .map(|r| crate::ros2::Ros2Node::declare(session, r))
        .transpose()?;
    let mut encoder = CycleEncoder::default();
    let mut clients = None;
    let realtime_offset_ns = steady_rt::realtime_offset_ns();
    let mut cycles = 0;
    while !stop.load(Ordering::Relaxed) {
        let Some(sample) = telemetry
            .receive()
            .map_err(steady_ipc::IpcError::receiving("a cycle's telemetry"))?
        else {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        let t = *sample.payload();
        drop(sample);
        if t.protocol_version != PROTOCOL_VERSION {
            continue;
        }
        let log_time_ns = (t.time_ns as i64 + realtime_offset_ns).max(0) as u64;
        // The cycle number rides along, so a subscriber sees order and gaps unopened.
        let cycle = t.cycle.to_le_bytes();
        raw.put(t.as_bytes().to_vec())
            .attachment(cycle.to_vec())
            .wait()?;
        if let Some(node) = ros2.as_mut() {
            node.publish(&t, log_time_ns)?;
        }
        encoder.encode(
            &t,
            log_time_ns,
            || fault_reason(o, &mut clients, t.fault_bits),
            |topic, bytes| {
                publishers[topic]
                    .put(bytes.to_vec())
                    .attachment(cycle.to_vec())
                    .wait()
            },
        )?;
        cycles += 1;
    }
    Ok(cycles)
}

/// The daemon's sentence for the fault `bits` that just latched, if its status already
/// carries them (one request: the telemetry thread does not wait longer for it).
fn fault_reason(o: &Options, clients: &mut Option<Clients>, bits: u32) -> String {
    if clients.is_none() {
        *clients = Clients::new(&o.names, o.timeout).ok();
    }
    match clients.as_ref().map(|c| c.request(&Command::Status)) {
        Some(Ok(s)) if s.fault_bits & bits == bits => s.fault_reason.text(),
        _ => String::from("(the daemon did not say why in time)"),
    }
}
