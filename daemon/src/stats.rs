//! The service thread's timing histograms, fed one record per cycle by the RT thread:
//! what `steadyctl stats` reads, resets and writes as an HdrHistogram interval log.

use crate::snapshot::CycleTiming;
use crate::timing::Timing;
use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use std::time::{Duration, Instant, SystemTime};
use steady_ipc::Percentiles;

pub struct Stats {
    pub timing: Timing,
    pub dropped: u64,
    since: Instant,
    since_wall: SystemTime,
}

impl Default for Stats {
    fn default() -> Self {
        Self {
            timing: Timing::new(),
            dropped: 0,
            since: Instant::now(),
            since_wall: SystemTime::now(),
        }
    }
}

fn percentiles(h: &Histogram<u64>) -> Percentiles {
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

impl Stats {
    pub fn record(&mut self, r: &CycleTiming) {
        let t = &mut self.timing;
        for (h, v) in [
            (&mut t.wake_latency, r.wake_latency_ns),
            (&mut t.compute, r.compute_ns),
            (&mut t.round_trip, r.round_trip_ns),
            (&mut t.period, r.period_ns),
        ] {
            if v != 0 {
                Timing::record(h, v);
            }
        }
        self.dropped = r.dropped;
    }

    /// Wake latency, compute, round trip, period.
    pub fn percentiles(&self) -> [Percentiles; 4] {
        let t = &self.timing;
        [
            percentiles(&t.wake_latency),
            percentiles(&t.compute),
            percentiles(&t.round_trip),
            percentiles(&t.period),
        ]
    }

    pub fn reset(&mut self) {
        *self = Self {
            dropped: self.dropped,
            ..Self::default()
        };
    }

    /// The four histograms as one interval of an HdrHistogram interval log, tagged.
    pub fn write_hdr(&self, path: &str) -> Result<(), String> {
        let mut file =
            std::fs::File::create(path).map_err(|e| format!("cannot create {path}: {e}"))?;
        let mut serializer = V2DeflateSerializer::new();
        let mut log = IntervalLogWriterBuilder::new()
            .add_comment("steadyd timing histograms, values in nanoseconds")
            .with_start_time(self.since_wall)
            .with_base_time(self.since_wall)
            .begin_log_with(&mut file, &mut serializer)
            .map_err(|e| format!("cannot write {path}: {e}"))?;
        let duration = self.since.elapsed();
        let t = &self.timing;
        for (tag, h) in [
            ("wake_latency", &t.wake_latency),
            ("compute", &t.compute),
            ("round_trip", &t.round_trip),
            ("period", &t.period),
        ] {
            log.write_histogram(h, Duration::ZERO, duration, Tag::new(tag))
                .map_err(|e| format!("cannot write {path}: {e:?}"))?;
        }
        Ok(())
    }
}
