//! Reading a recording back: its messages in file order, as JSON, and its summary and
//! metadata. The file is read whole; a 30-minute recording is a few hundred MB.

use crate::RecordError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use steady_cli::FileError;

pub struct Recording {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: mcap::read::Summary,
}

/// One message: its topic, log time (ns since the Unix epoch) and JSON body.
pub struct Message {
    pub topic: String,
    pub log_time_ns: u64,
    pub value: serde_json::Value,
}

impl Recording {
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let bytes = std::fs::read(path).map_err(|e| FileError::new("read", path, e))?;
        let summary = mcap::read::Summary::read(&bytes)
            .map_err(|source| RecordError::NotMcap {
                path: path.to_path_buf(),
                source,
            })?
            .ok_or_else(|| RecordError::NoSummary {
                path: path.to_path_buf(),
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            summary,
        })
    }

    /// Topic -> message count, from the summary's statistics.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        let Some(stats) = &self.summary.stats else {
            return BTreeMap::new();
        };
        self.summary
            .channels
            .iter()
            .map(|(id, c)| {
                let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
                (c.topic.clone(), n)
            })
            .collect()
    }

    /// Every metadata record, by name.
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordError> {
        self.summary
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
        mut each: impl FnMut(Message) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let path = || self.path.clone();
        let stream =
            mcap::MessageStream::new(&self.bytes).map_err(|source| RecordError::Stream {
                path: path(),
                source,
            })?;
        for (index, message) in stream.enumerate() {
            let m = message.map_err(|source| RecordError::Message {
                path: path(),
                index,
                source,
            })?;
            if m.channel.message_encoding != "json" {
                return Err(RecordError::NotJson {
                    path: path(),
                    topic: m.channel.topic.clone(),
                    encoding: m.channel.message_encoding.clone(),
                });
            }
            let value = serde_json::from_slice(&m.data).map_err(|source| RecordError::Json {
                path: path(),
                index,
                topic: m.channel.topic.clone(),
                source,
            })?;
            each(Message {
                topic: m.channel.topic.clone(),
                log_time_ns: m.log_time,
                value,
            })?;
        }
        Ok(())
    }
}
