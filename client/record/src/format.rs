//! What a recording is written as: the MCAP profile, the channels and each cycle's
//! messages. The `Recorder` keeps the bookkeeping (gaps, restarts, chunks, summary) for
//! every format; Foxglove's protobuf channels (`CycleEncoder`) are the default, and
//! steady-ros2 has a ROS 2 bag's.

use crate::RecordError;
use crate::channels::{self as ch, CycleEncoder, Written};
use std::collections::BTreeMap;
use steady_ipc::Telemetry;

/// One channel as the file declares it, with its schema.
#[derive(Debug, Clone)]
pub struct FormatChannel {
    pub topic: String,
    pub message_encoding: &'static str,
    /// `foxglove.JointStates`, `sensor_msgs/msg/JointState`.
    pub schema_name: String,
    /// `protobuf`, `jsonschema`, `ros2msg`.
    pub schema_encoding: String,
    pub schema_data: Vec<u8>,
    /// The channel record's user data (a ROS 2 bag's `offered_qos_profiles`).
    pub metadata: BTreeMap<String, String>,
}

/// Where each message of a cycle goes: its topic (one of `channels()`) and its bytes.
pub type Emit<'a> = dyn FnMut(&str, &[u8]) -> Result<(), RecordError> + 'a;

/// A recording's format: its channels, and each cycle's messages on them.
pub trait CycleFormat {
    /// The MCAP header's profile: "" for Foxglove's channels, "ros2" for a ROS 2 bag.
    fn profile(&self) -> &'static str;
    /// Every channel, declared before the first cycle.
    fn channels(&self) -> Vec<FormatChannel>;
    /// Whether this cycle writes the daemon's sentence for its faults: the caller then
    /// asks the daemon for it (which may take a moment) before `encode`.
    fn wants_fault_reason(&self, t: &Telemetry) -> bool;
    /// Hands `emit` each message of cycle `t`, logged at `log_time_ns` (since the Unix
    /// epoch); `fault_reason` is asked only when `wants_fault_reason` said so.
    fn encode(
        &mut self,
        t: &Telemetry,
        log_time_ns: u64,
        fault_reason: &mut dyn FnMut() -> String,
        emit: &mut Emit,
    ) -> Result<Written, RecordError>;
}

/// Foxglove's channels (channels.rs), the default format.
pub fn foxglove_format() -> Box<dyn CycleFormat> {
    Box::new(CycleEncoder::default())
}

impl CycleFormat for CycleEncoder {
    fn profile(&self) -> &'static str {
        ""
    }

    fn channels(&self) -> Vec<FormatChannel> {
        ch::channels()
            .into_iter()
            .map(|c| FormatChannel {
                topic: c.topic.to_string(),
                message_encoding: c.message_encoding,
                schema_name: c.schema.name.clone(),
                schema_encoding: c.schema.encoding.clone(),
                schema_data: c.schema.data.to_vec(),
                metadata: BTreeMap::new(),
            })
            .collect()
    }

    fn wants_fault_reason(&self, t: &Telemetry) -> bool {
        self.fault_changed(t) && t.fault_bits != 0
    }

    fn encode(
        &mut self,
        t: &Telemetry,
        log_time_ns: u64,
        fault_reason: &mut dyn FnMut() -> String,
        emit: &mut Emit,
    ) -> Result<Written, RecordError> {
        CycleEncoder::encode(self, t, log_time_ns, fault_reason, |topic, data| {
            emit(topic, data)
        })
    }
}
