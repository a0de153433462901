//! One definition of every service's quality of service, used by every process that opens
//! it, so creators and openers always agree. Publishers never block: a full subscriber
//! buffer drops the oldest sample ("newest wins", what a control loop wants).

use crate::messages::*;
use crate::names::ServiceNames;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::service::port_factory::request_response::PortFactory as ReqResFactory;

pub type Ipc = ipc::Service;
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A node with iceoryx2's own signal handling off: each process uses signal-hook.
pub fn node(name: &str) -> Result<Node<Ipc>, BoxError> {
    // iceoryx2 warns on every start that it found no config file: defaults are intended.
    set_log_level(LogLevel::Error);
    Ok(NodeBuilder::new()
        .name(&NodeName::new(name)?)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()?)
}

fn pubsub<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
    buffer: usize,
    history: usize,
) -> Result<PubSubFactory<Ipc, T, ()>, BoxError> {
    Ok(node
        .service_builder(&name.try_into()?)
        .publish_subscribe::<T>()
        .subscriber_max_buffer_size(buffer)
        .history_size(history)
        .enable_safe_overflow(true)
        .max_publishers(2)
        .max_subscribers(8)
        .open_or_create()?)
}

/// Encoder samples: history 1 so a daemon that starts late sees the plant at once.
pub fn encoder(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, EncoderSample, ()>, BoxError> {
    pubsub(node, &names.encoder, 4, 1)
}

/// The plant's PlantInfo: history 1 and one deep, newest wins. iceoryx2 delivers a
/// publisher's history to a subscriber that comes later when the publisher updates its
/// connections (on each send, or `UpdateConnections::update_connections`), so the plant
/// updates this publisher's connections every period: a daemon that starts after it still
/// gets the plant's calibration within a period.
pub fn plant_info(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, PlantInfo, ()>, BoxError> {
    pubsub(node, &names.plant_info, 1, 1)
}

/// A subscriber to `{prefix}/plant/info` (the plant's published PlantInfo, or the next
/// one once a plant starts); read it with `latest_plant_info`.
pub fn plant_info_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<Subscriber<Ipc, PlantInfo, ()>, BoxError> {
    subscriber(&plant_info(node, names)?, 1)
}

/// The newest PlantInfo that arrived since the last call, None if none did (keep the
/// last one: a plant publishes it once per start). Not checked here:
/// `PlantInfo::calibration` checks it and gives the calibration.
pub fn latest_plant_info(
    subscriber: &Subscriber<Ipc, PlantInfo, ()>,
) -> Result<Option<PlantInfo>, BoxError> {
    let mut latest = None;
    while let Some(sample) = subscriber.receive()? {
        latest = Some(*sample.payload());
    }
    Ok(latest)
}

pub fn dac(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, DacCommand, ()>, BoxError> {
    pubsub(node, &names.dac, 4, 1)
}

/// Telemetry: a deep buffer so a recorder can take every cycle.
pub fn telemetry(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, BoxError> {
    pubsub(node, &names.telemetry, 4096, 0)
}

/// Every cycle's telemetry, stale cycles flagged: 4096 deep, seconds of slack at 1 kHz
/// for a recorder that writes to disk.
pub fn cycles(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, BoxError> {
    pubsub(node, &names.cycles, CYCLES_BUFFER, 0)
}

/// The deepest subscriber buffer `cycles` allows.
pub const CYCLES_BUFFER: usize = 4096;

pub fn daemon_command(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<ReqResFactory<Ipc, DaemonRequest, (), DaemonStatus, ()>, BoxError> {
    Ok(node
        .service_builder(&names.daemon_command.as_str().try_into()?)
        .request_response::<DaemonRequest, DaemonStatus>()
        .max_clients(16)
        .open_or_create()?)
}

/// A loop's timing statistics: `names.daemon_stats` or `names.plant_stats`.
pub fn loop_stats(
    node: &Node<Ipc>,
    service_name: &str,
) -> Result<ReqResFactory<Ipc, StatsRequest, (), LoopStats, ()>, BoxError> {
    Ok(node
        .service_builder(&service_name.try_into()?)
        .request_response::<StatsRequest, LoopStats>()
        .max_clients(16)
        .open_or_create()?)
}

pub fn plant_command(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<ReqResFactory<Ipc, PlantRequest, (), PlantStatus, ()>, BoxError> {
    Ok(node
        .service_builder(&names.plant_command.as_str().try_into()?)
        .request_response::<PlantRequest, PlantStatus>()
        .max_clients(16)
        .open_or_create()?)
}

pub fn publisher<T: std::fmt::Debug + ZeroCopySend>(
    factory: &PubSubFactory<Ipc, T, ()>,
) -> Result<Publisher<Ipc, T, ()>, BoxError> {
    Ok(factory
        .publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()?)
}

pub fn subscriber<T: std::fmt::Debug + ZeroCopySend>(
    factory: &PubSubFactory<Ipc, T, ()>,
    buffer: usize,
) -> Result<Subscriber<Ipc, T, ()>, BoxError> {
    Ok(factory.subscriber_builder().buffer_size(buffer).create()?)
}

/// Held for a process's lifetime: a service under `{prefix}/{role}/instance` that admits
/// one publisher, so a second daemon under the same prefix cannot start. The ports of dead
/// processes are removed first (iceoryx2's dead-node cleanup), so only a live one blocks.
pub struct InstanceLock {
    _publisher: Publisher<Ipc, u64, ()>,
    _node: Node<Ipc>,
    /// Dead nodes whose stale resources were removed on the way.
    pub dead_nodes_cleaned: u64,
}

/// `{prefix}/{role}/instance`: the service whose one publisher is a running instance.
fn instance_service_name(names: &ServiceNames, role: &str) -> Result<ServiceName, BoxError> {
    Ok(format!("{}/{role}/instance", names.prefix)
        .as_str()
        .try_into()?)
}

pub fn claim_instance(names: &ServiceNames, role: &str) -> Result<InstanceLock, BoxError> {
    let node = node(&format!("{role}-instance"))?;
    let dead_nodes_cleaned = node.try_cleanup_dead_nodes().cleanups;
    let service = node
        .service_builder(&instance_service_name(names, role)?)
        .publish_subscribe::<u64>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(1)
        .open_or_create()?;
    let publisher = service.publisher_builder().create().map_err(|e| {
        format!(
            "another {role} is already running under prefix '{}' ({e:?}); stop it or use --prefix",
            names.prefix
        )
    })?;
    Ok(InstanceLock {
        _publisher: publisher,
        _node: node,
        dead_nodes_cleaned,
    })
}

/// Whether a live process holds the `role` instance lock under `names.prefix` (what
/// `claim_instance` would refuse), asked without taking it: the service is opened, never
/// created, and no publisher is made. Dead processes' ports are removed first, as
/// `claim_instance` does, so a crashed instance does not count.
pub fn instance_running(names: &ServiceNames, role: &str) -> Result<bool, BoxError> {
    use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
    let node = node(&format!("{role}-instance-check"))?;
    node.try_cleanup_dead_nodes();
    match node
        .service_builder(&instance_service_name(names, role)?)
        .publish_subscribe::<u64>()
        .open()
    {
        Ok(service) => Ok(service.dynamic_config().number_of_publishers() > 0),
        Err(PublishSubscribeOpenError::DoesNotExist) => Ok(false),
        Err(e) => Err(format!(
            "cannot tell whether a {role} is running under prefix '{}' ({e:?})",
            names.prefix
        )
        .into()),
    }
}
