//! The timing figures both loops keep (the daemon's RT thread and the plant's): one record
//! per cycle from the loop, histograms on a service thread, answered as `LoopStats` and
//! written as HdrHistogram interval logs. Recording never allocates; values past the top
//! are clamped.

use crate::messages::{LoopStats, Percentiles};
use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use iceoryx2::prelude::ZeroCopySend;
use std::time::{Duration, Instant, SystemTime};

/// The largest value a histogram holds, ns (10 s).
pub const MAX_NS: u64 = 10_000_000_000;

/// The figures' names, in the order of every array in this module and of the tags in the
/// interval logs.
pub const FIGURES: [&str; 5] = [
    "wake_latency",
    "compute",
    "step",
    "sensor_to_actuator",
    "period",
];

/// A histogram of 1 ns to 10 s at three significant digits (0.1 % resolution).
pub fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("static bounds are valid")
}

#[inline]
pub fn record(h: &mut Histogram<u64>, ns: i64) {
    h.saturating_record(ns.clamp(1, MAX_NS as i64) as u64);
}

pub fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    let q = |x: f64| h.value_at_quantile(x) as i64;
    Percentiles {
        count: h.len(),
        p50: q(0.5),
        p90: q(0.9),
        p99: q(0.99),
        p999: q(0.999),
        p9999: q(0.9999),
        max: h.max() as i64,
    }
}

/// Wake latency, compute, step, sensor to actuator and period, ns.
pub struct LoopTiming {
    pub wake_latency: Histogram<u64>,
    pub compute: Histogram<u64>,
    pub step: Histogram<u64>,
    pub sensor_to_actuator: Histogram<u64>,
    pub period: Histogram<u64>,
}

impl Default for LoopTiming {
    fn default() -> Self {
        Self {
            wake_latency: histogram(),
            compute: histogram(),
            step: histogram(),
            sensor_to_actuator: histogram(),
            period: histogram(),
        }
    }
}

impl LoopTiming {
    /// In the order of [`FIGURES`].
    pub fn all(&self) -> [&Histogram<u64>; 5] {
        [
            &self.wake_latency,
            &self.compute,
            &self.step,
            &self.sensor_to_actuator,
            &self.period,
        ]
    }
}

/// One loop cycle, ns; 0 where a figure was not measured this cycle (a stale cycle has no
/// compute, an unpaced one no wake latency).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("steady::CycleRecord")]
#[repr(C)]
pub struct CycleRecord {
    pub wake_latency_ns: i64,
    pub compute_ns: i64,
    /// The control step (daemon) or the simulation step (plant) alone, inside compute.
    pub step_ns: i64,
    pub sensor_to_actuator_ns: i64,
    pub period_ns: i64,
    /// Cycles this one came too late for (deadlines skipped, samples passed over, whole
    /// periods without a cycle): a wake n periods after the last counts n - 1; 0 on time.
    pub missed_cycles: u64,
    /// This cycle found no new input (the daemon: no new sample; the plant: no new command).
    pub stale: bool,
    /// Records the loop could not queue since it started (its queue was full).
    pub dropped_total: u64,
    /// The loop thread's allocations since warm-up: system allocator calls, pool blocks.
    pub system_allocations_total: u64,
    pub pool_allocations_total: u64,
}

/// The service thread's side: histograms and counts since start or the last reset.
pub struct LoopStatsCollector {
    pub timing: LoopTiming,
    cycles: u64,
    overruns: u64,
    stale: u64,
    dropped_total: u64,
    dropped_at_reset: u64,
    system_allocations: u64,
    pool_allocations: u64,
    since: Instant,
    since_wall: SystemTime,
}

impl Default for LoopStatsCollector {
    fn default() -> Self {
        Self {
            timing: LoopTiming::default(),
            cycles: 0,
            overruns: 0,
            stale: 0,
            dropped_total: 0,
            dropped_at_reset: 0,
            system_allocations: 0,
            pool_allocations: 0,
            since: Instant::now(),
            since_wall: SystemTime::now(),
        }
    }
}

