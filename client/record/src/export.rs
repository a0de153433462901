//! `steadyctl export FILE.mcap --csv DIR`: one CSV per topic. Columns are the first
//! message's fields flattened in Foxglove's message-path style (`joints[0].position`),
//! after `log_time_ns`. Numbers keep every digit serde_json wrote, so a value read back
//! from the CSV is the value recorded, bit for bit.

use crate::RecordError;
use crate::read::Recording;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use steady_cli::FileError;

struct Table {
    path: PathBuf,
    columns: Vec<String>,
    out: BufWriter<File>,
    rows: u64,
}

/// Writes DIR/<topic>.csv for every topic and DIR/metadata.csv; returns (file, rows) per
/// topic.
pub fn export_csv(
    file: &Path,
    dir: &Path,
) -> Result<BTreeMap<String, (PathBuf, u64)>, RecordError> {
    let recording = Recording::open(file)?;
    std::fs::create_dir_all(dir).map_err(|e| FileError::new("create", dir, e))?;
    let mut tables: BTreeMap<String, Table> = BTreeMap::new();
    let mut cells = Vec::new();
    recording.for_each(|m| {
        cells.clear();
        flatten(&m.value, "", &mut cells);
        let table = match tables.get_mut(&m.topic) {
            Some(t) => t,
            None => {
                let path = dir.join(format!("{}.csv", file_stem(&m.topic)));
                let out = File::create(&path).map_err(|e| FileError::new("create", &path, e))?;
                let mut t = Table {
                    path,
                    columns: cells.iter().map(|(k, _)| k.clone()).collect(),
                    out: BufWriter::new(out),
                    rows: 0,
                };
                let header: Vec<String> = t.columns.iter().map(|c| escape(c)).collect();
                writeln!(t.out, "log_time_ns,{}", header.join(","))
                    .map_err(|e| FileError::new("write", &t.path, e))?;
                tables.entry(m.topic.clone()).or_insert(t)
            }
        };
        if let Some((key, _)) = cells.iter().find(|(k, _)| !table.columns.contains(k)) {
            return Err(RecordError::NewField {
                topic: m.topic.clone(),
                row: table.rows + 1,
                field: key.clone(),
            });
        }
        let mut row = m.log_time_ns.to_string();
        for column in &table.columns {
            row.push(',');
            if let Some((_, v)) = cells.iter().find(|(k, _)| k == column) {
                row.push_str(v);
            }
        }
        writeln!(table.out, "{row}").map_err(|e| FileError::new("write", &table.path, e))?;
        table.rows += 1;
        Ok(())
    })?;
    let mut written = BTreeMap::new();
    for (topic, mut t) in tables {
        t.out
            .flush()
            .map_err(|e| FileError::new("write", &t.path, e))?;
        written.insert(topic, (t.path, t.rows));
    }
    // The recording's own figures (cycles, dropped cycles, how it ended) beside the data.
    let mut text = String::from("record,key,value\n");
    let mut rows = 0;
    for (name, entries) in recording.metadata()? {
        for (k, v) in entries {
            text += &format!("{},{},{}\n", escape(&name), escape(&k), escape(&v));
            rows += 1;
        }
    }
    let path = dir.join("metadata.csv");
    std::fs::write(&path, text).map_err(|e| FileError::new("write", &path, e))?;
    written.insert("(metadata)".into(), (path, rows));
    Ok(written)
}

/// "/joint_states" -> "joint_states"; any other '/' becomes '_'.
fn file_stem(topic: &str) -> String {
    topic.trim_start_matches('/').replace('/', "_")
}

/// Leaves in message-path order: objects as `a.b`, arrays as `a[0]`.
fn flatten(v: &Value, path: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(fields) => {
            for (k, v) in fields {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                flatten(v, &p, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(v, &format!("{path}[{i}]"), out);
            }
        }
        Value::String(s) => out.push((path.to_string(), escape(s))),
        Value::Null => out.push((path.to_string(), String::new())),
        other => out.push((path.to_string(), other.to_string())),
    }
}

/// RFC 4180 quoting where a cell needs it.
fn escape(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattens_in_message_path_style() {
        let v: Value = serde_json::from_str(
            r#"{"timestamp":{"sec":1,"nsec":2},"joints":[{"name":"a,b","position":0.1}],"ok":true}"#,
        )
        .unwrap();
        let mut cells = Vec::new();
        flatten(&v, "", &mut cells);
        let got: Vec<(&str, &str)> = cells
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                ("timestamp.sec", "1"),
                ("timestamp.nsec", "2"),
                ("joints[0].name", "\"a,b\""),
                ("joints[0].position", "0.1"),
                ("ok", "true"),
            ]
        );
    }

    #[test]
    fn topic_names_become_file_names() {
        assert_eq!(file_stem("/joint_states"), "joint_states");
        assert_eq!(file_stem("/a/b"), "a_b");
    }
}
