//! Writes the daemon's per-cycle telemetry to MCAP in a format (format.rs: Foxglove's
//! protobuf channels by default, mode and fault on change only; or a ROS 2 bag's), and
//! counts the cycles that never arrived.

use crate::RecordError;
use crate::format::{CycleFormat, FormatChannel, foxglove_format};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use steady_cli::FileError;
use steady_ipc::Telemetry;

/// What a finished recording holds.
#[derive(Debug, Clone, Serialize)]
pub struct RecordSummary {
    pub file: PathBuf,
    /// Cycles written (every channel written every cycle has this many messages).
    pub cycles: u64,
    pub first_cycle: u64,
    pub last_cycle: u64,
    /// Cycles between the first and the last that never reached the recorder.
    pub dropped_cycles: u64,
    pub messages: u64,
    pub mode_changes: u64,
    pub fault_changes: u64,
    pub bytes: u64,
}

/// Cycles per MCAP chunk: one second at 1 kHz.
pub const CHUNK_CYCLES: u64 = 1000;

pub struct Recorder {
    mcap: mcap::Writer<BufWriter<File>>,
    file: PathBuf,
    channel_ids: BTreeMap<String, u16>,
    format: Box<dyn CycleFormat>,
    /// Added to the daemon's CLOCK_MONOTONIC stamps to give wall-clock log times.
    realtime_offset_ns: i64,
    first_cycle: Option<u64>,
    last_cycle: u64,
    cycles: u64,
    dropped_cycles: u64,
    messages: u64,
    mode_changes: u64,
    fault_changes: u64,
    sequence: u32,
}

impl Recorder {
    /// A new file of Foxglove's channels; an existing one only with `force` (never
    /// through a symbolic link).
    pub fn create(file: &Path, force: bool) -> Result<Self, RecordError> {
        Self::create_as(file, force, foxglove_format())
    }

