//! The bench's PNGs: the wake-latency distribution on log axes, the percentile spectrum
//! (latency against 1/(1-q), HdrHistogram's usual plot) and the daemon against the OS limit
//! (cyclictest, else the bare loop with PM QoS) with the goal drawn in.

use super::report::{WAKE_P99_RATIO_GOAL, wake_latency_ratio};
use hdrhistogram::Histogram;
use std::path::Path;
use steady_ipc::timing::percentiles;
use steady_plot::{Figure, Panel, PlotError, Series, render_png};

/// Log-spaced bins per decade for the distribution plot.
const BINS_PER_DECADE: f64 = 20.0;

pub struct Histograms<'a> {
    pub bare_no_pm_qos: &'a Histogram<u64>,
    pub bare_pm_qos: &'a Histogram<u64>,
    pub cyclictest: Option<&'a Histogram<u64>>,
    /// Tagged as in the interval logs: wake_latency, compute, step, sensor_to_actuator, period.
    pub daemon: &'a [(String, Histogram<u64>)],
    pub plant: &'a [(String, Histogram<u64>)],
}

fn tagged<'h>(set: &'h [(String, Histogram<u64>)], tag: &str) -> Option<&'h Histogram<u64>> {
    set.iter().find(|(t, _)| t == tag).map(|(_, h)| h)
}

/// (bin centre us, count) for non-empty log-spaced bins.
fn distribution(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    let mut bins: std::collections::BTreeMap<i64, u64> = Default::default();
    for v in h.iter_recorded() {
        let us = v.value_iterated_to() as f64 / 1e3;
        let bin = (us.max(1e-3).log10() * BINS_PER_DECADE).floor() as i64;
        *bins.entry(bin).or_default() += v.count_at_value();
    }
    bins.into_iter()
        .map(|(b, n)| (10f64.powf((b as f64 + 0.5) / BINS_PER_DECADE), n as f64))
        .collect()
}

/// (1/(1-q), latency us) from q = 0 up to the last recorded value.
fn spectrum(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    let count = h.len() as f64;
    let mut pts: Vec<(f64, f64)> = h
        .iter_quantiles(5)
        .map(|v| (v.quantile_iterated_to(), v.value_iterated_to() as f64 / 1e3))
        .filter(|&(q, _)| q < 1.0)
        .map(|(q, us)| (1.0 / (1.0 - q), us))
        // Beyond 1/(1-q) = count the run cannot resolve a level: the maximum stands there.
        .filter(|&(x, _)| x < count)
        .collect();
    pts.push((count, h.max() as f64 / 1e3));
    pts
}

/// Writes the three PNGs into `dir`; returns their paths.
pub fn write(dir: &Path, h: &Histograms) -> Result<Vec<String>, PlotError> {
    let f = Figures {
        h,
        empty: Histogram::new(3).expect("static bounds"),
    };
    [
        ("latency_histogram.png", f.distributions()),
        ("percentile_spectrum.png", f.spectra()),
        ("daemon_vs_bare.png", f.daemon_vs_limit()),
    ]
    .into_iter()
    .map(|(name, figure)| {
        let path = dir.join(name);
        render_png(&figure, &path)?;
        Ok(path.display().to_string())
    })
    .collect()
}

type View = fn(&Histogram<u64>) -> Vec<(f64, f64)>;

const PER_BIN: &str = "cycles per bin (20 bins per decade)";
const SPECTRUM_X: &str = "1/(1-q)  (10 = p90, 100 = p99, ...)";

/// The figures drawn from the histograms; a figure a loop did not log is drawn empty.
struct Figures<'a> {
    h: &'a Histograms<'a>,
    empty: Histogram<u64>,
}

fn two_panels(title: &str, a: Panel, b: Panel) -> Figure {
    Figure {
        title: title.into(),
        cols: 2,
        panels: vec![a, b],
    }
}

