//! One definition of every service's quality of service, used by every process that opens
//! it, so creators and openers always agree. Publishers never block: a full subscriber
//! buffer drops the oldest sample ("newest wins", what a control loop wants).

use crate::access;
use crate::error::{IpcError, PortKind};
use crate::messages::*;
use crate::names::ServiceNames;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::service::port_factory::request_response::PortFactory as ReqResFactory;

pub type Ipc = ipc::Service;

/// A node with iceoryx2's own signal handling off: each process uses signal-hook.
/// Its files live under steady's IPC root (`access`), checked first: a user the root does
/// not admit is told which group would, instead of iceoryx2's "internal error".
pub fn node(name: &str) -> Result<Node<Ipc>, IpcError> {
    node_at(name, access::ipc_root())
}

/// A node under the loop's own root (`access::rt_root`): for the services between
/// steadyd's RT thread and the plant, which no client may open.
pub fn rt_node(name: &str) -> Result<Node<Ipc>, IpcError> {
    node_at(name, access::rt_root()?)
}

/// `node` under another root than the process's: steadyd's telemetry view.
pub fn node_at(name: &str, root: &access::IpcRoot) -> Result<Node<Ipc>, IpcError> {
    // iceoryx2 warns on every start that it found no config file: defaults are intended.
    set_log_level(LogLevel::Error);
    let admission = access::check_root_for_client(root)?;
    // Under a group root the service makes iceoryx2's folders: an operator who came first
    // would own them.
    if matches!(admission, access::Admission::Group(_))
        && !access::serving()
        && !root.path.join("services").is_dir()
    {
        return Err(access::AccessError::NotStarted {
            path: root.path.display().to_string(),
        }
        .into());
    }
    let root_path = root.path.display().to_string();
    let mut config = iceoryx2::config::Config::default();
    config.global.set_root_path(
        &iceoryx2::prelude::Path::new(root.path.as_os_str().as_encoded_bytes())
            .map_err(IpcError::name("root path", &root_path))?,
    );
    let prefix = root.file_prefix();
    config.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(IpcError::name("file prefix", &prefix))?;
    let node = NodeBuilder::new()
        .name(&NodeName::new(name).map_err(IpcError::name("node name", name))?)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| IpcError::Node {
            node: name.into(),
            source: e.into(),
        })?;
    access::note_root(root);
    access::share_everywhere();
    Ok(node)
}

/// The root a node's files are under.
fn root_of(node: &Node<Ipc>) -> access::IpcRoot {
    let global = &node.config().global;
    access::IpcRoot::with_prefix(
        std::path::PathBuf::from(global.root_path().to_string()),
        global.prefix.to_string(),
    )
}

/// Shares the files this process made so far with each root's group, now: a serving
/// process calls it once its ports are made, so that clients need not wait for its keeper
/// thread.
pub fn share_now() {
    access::share_everywhere();
}

/// How many processes may publish on a service. The arm's two loops admit one writer
/// each (docs/ipc.md, "One writer per plant"); the rest admit a second, for tools.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Writers {
    One,
    Two,
}

/// Openers ask only for what they use (buffer and history): a view's services admit one
/// writer, the operator root's two, and a reader opens either.
pub(crate) fn pubsub<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
    buffer: usize,
    history: usize,
    writers: Writers,
) -> Result<PubSubFactory<Ipc, T, ()>, IpcError> {
    let service_name = service_name(name)?;
    let opener = || {
        node.service_builder(&service_name)
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(buffer)
            .history_size(history)
            .enable_safe_overflow(true)
    };
    let maker = || {
        opener()
            .max_publishers(match writers {
                Writers::One => 1,
                Writers::Two => 2,
            })
            .max_subscribers(8)
    };
    settle(node, name, || maker().open_or_create(), || opener().open())
}