    /// A new file in `format`, as `create`.
    pub fn create_as(
        file: &Path,
        force: bool,
        format: Box<dyn CycleFormat>,
    ) -> Result<Self, RecordError> {
        use std::os::unix::fs::OpenOptionsExt;
        let mut options = std::fs::OpenOptions::new();
        options.write(true).custom_flags(libc::O_NOFOLLOW);
        if force {
            options.create(true).truncate(true);
        } else {
            options.create_new(true);
        }
        let out = options.open(file).map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => RecordError::Exists {
                path: file.to_path_buf(),
            },
            _ => FileError::new("create", file, e).into(),
        })?;
        let mut mcap = mcap::WriteOptions::new()
            .profile(format.profile())
            .library(concat!("steadyctl ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(out))
            .map_err(|e| RecordError::mcap("start", file, e))?;
        let mut channel_ids = BTreeMap::new();
        for c in format.channels() {
            let FormatChannel {
                topic,
                message_encoding,
                schema_name,
                schema_encoding,
                schema_data,
                metadata,
            } = c;
            let schema_id = mcap
                .add_schema(&schema_name, &schema_encoding, &schema_data)
                .map_err(|e| RecordError::Schema {
                    name: schema_name.clone(),
                    cause: crate::error::cause(&e),
                })?;
            let id = mcap
                .add_channel(schema_id, &topic, message_encoding, &metadata)
                .map_err(|e| RecordError::Channel {
                    topic: topic.clone(),
                    cause: crate::error::cause(&e),
                })?;
            channel_ids.insert(topic, id);
        }
        Ok(Self {
            mcap,
            file: file.to_path_buf(),
            channel_ids,
            format,
            // The daemon stamps cycles on the monotonic clock; Foxglove shows wall time.
            realtime_offset_ns: steady_rt::realtime_offset_ns(),
            first_cycle: None,
            last_cycle: 0,
            cycles: 0,
            dropped_cycles: 0,
            messages: 0,
            mode_changes: 0,
            fault_changes: 0,
            sequence: 0,
        })
    }

    /// Whether this cycle writes the daemon's sentence for its faults (they changed to
    /// non-zero, and the format writes it): the caller then asks the daemon for it before
    /// calling `write`.
    pub fn wants_fault_reason(&self, t: &Telemetry) -> bool {
        self.format.wants_fault_reason(t)
    }

    /// A cycle number at or below the last one: a new daemon under the same prefix (it
    /// counts from 1), which one recording must not splice onto the old one.
    pub fn is_restart(&self, t: &Telemetry) -> bool {
        self.first_cycle.is_some() && t.cycle <= self.last_cycle
    }

    /// One cycle (not a restart: see `is_restart`). `fault_reason` is used only when
    /// `wants_fault_reason`.
    pub fn write(&mut self, t: &Telemetry, fault_reason: &str) -> Result<(), RecordError> {
        if self.is_restart(t) {
            return Err(RecordError::Restart {
                cycle: t.cycle,
                last: self.last_cycle,
            });
        }
        if self.first_cycle.is_some() {
            self.dropped_cycles += t.cycle - self.last_cycle - 1;
        } else {
            self.first_cycle = Some(t.cycle);
        }
        self.last_cycle = t.cycle;
        self.cycles += 1;

        let log_time = (t.time_ns as i64 + self.realtime_offset_ns).max(0) as u64;
        let (mcap, channel_ids, sequence) = (&mut self.mcap, &self.channel_ids, &mut self.sequence);
        let file = &self.file;
        let written = self.format.encode(
            t,
            log_time,
            &mut || fault_reason.to_string(),
            &mut |topic, data| {
                let channel_id = *channel_ids
                    .get(topic)
                    .ok_or_else(|| RecordError::NoChannel {
                        topic: topic.to_string(),
                    })?;
                *sequence = sequence.wrapping_add(1);
                mcap.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id,
                        sequence: *sequence,
                        log_time,
                        publish_time: log_time,
                    },
                    data,
                )
                .map_err(|e| RecordError::mcap("write", file, e))
            },
        )?;
        self.messages += written.messages;
        self.mode_changes += u64::from(written.mode_changed);
        self.fault_changes += u64::from(written.fault_changed);
        // Each second's chunk closed and on disk: a recording cut off by a full disk or a
        // crash is readable up to its last second.
        if self.cycles.is_multiple_of(CHUNK_CYCLES) {
            self.mcap
                .flush()
                .map_err(|e| RecordError::mcap("write", &self.file, e))?;
        }
        Ok(())
    }

    /// Writes the summary as MCAP metadata ("steady.recording", plus `extra` entries
    /// under "steady.session") and closes the file.
    pub fn finish(
        mut self,
        session: BTreeMap<String, String>,
    ) -> Result<RecordSummary, RecordError> {
        let summary = RecordSummary {
            file: self.file.clone(),
            cycles: self.cycles,
            first_cycle: self.first_cycle.unwrap_or(0),
            last_cycle: self.last_cycle,
            dropped_cycles: self.dropped_cycles,
            messages: self.messages,
            mode_changes: self.mode_changes,
            fault_changes: self.fault_changes,
            bytes: 0,
        };
        let metadata = BTreeMap::from([
            ("cycles".to_string(), summary.cycles.to_string()),
            ("first_cycle".to_string(), summary.first_cycle.to_string()),
            ("last_cycle".to_string(), summary.last_cycle.to_string()),
            (
                "dropped_cycles".to_string(),
                summary.dropped_cycles.to_string(),
            ),
            ("messages".to_string(), summary.messages.to_string()),
        ]);
        for (name, entries) in [("steady.recording", metadata), ("steady.session", session)] {
            self.mcap
                .write_metadata(&mcap::records::Metadata {
                    name: name.into(),
                    metadata: entries,
                })
                .map_err(|e| RecordError::mcap("write", &self.file, e))?;
        }
        self.mcap
            .finish()
            .map_err(|e| RecordError::mcap("finish", &self.file, e))?;
        let bytes = std::fs::metadata(&self.file).map(|m| m.len()).unwrap_or(0);
        Ok(RecordSummary { bytes, ..summary })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::channels as ch;
    use crate::read::Recording;
    use steady_ipc::{Mode, fault_bits, status_flags};

    fn cycle(n: u64, mode: Mode, faults: u32) -> Telemetry {
        Telemetry {
            cycle: n,
            time_ns: 1_000_000 * n,
            mode: mode as u32,
            fault_bits: faults,
            flags: status_flags::LEARNING_ENABLED,
            tau_nm: [0.1 * n as f64, -0.2, 1.0 / 3.0],
            ..Telemetry::default()
        }
    }

    #[test]
    fn counts_gaps_and_writes_mode_and_fault_on_change_only() {
        let dir = std::env::temp_dir().join(format!("steady-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("gaps.mcap");
        let mut r = Recorder::create(&file, false).unwrap();
        let stale = Telemetry {
            flags: status_flags::LEARNING_ENABLED | status_flags::STALE_CYCLE,
            ..cycle(2, Mode::Holding, 0)
        };
        for t in [
            cycle(1, Mode::Holding, 0),
            stale,
            cycle(3, Mode::Holding, 0),
            cycle(6, Mode::Fault, fault_bits::FORCE),
            cycle(7, Mode::Fault, fault_bits::FORCE),
            cycle(8, Mode::Starting, 0),
        ] {
            r.write(&t, "force 9.1 N above 8.5 N").unwrap();
        }
        assert!(r.is_restart(&cycle(8, Mode::Holding, 0)));
        assert!(r.write(&cycle(1, Mode::Holding, 0), "").is_err());
        let s = r.finish(BTreeMap::new()).unwrap();
        assert_eq!((s.cycles, s.first_cycle, s.last_cycle), (6, 1, 8));
        assert_eq!(s.dropped_cycles, 2);
        // A stale cycle is not a mode change; Fault and Starting are.
        assert_eq!((s.mode_changes, s.fault_changes), (3, 2));
        // The robot description once: six cycles are within one chunk.
        assert_eq!(s.messages, 6 * ch::EVERY_CYCLE.len() as u64 + 3 + 2 + 1);

        let rec = Recording::open(&file).unwrap();
        let counts = rec.counts();
        for (topic, _) in ch::TOPICS {
            let want = match topic {
                ch::MODE => 3,
                ch::FAULT => 2,
                ch::ROBOT_DESCRIPTION => 1,
                _ => 6,
            };
            assert_eq!(counts[topic], want, "{topic}");
        }
        assert_eq!(
            rec.metadata().unwrap()["steady.recording"]["dropped_cycles"],
            "2"
        );
        let mut faults = Vec::new();
        let mut taus = Vec::new();
        let mut description = String::new();
        rec.for_each(|m| {
            match m.topic.as_str() {
                ch::ROBOT_DESCRIPTION => description = m.value["data"].as_str().unwrap().into(),
                ch::FAULT => faults.push(m.value),
                ch::TORQUE => taus.push(m.value["tau_nm"][2].as_f64().unwrap()),
                _ => {}
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(faults[0]["reason"], "force 9.1 N above 8.5 N");
        assert_eq!(faults[0]["faults"], "Cartesian force limit");
        assert_eq!(faults[1]["fault_bits"], 0);
        assert_eq!(faults[1]["reason"], "");
        assert!(taus.iter().all(|t| t.to_bits() == (1.0f64 / 3.0).to_bits()));
        assert_eq!(
            description,
            crate::urdf::phantom(&crate::arm::Links::of_the_model())
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    /// An existing file is refused without --force; a full disk's
    /// cause reaches the user; a file cut off mid-recording reads up to its last chunk.
    #[test]
    fn an_existing_file_is_kept_unless_forced() {
        let dir = std::env::temp_dir().join(format!("steady-writer-force-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("kept.mcap");
        std::fs::write(&file, "earlier").unwrap();
        let refused = Recorder::create(&file, false).err().unwrap();
        assert!(refused.to_string().contains("give --force"), "{refused}");
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "earlier");
        Recorder::create(&file, true)
            .unwrap()
            .finish(BTreeMap::new())
            .unwrap();
        assert!(Recording::open(&file).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_full_disk_names_no_space_left() {
        // /dev/full answers every write with ENOSPC, as a full disk does: at the start, or
        // at the first chunk, whichever writes first.
        let failed = Recorder::create(Path::new("/dev/full"), true).and_then(|mut r| {
            for n in 1..=3 * CHUNK_CYCLES {
                r.write(&cycle(n, Mode::Holding, 0), "")?;
            }
            Ok(())
        });
        let failed = failed.expect_err("a write to /dev/full failed").to_string();
        assert!(failed.contains("No space left on device"), "{failed}");
    }

    #[test]
    fn a_recording_cut_off_reads_up_to_its_last_chunk() {
        let dir = std::env::temp_dir().join(format!("steady-writer-cut-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("cut.mcap");
        let mut r = Recorder::create(&file, false).unwrap();
        let mut first_chunk_end = 0;
        for n in 1..=2500 {
            r.write(&cycle(n, Mode::Holding, 0), "").unwrap();
            if n == CHUNK_CYCLES {
                first_chunk_end = std::fs::metadata(&file).unwrap().len() as usize;
            }
        }
        // The process dies here: two chunks closed, the third never written.
        let bytes = std::fs::metadata(&file).unwrap().len();
        drop(r);
        let cut = dir.join("cut-copy.mcap");
        let whole = std::fs::read(&file).unwrap();
        std::fs::write(&cut, &whole[..bytes as usize]).unwrap();
        let rec = Recording::open(&cut).unwrap();
        assert!(rec.cut_off());
        let mut cycles = Vec::new();
        rec.for_each(|m| {
            if m.topic == ch::JOINT_STATES {
                cycles.push(m.log_time_ns);
            }
            Ok(())
        })
        .unwrap();
        assert_eq!(cycles.len() as u64, 2 * CHUNK_CYCLES);
        assert_eq!(rec.counts()[ch::JOINT_STATES], 2 * CHUNK_CYCLES);
        // Cut in the middle of a chunk: the chunks before it still read, and of the cut
        // one what its compressed prefix holds (the reader decodes a zstd prefix), each
        // message whole: for_each decodes every one from protobuf.
        let mid_second_chunk = first_chunk_end + (bytes as usize - first_chunk_end) / 2;
        std::fs::write(&cut, &whole[..mid_second_chunk]).unwrap();
        let rec = Recording::open(&cut).unwrap();
        let read = rec.counts()[ch::JOINT_STATES];
        assert!((CHUNK_CYCLES..2 * CHUNK_CYCLES).contains(&read), "{read}");
        let mut cycles = 0;
        rec.for_each(|m| {
            cycles += u64::from(m.topic == ch::JOINT_STATES);
            Ok(())
        })
        .unwrap();
        assert_eq!(cycles, read);
        std::fs::remove_dir_all(&dir).ok();
    }
}