impl LoopStatsCollector {
    pub fn record(&mut self, r: &CycleRecord) {
        let t = &mut self.timing;
        for (h, v) in [
            (&mut t.wake_latency, r.wake_latency_ns),
            (&mut t.compute, r.compute_ns),
            (&mut t.step, r.step_ns),
            (&mut t.sensor_to_actuator, r.sensor_to_actuator_ns),
            (&mut t.period, r.period_ns),
        ] {
            if v != 0 {
                record(h, v);
            }
        }
        self.cycles += 1;
        self.overruns += r.missed_cycles;
        self.stale += r.stale as u64;
        self.dropped_total = r.dropped_total;
        self.system_allocations = r.system_allocations_total;
        self.pool_allocations = r.pool_allocations_total;
    }

    /// Everything since start or the last reset; the caller fills in the protocol fields.
    /// `cycles` counts the dropped records too, so a paced loop's wake-latency count plus
    /// `dropped_records` equals `cycles`.
    pub fn stats(&self) -> LoopStats {
        let dropped = self.dropped_total - self.dropped_at_reset;
        let t = &self.timing;
        LoopStats {
            cycles: self.cycles + dropped,
            overruns: self.overruns,
            stale_cycles: self.stale,
            dropped_records: dropped,
            wake_latency: percentiles(&t.wake_latency),
            compute: percentiles(&t.compute),
            sensor_to_actuator: percentiles(&t.sensor_to_actuator),
            period: percentiles(&t.period),
            step: percentiles(&t.step),
            rt_system_allocations: self.system_allocations,
            rt_pool_allocations: self.pool_allocations,
            ..LoopStats::default()
        }
    }

    pub fn reset(&mut self) {
        *self = Self {
            dropped_total: self.dropped_total,
            dropped_at_reset: self.dropped_total,
            system_allocations: self.system_allocations,
            pool_allocations: self.pool_allocations,
            ..Self::default()
        };
    }

    /// The four histograms as one interval of an HdrHistogram interval log, in a new file
    /// `name` of `folder`; the path written.
    pub fn write_hdr(
        &self,
        folder: &crate::files::OutputDir,
        name: &str,
        comment: &str,
    ) -> Result<String, IntervalLogError> {
        let named = FIGURES
            .into_iter()
            .zip(self.timing.all())
            .collect::<Vec<_>>();
        let (path, mut file) = folder.create_within(name, crate::files::Quota::HDR_LOGS)?;
        let shown = path.display().to_string();
        write_interval_log_to(
            &mut file,
            &shown,
            comment,
            self.since_wall,
            self.since.elapsed(),
            &named,
        )?;
        Ok(shown)
    }
}

