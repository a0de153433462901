//! Reading a recording back: its messages in file order, as JSON values (protobuf decoded
//! with the schema the file carries; recordings made before protobuf are JSON already),
//! and its summary and metadata. The file is read whole.

use crate::RecordError;
use prost_reflect::{
    DescriptorPool, DynamicMessage, MessageDescriptor, ReflectMessage, SerializeOptions,
};
use std::collections::BTreeMap;
use std::collections::btree_map::Entry;
use std::path::{Path, PathBuf};
use steady_cli::FileError;

pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    /// None: the file was cut off (a full disk, a crash) before its summary; its whole
    /// chunks are still read, in order, up to the first that is not whole.
    summary: Option<mcap::read::Summary>,
}

/// One message: its topic, log time (ns since the Unix epoch) and body as JSON (protobuf's
/// JSON mapping with the schema's field names; timestamps as RFC 3339 text).
pub struct Message {
    pub topic: String,
    pub log_time_ns: u64,
    pub value: serde_json::Value,
}

/// Whether the file lacks MCAP's end magic (cut off before it was finished), read from
/// its last 8 bytes only.
pub fn is_cut_off(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let mut end = [0u8; 8];
    let Ok(mut file) = std::fs::File::open(path) else {
        return false;
    };
    let read = file
        .seek(SeekFrom::End(-8))
        .and_then(|_| file.read_exact(&mut end));
    read.is_err() || end[..] != *mcap::MAGIC
}

impl Recording {
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let bytes = std::fs::read(path).map_err(|e| FileError::new("read", path, e))?;
        let summary = match mcap::read::Summary::read(&bytes) {
            Ok(Some(summary)) => Some(summary),
            // Cut off: readable if it starts as an MCAP file and holds a whole message.
            _ => {
                let mut stream =
                    mcap::MessageStream::new(&bytes).map_err(|source| RecordError::NotMcap {
                        path: path.to_path_buf(),
                        source,
                    })?;
                match stream.next() {
                    Some(Ok(_)) => None,
                    Some(Err(source)) => {
                        return Err(RecordError::NotMcap {
                            path: path.to_path_buf(),
                            source,
                        });
                    }
                    None => {
                        return Err(RecordError::NoSummary {
                            path: path.to_path_buf(),
                        });
                    }
                }
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            summary,
        })
    }

    /// Whether the file was cut off before its summary (read up to its last whole chunk).
    pub fn cut_off(&self) -> bool {
        self.summary.is_none()
    }

    /// Topic -> message count, from the summary's statistics (counted, when cut off).
    pub fn counts(&self) -> BTreeMap<String, u64> {
        let Some(summary) = &self.summary else {
            let mut counts = BTreeMap::new();
            if let Ok(stream) = mcap::MessageStream::new(&self.bytes) {
                for message in stream.map_while(Result::ok) {
                    *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
                }
            }
            return counts;
        };
        let Some(stats) = &summary.stats else {
            return BTreeMap::new();
        };
        summary
            .channels
            .iter()
            .map(|(id, c)| {
                let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                (c.topic.clone(), n)
            })
            .collect()
    }

    /// Every metadata record, by name (none when cut off: they are written at the end).
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordError> {
        let Some(summary) = &self.summary else {
            return Ok(BTreeMap::new());
        };
        summary
            .metadata_indexes
            .iter()
            .map(|index| {
                mcap::read::metadata(&self.bytes, index)
                    .map(|m| (m.name, m.metadata))
                    .map_err(|source| RecordError::Metadata {
                        path: self.path.clone(),
                        name: index.name.clone(),
                        source,
                    })
            })
            .collect()
    }

    /// Calls `each` for every message, in file order (the order they were recorded).
    pub fn for_each(
        &self,
        each: impl FnMut(Message) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        self.for_each_on(|_| true, each)
    }

    /// As `for_each`, for the topics `wanted` accepts only; the others are not decoded.
    pub fn for_each_on(
        &self,
        wanted: impl Fn(&str) -> bool,
        mut each: impl FnMut(Message) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let stream =
            mcap::MessageStream::new(&self.bytes).map_err(|source| RecordError::Stream {
                path: self.path.clone(),
                source,
            })?;
        let mut descriptors = BTreeMap::new();
        for (index, message) in stream.enumerate() {
            let m = match message {
                Ok(m) => m,
                // The end of what a cut-off file holds.
                Err(_) if self.cut_off() => break,
                Err(source) => {
                    return Err(RecordError::Message {
                        path: self.path.clone(),
                        index,
                        source,
                    });
                }
            };
            if wanted(&m.channel.topic) {
                each(Message {
                    value: self.decode(&m, index, &mut descriptors)?,
                    topic: m.channel.topic.clone(),
                    log_time_ns: m.log_time,
                })?;
            }
        }
        Ok(())
    }

    /// Message `index`'s body as JSON, in its channel's encoding; `descriptors` keeps each
    /// protobuf channel's message type, read from its schema once.
    fn decode(
        &self,
        m: &mcap::Message,
        index: usize,
        descriptors: &mut BTreeMap<u16, MessageDescriptor>,
    ) -> Result<serde_json::Value, RecordError> {
        let (path, topic) = (|| self.path.clone(), || m.channel.topic.clone());
        match m.channel.message_encoding.as_str() {
            "json" => serde_json::from_slice(&m.data).map_err(|source| RecordError::Json {
                path: path(),
                index,
                topic: topic(),
                source,
            }),
            "protobuf" => {
                let descriptor = match descriptors.entry(m.channel.id) {
                    Entry::Occupied(known) => known.get().clone(),
                    Entry::Vacant(new) => {
                        let schema = m.channel.schema.as_ref();
                        let d = message_descriptor(&m.channel).map_err(|reason| {
                            RecordError::BadSchema {
                                path: path(),
                                topic: topic(),
                                schema: schema.map_or_else(String::new, |s| s.name.clone()),
                                reason: reason.to_string(),
                            }
                        })?;
                        new.insert(d).clone()
                    }
                };
                protobuf_to_json(descriptor, &m.data).map_err(|reason| RecordError::Protobuf {
                    path: path(),
                    index,
                    topic: topic(),
                    reason: reason.to_string(),
                })
            }
            other => Err(RecordError::Encoding {
                path: path(),
                topic: topic(),
                encoding: other.to_string(),
            }),
        }
    }
}

