//! Preallocated HdrHistograms for the RT thread's timing figures: recording never
//! allocates (values past the top are clamped), reading percentiles happens rarely.

use hdrhistogram::Histogram;

/// Wake latency, compute, round trip and period, in nanoseconds.
pub struct Timing {
    pub wake_latency: Histogram<u64>,
    pub compute: Histogram<u64>,
    pub round_trip: Histogram<u64>,
    pub period: Histogram<u64>,
}

const MAX_NS: u64 = 10_000_000_000;

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("static bounds are valid")
}

impl Timing {
    pub fn new() -> Self {
        Self {
            wake_latency: histogram(),
            compute: histogram(),
            round_trip: histogram(),
            period: histogram(),
        }
    }

    #[inline]
    pub fn record(h: &mut Histogram<u64>, ns: i64) {
        h.saturating_record(ns.clamp(1, MAX_NS as i64) as u64);
    }

    /// p50, p99, p99.9, max.
    pub fn summary(h: &Histogram<u64>) -> [i64; 4] {
        if h.is_empty() {
            return [0; 4];
        }
        [
            h.value_at_quantile(0.5) as i64,
            h.value_at_quantile(0.99) as i64,
            h.value_at_quantile(0.999) as i64,
            h.max() as i64,
        ]
    }
}

impl Default for Timing {
    fn default() -> Self {
        Self::new()
    }
}