/// A service made or opened as this process's role says: steadyd and steady-plant (which
/// `claim_instance`) make their services, or open their peer's, and refuse one another
/// user made; every other process only opens, so that no client can make a service first
/// with settings of its own (a telemetry buffer of 2 that steadyd could then not use).
pub(crate) fn settle<F, C, O>(
    node: &Node<Ipc>,
    name: &str,
    open_or_create: impl FnOnce() -> Result<F, C>,
    open: impl FnOnce() -> Result<F, O>,
) -> Result<F, IpcError>
where
    C: std::error::Error + Send + Sync + 'static,
    O: std::error::Error + Send + Sync + 'static,
{
    let root = root_of(node);
    if access::serving() {
        let factory = open_or_create().map_err(|e| IpcError::Settings {
            service: name.into(),
            made_by: access::service_creator(&root, name)
                .map(|c| format!(", made by {c}"))
                .unwrap_or_default(),
            source: e.into(),
        })?;
        access::refuse_foreign_service(&root, name)?;
        Ok(factory)
    } else {
        open().map_err(|e| match root.refuse_view() {
            Err(view) => view.into(),
            Ok(()) => IpcError::Open {
                service: name.into(),
                source: e.into(),
            },
        })
    }
}

/// `name` as iceoryx2's service name.
fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(IpcError::name("service name", name))
}