/// The message type a protobuf channel's schema (a FileDescriptorSet, MCAP's convention)
/// names.
fn message_descriptor(channel: &mcap::Channel) -> Result<MessageDescriptor, SchemaProblem> {
    let schema = channel.schema.as_ref().ok_or(SchemaProblem::None)?;
    if schema.encoding != "protobuf" {
        return Err(SchemaProblem::NotProtobuf(schema.encoding.clone()));
    }
    let pool = DescriptorPool::decode(schema.data.as_ref())?;
    pool.get_message_by_name(&schema.name)
        .ok_or(SchemaProblem::NoMessageType)
}

/// What is wrong with a protobuf channel's schema.
#[derive(Debug, thiserror::Error)]
enum SchemaProblem {
    #[error("no schema")]
    None,
    #[error("encoded as '{0}', not protobuf")]
    NotProtobuf(String),
    #[error(transparent)]
    Descriptors(#[from] prost_reflect::DescriptorError),
    #[error("names no message type of its own descriptors")]
    NoMessageType,
}

/// Why a protobuf message does not read as JSON.
#[derive(Debug, thiserror::Error)]
enum Undecodable {
    #[error(transparent)]
    Protobuf(#[from] prost::DecodeError),
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

fn protobuf_to_json(
    descriptor: MessageDescriptor,
    data: &[u8],
) -> Result<serde_json::Value, Undecodable> {
    let message = DynamicMessage::decode(descriptor, data)?;
    // Field names as in the schema, 64-bit integers as numbers (the CSV's columns stay
    // those of the JSON recordings), and every field, set or default.
    let options = SerializeOptions::new()
        .use_proto_field_name(true)
        .stringify_64_bit_integers(false)
        .skip_default_fields(false);
    let mut value = message.serialize_with_options(serde_json::value::Serializer, &options)?;
    // An optional field left unset is null, as in the JSON recordings, so that every
    // message of a channel has the same fields (a CSV's columns).
    if let serde_json::Value::Object(fields) = &mut value {
        for field in message.descriptor().fields() {
            fields
                .entry(field.name().to_string())
                .or_insert(serde_json::Value::Null);
        }
    }
    Ok(value)
}