/// Why an interval log could not be written or read; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum IntervalLogError {
    #[error(transparent)]
    Files(#[from] crate::files::FilesError),
    #[error("cannot create {path}: {source}")]
    Create {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot read {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// hdrhistogram's errors say what went wrong only through Debug.
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
    #[error("{path} is not an interval log: {reason}")]
    NotALog { path: String, reason: String },
    #[error("{path}: interval '{tag}' {reason}")]
    Interval {
        path: String,
        tag: String,
        reason: String,
    },
}

/// Writes tagged histograms as one interval of an HdrHistogram interval log (values ns).
pub fn write_interval_log(
    path: &str,
    comment: &str,
    start: SystemTime,
    duration: Duration,
    histograms: &[(&str, &Histogram<u64>)],
) -> Result<(), IntervalLogError> {
    let mut file = std::fs::File::create(path).map_err(|source| IntervalLogError::Create {
        path: path.into(),
        source,
    })?;
    write_interval_log_to(&mut file, path, comment, start, duration, histograms)
}

fn write_interval_log_to(
    file: &mut std::fs::File,
    path: &str,
    comment: &str,
    start: SystemTime,
    duration: Duration,
    histograms: &[(&str, &Histogram<u64>)],
) -> Result<(), IntervalLogError> {
    let write_error = |reason: String| IntervalLogError::Write {
        path: path.into(),
        reason,
    };
    let mut serializer = V2DeflateSerializer::new();
    let mut log = IntervalLogWriterBuilder::new()
        .add_comment(comment)
        .add_comment("values in nanoseconds")
        .with_start_time(start)
        .with_base_time(start)
        .begin_log_with(file, &mut serializer)
        .map_err(|e| write_error(e.to_string()))?;
    for (tag, h) in histograms {
        log.write_histogram(h, Duration::ZERO, duration, Tag::new(tag))
            .map_err(|e| write_error(format!("{e:?}")))?;
    }
    Ok(())
}

/// Reads every tagged histogram of an interval log (the last interval wins for a tag).
pub fn read_interval_log(
    path: &std::path::Path,
) -> Result<Vec<(String, Histogram<u64>)>, IntervalLogError> {
    use base64::Engine as _;
    use hdrhistogram::serialization::Deserializer;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    let shown = path.display().to_string();
    let text = std::fs::read(path).map_err(|source| IntervalLogError::Read {
        path: shown.clone(),
        source,
    })?;
    let mut out: Vec<(String, Histogram<u64>)> = Vec::new();
    let mut deserializer = Deserializer::new();
    for entry in IntervalLogIterator::new(&text) {
        let entry = entry.map_err(|e| IntervalLogError::NotALog {
            path: shown.clone(),
            reason: format!("{e:?}"),
        })?;
        let LogEntry::Interval(interval) = entry else {
            continue;
        };
        let tag = interval
            .tag()
            .map(|t| t.as_str().to_string())
            .unwrap_or_default();
        let interval_error = |reason: String| IntervalLogError::Interval {
            path: shown.clone(),
            tag: tag.clone(),
            reason,
        };
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(interval.encoded_histogram())
            .map_err(|e| interval_error(format!("is not base64: {e}")))?;
        let h: Histogram<u64> = deserializer
            .deserialize(&mut bytes.as_slice())
            .map_err(|e| interval_error(format!("does not decode: {e:?}")))?;
        out.retain(|(t, _)| *t != tag);
        out.push((tag, h));
    }
    Ok(out)
}

/// Answers a stats request: the figures, the log file if one was asked for (a new file of
/// that name in `hdr_dir`; its path is the reply's reason), then the reset. A wrong
/// protocol version, a name that is a path or an existing file is a rejection, and
/// nothing is reset.
pub fn answer(
    collector: &mut LoopStatsCollector,
    request: &crate::StatsRequest,
    comment: &str,
    hdr_dir: &crate::files::OutputDir,
) -> LoopStats {
    use crate::{PROTOCOL_VERSION, RESULT_REJECTED, Reason};
    let mut reply = LoopStats {
        protocol_version: PROTOCOL_VERSION,
        ..collector.stats()
    };
    let name = request.hdr_path.text();
    let outcome = if request.protocol_version != PROTOCOL_VERSION {
        Err(format!(
            "protocol_version {} is not {PROTOCOL_VERSION}",
            request.protocol_version
        ))
    } else if name.is_empty() {
        Ok(None)
    } else {
        collector
            .write_hdr(hdr_dir, &name, comment)
            .map(Some)
            .map_err(|e| e.to_string())
    };
    match outcome {
        Err(e) => {
            reply.result = RESULT_REJECTED;
            reply.reason = Reason::new(&e);
            return reply;
        }
        Ok(Some(written)) => reply.reason = Reason::new(&written),
        Ok(None) => {}
    }
    if request.reset != 0 {
        collector.reset();
    }
    reply
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::files::{OutputDir, Quota};

    /// Each stats request with a new `--hdr` name made a file, with
    /// nothing bounding how many; a full disk then stops the black box. The 257th log is
    /// refused with its reason, and the figures are still answered.
    #[test]
    fn histogram_logs_are_refused_past_the_folders_quota() {
        let dir = std::env::temp_dir().join(format!("steady-hdr-quota-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = OutputDir::prepare("hdr_dir", &dir).unwrap();
        let mut collector = LoopStatsCollector::default();
        let ask = |collector: &mut LoopStatsCollector, n: usize| {
            let name = format!("log-{n}.hlog");
            answer(
                collector,
                &crate::StatsRequest::new(false, Some(&name)),
                "test",
                &out,
            )
        };
        for n in 0..Quota::HDR_LOGS.max_files {
            let reply = ask(&mut collector, n);
            assert_eq!(
                reply.result,
                crate::RESULT_OK,
                "{n}: {}",
                reply.reason.text()
            );
        }
        let refused = ask(&mut collector, Quota::HDR_LOGS.max_files);
        assert_eq!(refused.result, crate::RESULT_REJECTED);
        assert!(
            refused
                .reason
                .text()
                .contains("holds 256 files, the most it may"),
            "{}",
            refused.reason.text()
        );
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 256);
        let plain = answer(
            &mut collector,
            &crate::StatsRequest::new(false, None),
            "test",
            &out,
        );
        assert_eq!(plain.result, crate::RESULT_OK);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
