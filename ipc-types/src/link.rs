//! The link between steadyd's loop and its client services.
//! The services clients reach (commands, status, stats, telemetry, the view) run in a
//! process of their own, steadyd's child, so that nothing a client does to its shared
//! memory can reach the process that drives the arm; the child is restarted when it dies.
//! The two talk only through these services, in the loop's own root (`access::rt_root`),
//! which no client can open. One writer each.

use crate::error::IpcError;
use crate::messages::{DaemonRequest, DaemonStatus, Telemetry};
use crate::names::ServiceNames;
use crate::services::{Ipc, Writers, pubsub};
use crate::text::Reason;
use crate::timing::CycleRecord;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// A command the client services took, checked, for the loop: the client's request as it
/// came, with the id its reply is matched by.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::LinkCommand")]
#[repr(C)]
pub struct LinkCommand {
    pub id: u64,
    pub request: DaemonRequest,
}

/// The cycle's answer to a command: `code` 0 (applied) or the refusal's code and reason,
/// and the cycle it was applied in.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("steady::LinkReply")]
#[repr(C)]
pub struct LinkReply {
    pub id: u64,
    pub cycle: u64,
    pub code: u32,
    pub reason: Reason,
}

/// The link's service names, under the daemon's prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkNames {
    pub commands: String,
    pub replies: String,
    pub telemetry: String,
    pub snapshots: String,
    pub timings: String,
    pub cycles: String,
    /// Event, in steadyd: the RT thread answered a command (its reply and snapshot are
    /// queued for the link thread).
    pub replied: String,
}

impl LinkNames {
    pub fn new(names: &ServiceNames) -> Self {
        let p = &names.prefix;
        Self {
            commands: format!("{p}/link/commands"),
            replies: format!("{p}/link/replies"),
            telemetry: format!("{p}/link/telemetry"),
            snapshots: format!("{p}/link/snapshots"),
            timings: format!("{p}/link/timings"),
            cycles: format!("{p}/link/cycles"),
            replied: format!("{p}/link/replied"),
        }
    }
}

/// Deep enough for the service side's 1 ms pass to miss nothing: the loop sends at most
/// one of each a cycle; the cycles and timings a few seconds' worth.
pub const COMMANDS_BUFFER: usize = 64;
pub const REPLIES_BUFFER: usize = 64;
pub const TELEMETRY_BUFFER: usize = 256;
pub const SNAPSHOTS_BUFFER: usize = 256;
pub const TIMINGS_BUFFER: usize = 4096;
pub const CYCLES_BUFFER: usize = 4096;

pub fn commands(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, LinkCommand, ()>, IpcError> {
    pubsub(node, &l.commands, COMMANDS_BUFFER, 0, Writers::One)
}

pub fn replies(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, LinkReply, ()>, IpcError> {
    pubsub(node, &l.replies, REPLIES_BUFFER, 0, Writers::One)
}

pub fn telemetry(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(node, &l.telemetry, TELEMETRY_BUFFER, 0, Writers::One)
}

pub fn snapshots(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, DaemonStatus, ()>, IpcError> {
    pubsub(node, &l.snapshots, SNAPSHOTS_BUFFER, 1, Writers::One)
}

pub fn timings(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, CycleRecord, ()>, IpcError> {
    pubsub(node, &l.timings, TIMINGS_BUFFER, 0, Writers::One)
}

pub fn cycles(
    node: &Node<Ipc>,
    l: &LinkNames,
) -> Result<PubSubFactory<Ipc, Telemetry, ()>, IpcError> {
    pubsub(node, &l.cycles, CYCLES_BUFFER, 0, Writers::One)
}
