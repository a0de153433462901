//! Reading a recording back: its messages in file order, as JSON, and its summary and
//! metadata. The file is read whole; a 30-minute recording is a few hundred MB.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    pub fn open(path: &Path) -> Result<Self, String> {
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let summary = mcap::read::Summary::read(&bytes)
            .map_err(|e| format!("{} is not a readable MCAP file: {e}", path.display()))?
            .ok_or_else(|| {
                format!(
                    "{} has no MCAP summary: was the recording cut off?",
                    path.display()
                )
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
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>, String> {
        self.summary
            .metadata_indexes
            .iter()
            .map(|index| {
                mcap::read::metadata(&self.bytes, index)
                    .map(|m| (m.name, m.metadata))
                    .map_err(|e| format!("{}: metadata '{}': {e}", self.path.display(), index.name))
            })
            .collect()
    }

    /// Calls `each` for every message, in file order (the order they were recorded).
    pub fn for_each(
        &self,
        mut each: impl FnMut(Message) -> Result<(), String>,
    ) -> Result<(), String> {
        let stream = mcap::MessageStream::new(&self.bytes)
            .map_err(|e| format!("{}: {e}", self.path.display()))?;
        for (n, message) in stream.enumerate() {
            let m = message.map_err(|e| format!("{}: message {n}: {e}", self.path.display()))?;
            if m.channel.message_encoding != "json" {
                return Err(format!(
                    "{}: topic {} is encoded as '{}', not json",
                    self.path.display(),
                    m.channel.topic,
                    m.channel.message_encoding
                ));
            }
            let value = serde_json::from_slice(&m.data).map_err(|e| {
                format!(
                    "{}: message {n} on {}: {e}",
                    self.path.display(),
                    m.channel.topic
                )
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