/// Encoder samples: history 1 so a daemon that starts late sees the plant at once. One
/// publisher: the plant.
pub fn encoder(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, EncoderSample, ()>, IpcError> {
    pubsub(node, &names.encoder, 4, 1, Writers::One)
}

/// The plant's PlantInfo: history 1 and one deep, newest wins. iceoryx2 delivers a
/// publisher's history to a subscriber that comes later when the publisher updates its
/// connections (on each send, or `UpdateConnections::update_connections`), so the plant
/// updates this publisher's connections every period: a daemon that starts after it still
/// gets the plant's calibration within a period.
pub fn plant_info(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, PlantInfo, ()>, IpcError> {
    pubsub(node, &names.plant_info, 1, 1, Writers::Two)
}

/// A subscriber to `{prefix}/plant/info` (the plant's published PlantInfo, or the next
/// one once a plant starts); read it with `latest_plant_info`.
pub fn plant_info_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<Subscriber<Ipc, PlantInfo, ()>, IpcError> {
    subscriber(&plant_info(node, names)?, 1)
}

/// The newest PlantInfo that arrived since the last call, None if none did (keep the
/// last one: a plant publishes it once per start). Not checked here:
/// `PlantInfo::calibration` checks it and gives the calibration.
pub fn latest_plant_info(
    subscriber: &Subscriber<Ipc, PlantInfo, ()>,
) -> Result<Option<PlantInfo>, IpcError> {
    let mut latest = None;
    while let Some(sample) = subscriber
        .receive()
        .map_err(IpcError::receiving("the plant's PlantInfo"))?
    {
        latest = Some(*sample.payload());
    }
    Ok(latest)
}

/// DAC commands. One publisher: the daemon.
pub fn dac(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, DacCommand, ()>, IpcError> {
    pubsub(node, &names.dac, 4, 1, Writers::One)
}

/// Telemetry: a deep buffer so a recorder can take every cycle.
pub fn telemetry(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(node, &names.telemetry, 4096, 0, Writers::Two)
}

/// Every cycle's telemetry, stale cycles flagged: 4096 deep, seconds of slack at 1 kHz
/// for a recorder that writes to disk; the last `CYCLES_HISTORY` kept for a recorder that
/// subscribes as the daemon starts, so that it has the run from its first cycle.
pub fn cycles(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(
        node,
        &names.cycles,
        CYCLES_BUFFER,
        CYCLES_HISTORY,
        Writers::Two,
    )
}

/// The cycles a new subscriber of `cycles` gets from before it came: 0.25 s.
pub const CYCLES_HISTORY: usize = 256;

/// `telemetry` in a telemetry view: its one writer is steadyd's relay, so that no reader
/// of the view can publish into it.
pub fn view_telemetry(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(node, &names.telemetry, 4096, 0, Writers::One)
}

/// `cycles` in a telemetry view, one writer (see `view_telemetry`).
pub fn view_cycles(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(
        node,
        &names.cycles,
        CYCLES_BUFFER,
        CYCLES_HISTORY,
        Writers::One,
    )
}

/// The deepest subscriber buffer `cycles` allows.
pub const CYCLES_BUFFER: usize = 4096;

pub fn daemon_command(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<ReqResFactory<Ipc, DaemonRequest, (), DaemonStatus, ()>, IpcError> {
    request_response(node, &names.daemon_command)
}

/// A loop's timing statistics: `names.daemon_stats` or `names.plant_stats`.
pub fn loop_stats(
    node: &Node<Ipc>,
    service_name: &str,
) -> Result<ReqResFactory<Ipc, StatsRequest, (), LoopStats, ()>, IpcError> {
    request_response(node, service_name)
}

pub fn plant_command(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<ReqResFactory<Ipc, PlantRequest, (), PlantStatus, ()>, IpcError> {
    request_response(node, &names.plant_command)
}

/// A command or stats service: up to 16 clients, one server.
fn request_response<Req, Resp>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<ReqResFactory<Ipc, Req, (), Resp, ()>, IpcError>
where
    Req: std::fmt::Debug + ZeroCopySend,
    Resp: std::fmt::Debug + ZeroCopySend,
{
    let service_name = service_name(name)?;
    let builder = || {
        node.service_builder(&service_name)
            .request_response::<Req, Resp>()
            .max_clients(16)
            // One server: the one steady process that serves it. A second would let a
            // client take requests, or keep the real server from starting again.
            .max_servers(1)
    };
    settle(
        node,
        name,
        || builder().open_or_create(),
        || builder().open(),
    )
}

/// A server on a command or stats service.
pub fn server<Req, Resp>(
    factory: &ReqResFactory<Ipc, Req, (), Resp, ()>,
) -> Result<iceoryx2::port::server::Server<Ipc, Req, (), Resp, ()>, IpcError>
where
    Req: std::fmt::Debug + ZeroCopySend,
    Resp: std::fmt::Debug + ZeroCopySend,
{
    factory
        .server_builder()
        .create()
        .map_err(IpcError::creating(
            PortKind::Server,
            factory.name().as_str(),
        ))
}

/// Why a publisher could not be created, naming the service.
#[derive(Debug, thiserror::Error)]
pub enum PublisherError {
    /// The service's publishers are all taken by live processes: on the DAC and encoder
    /// services, the one writer (a daemon, a plant, or a foreign process).
    #[error(
        "{service} admits {max} publisher(s) and a live process holds it: refused (one publisher per service; is another daemon, plant or tool publishing under this prefix?)"
    )]
    Taken { service: String, max: usize },
    #[error("cannot create a publisher on {service}: {source}")]
    Other {
        service: String,
        source: iceoryx2::port::publisher::PublisherCreateError,
    },
}

pub fn publisher<T: std::fmt::Debug + ZeroCopySend>(
    factory: &PubSubFactory<Ipc, T, ()>,
) -> Result<Publisher<Ipc, T, ()>, PublisherError> {
    let service = || factory.name().as_str().to_string();
    factory
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(|e| match e {
            iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers => {
                PublisherError::Taken {
                    service: service(),
                    max: factory.static_config().max_publishers(),
                }
            }
            source => PublisherError::Other {
                service: service(),
                source,
            },
        })
}

pub fn subscriber<T: std::fmt::Debug + ZeroCopySend>(
    factory: &PubSubFactory<Ipc, T, ()>,
    buffer: usize,
) -> Result<Subscriber<Ipc, T, ()>, IpcError> {
    let subscriber = factory
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(IpcError::creating(
            PortKind::Subscriber,
            factory.name().as_str(),
        ))?;
    access::note_port(subscriber.id().value());
    share_and_nudge(|| {
        let nudge = factory.subscriber_builder().buffer_size(1).create().ok()?;
        access::note_port(nudge.id().value());
        Some(nudge)
    });
    Ok(subscriber)
}

/// `open` again every 10 ms until it succeeds or `wait` has passed (then its last error):
/// a client never makes the daemon's services, so one started with the daemon waits for
/// them to appear.
pub fn open_within<F>(
    wait: std::time::Duration,
    mut open: impl FnMut() -> Result<F, IpcError>,
) -> Result<F, IpcError> {
    let since = std::time::Instant::now();
    loop {
        match open() {
            Ok(opened) => return Ok(opened),
            Err(e) if since.elapsed() >= wait => return Err(e),
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
        }
    }
}

/// After making a port: shares its files (iceoryx2 made the connections to the peers
/// already there, mode 0600), then makes and drops a second port of the same kind. A peer
/// of another user that tried to open a connection before it was shared retries only when
/// its list of peers changes: the second port changes it.
pub fn share_and_nudge<P>(make_port: impl FnOnce() -> Option<P>) {
    if access::share_everywhere() > 0 {
        drop(make_port());
    }
}

/// Held for a process's lifetime: a service under `{prefix}/{role}/instance` that admits
/// one publisher, so a second daemon under the same prefix cannot start. The ports of dead
/// processes are removed first (iceoryx2's dead-node cleanup), so only a live one blocks.
pub struct InstanceLock {
    _keeper: Option<access::Keeper>,
    _publisher: Publisher<Ipc, u64, ()>,
    _lock_node: Node<Ipc>,
    _node: Node<Ipc>,
    /// Dead nodes whose stale resources were removed on the way.
    pub dead_nodes_cleaned: u64,
}

/// `{prefix}/{role}/instance`: the service whose one publisher is a running instance.
fn instance_service_name(names: &ServiceNames, role: &str) -> Result<ServiceName, IpcError> {
    service_name(&format!("{}/{role}/instance", names.prefix))
}

/// Why `claim_instance` refused.
#[derive(Debug, thiserror::Error)]
pub enum InstanceError {
    #[error(
        "another {role} is already running under prefix '{prefix}' ({reason}); stop it or use --prefix"
    )]
    Taken {
        role: String,
        prefix: String,
        reason: String,
    },
    /// iceoryx2 refused the node or the service.
    #[error("cannot claim the {role} instance under prefix '{prefix}': {source}")]
    Ipc {
        role: String,
        prefix: String,
        source: Box<IpcError>,
    },
}

pub fn claim_instance(names: &ServiceNames, role: &str) -> Result<InstanceLock, InstanceError> {
    let ipc = |e: IpcError| InstanceError::Ipc {
        role: role.into(),
        prefix: names.prefix.clone(),
        source: Box::new(e),
    };
    let admission = access::prepare_root_for_service(access::ipc_root())
        .map_err(|e| ipc(IpcError::Access(e)))?;
    access::declare_serving();
    let node = node(&format!("{role}-instance")).map_err(ipc)?;
    let keeper = access::Keeper::start(access::ipc_root(), admission);
    let mut dead_nodes_cleaned = node.try_cleanup_dead_nodes().cleanups;
    // The lock itself in the loop's root: memory no client can reach, in the process that
    // drives the arm.
    let lock_node = rt_node(&format!("{role}-instance")).map_err(ipc)?;
    dead_nodes_cleaned += lock_node.try_cleanup_dead_nodes().cleanups;
    let name = instance_service_name(names, role).map_err(ipc)?;
    let service = lock_node
        .service_builder(&name)
        .publish_subscribe::<u64>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .open_or_create()
        .map_err(|e| {
            ipc(IpcError::Service {
                service: name.to_string(),
                source: e.into(),
            })
        })?;
    let publisher = service
        .publisher_builder()
        .create()
        .map_err(|e| InstanceError::Taken {
            role: role.into(),
            prefix: names.prefix.clone(),
            reason: format!("{e:?}"),
        })?;
    Ok(InstanceLock {
        _keeper: keeper,
        _publisher: publisher,
        _lock_node: lock_node,
        _node: node,
        dead_nodes_cleaned,
    })
}

/// Whether a live process holds the `role` instance lock under `names.prefix` (what
/// `claim_instance` would refuse), asked without taking it: the service is opened, never
/// created, and no publisher is made. Dead processes' ports are removed first, as
/// `claim_instance` does, so a crashed instance does not count.
pub fn instance_running(names: &ServiceNames, role: &str) -> Result<bool, IpcError> {
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
    // No loop's root yet: no instance has ever claimed under this IPC root.
    if !access::ipc_root().path.join(access::RT_DIR).is_dir() {
        return Ok(false);
    }
    let node = rt_node(&format!("{role}-instance-check"))?;
    node.try_cleanup_dead_nodes();
    match node
        .service_builder(&instance_service_name(names, role)?)
        .publish_subscribe::<u64>()
        .open()
    {
        Ok(service) => Ok(service.dynamic_config().number_of_publishers() > 0),
        Err(PublishSubscribeOpenError::DoesNotExist) => Ok(false),
        Err(e) => Err(IpcError::InstanceCheck {
            role: role.into(),
            prefix: names.prefix.clone(),
            source: e.into(),
        }),
    }
}