impl Figures<'_> {
    fn daemon(&self, tag: &str) -> &Histogram<u64> {
        tagged(self.h.daemon, tag).unwrap_or(&self.empty)
    }

    fn plant(&self, tag: &str) -> &Histogram<u64> {
        tagged(self.h.plant, tag).unwrap_or(&self.empty)
    }

    /// The wake latency of the bare loop, steadyd and the plant.
    fn wake(&self, view: View) -> Vec<Series> {
        vec![
            Series::new("bare loop", 7, view(self.h.bare_pm_qos)).dashed(),
            Series::new("steadyd", 0, view(self.daemon("wake_latency"))),
            Series::new("steady-plant", 1, view(self.plant("wake_latency"))),
        ]
    }

    /// steadyd's compute and step, and the plant's compute.
    fn compute(&self, view: View) -> Vec<Series> {
        vec![
            Series::new("steadyd compute", 0, view(self.daemon("compute"))),
            Series::new("steadyd step", 0, view(self.daemon("step"))).dashed(),
            Series::new("plant compute", 1, view(self.plant("compute"))),
        ]
    }

    fn distributions(&self) -> Figure {
        let mut compute = self.compute(distribution);
        compute.push(Series::new("plant step", 1, distribution(self.plant("step"))).dashed());
        two_panels(
            "Wake latency and compute: distribution",
            Panel::new(
                "(a) wake latency",
                "wake latency [us]",
                PER_BIN,
                self.wake(distribution),
            )
            .log_log(),
            Panel::new("(b) compute and step", "time [us]", PER_BIN, compute).log_log(),
        )
    }

    fn spectra(&self) -> Figure {
        let mut compute = self.compute(spectrum);
        let s2a = spectrum(self.plant("sensor_to_actuator"));
        compute.push(Series::new("sensor to actuator", 3, s2a));
        two_panels(
            "Percentile spectrum",
            Panel::new(
                "(a) wake latency",
                SPECTRUM_X,
                "wake latency [us]",
                self.wake(spectrum),
            )
            .log_log(),
            Panel::new(
                "(b) compute and sensor to actuator",
                SPECTRUM_X,
                "time [us]",
                compute,
            )
            .log_log(),
        )
    }

    /// steadyd's wake latency against the OS limit (cyclictest, else the bare loop with
    /// PM QoS), and their ratio with the goal.
    fn daemon_vs_limit(&self) -> Figure {
        let (limit, limit_name) = match self.h.cyclictest {
            Some(c) => (c, "cyclictest"),
            None => (self.h.bare_pm_qos, "bare loop"),
        };
        let mut wake = vec![
            Series::new("bare loop, no PM QoS", 8, spectrum(self.h.bare_no_pm_qos)).dashed(),
            Series::new("bare loop, PM QoS", 7, spectrum(self.h.bare_pm_qos)).dashed(),
        ];
        wake.extend(
            self.h
                .cyclictest
                .map(|c| Series::new("cyclictest", 2, spectrum(c)).dashed()),
        );
        wake.push(Series::new(
            "steadyd",
            0,
            spectrum(self.daemon("wake_latency")),
        ));
        two_panels(
            "steadyd against the OS limit on its core (same run, same priority)",
            Panel::new("(a) wake latency", SPECTRUM_X, "wake latency [us]", wake).log_log(),
            Panel {
                log_x: true,
                ..Panel::new(
                    format!("(b) steadyd / {limit_name} at p50, p90, p99, p99.9, p99.99, max"),
                    SPECTRUM_X,
                    "wake-latency ratio",
                    ratio_series(self.daemon("wake_latency"), limit),
                )
            },
        )
    }
}

/// The daemon's wake latency over `limit`'s at each level, and the goal's line. A level is
/// shown only if the run holds enough cycles to resolve it; the maximum sits at
/// 1/(1-q) = cycles.
fn ratio_series(daemon: &Histogram<u64>, limit: &Histogram<u64>) -> Vec<Series> {
    let d = percentiles(daemon);
    let ratio = wake_latency_ratio(&d, &percentiles(limit));
    let count = d.count as f64;
    let at = [2.0, 10.0, 100.0, 1e3, 1e4, count];
    let ratio_points: Vec<(f64, f64)> = at
        .iter()
        .zip(ratio)
        .enumerate()
        .filter(|&(i, (&x, _))| i == 5 || x < count)
        .filter_map(|(_, (&x, r))| r.map(|r| (x, r)))
        .collect();
    let goal = vec![
        (1.0, WAKE_P99_RATIO_GOAL),
        (count.max(10.0), WAKE_P99_RATIO_GOAL),
    ];
    vec![
        Series::new("ratio", 0, ratio_points),
        Series::new("goal (p99)", 3, goal).dashed(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distribution_conserves_counts_and_spectrum_ends_at_the_maximum() {
        let mut h = steady_ipc::timing::histogram();
        for v in [5_000u64, 5_100, 20_000, 20_000, 350_000] {
            h.record(v).unwrap();
        }
        let d = distribution(&h);
        assert_eq!(d.iter().map(|p| p.1).sum::<f64>(), 5.0);
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        let s = spectrum(&h);
        assert_eq!(*s.last().unwrap(), (5.0, h.max() as f64 / 1e3));
        assert!((s.last().unwrap().1 - 350.0).abs() < 0.5);
        assert!(s.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
    }
}
