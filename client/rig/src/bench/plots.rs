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
    let empty = Histogram::new(3).expect("static bounds");
    let daemon = |t| tagged(h.daemon, t).unwrap_or(&empty);
    let plant = |t| tagged(h.plant, t).unwrap_or(&empty);
    let mut written = Vec::new();
    let mut render = |name: &str, figure: Figure| -> Result<(), PlotError> {
        let path = dir.join(name);
        render_png(&figure, &path)?;
        written.push(path.display().to_string());
        Ok(())
    };

    // The wake latency of the bare loop, steadyd and the plant, as a distribution or a
    // spectrum.
    let wake = |view: fn(&Histogram<u64>) -> Vec<(f64, f64)>| {
        vec![
            Series::new("bare loop", 7, view(h.bare_pm_qos)).dashed(),
            Series::new("steadyd", 0, view(daemon("wake_latency"))),
            Series::new("steady-plant", 1, view(plant("wake_latency"))),
        ]
    };

    let per_bin = "cycles per bin (20 bins per decade)";
    render(
        "latency_histogram.png",
        Figure {
            title: "Wake latency and compute: distribution".into(),
            cols: 2,
            panels: vec![
                Panel::new(
                    "(a) wake latency",
                    "wake latency [us]",
                    per_bin,
                    wake(distribution),
                )
                .log_log(),
                Panel::new(
                    "(b) compute and step",
                    "time [us]",
                    per_bin,
                    vec![
                        Series::new("steadyd compute", 0, distribution(daemon("compute"))),
                        Series::new("steadyd step", 0, distribution(daemon("step"))).dashed(),
                        Series::new("plant compute", 1, distribution(plant("compute"))),
                        Series::new("plant step", 1, distribution(plant("step"))).dashed(),
                    ],
                )
                .log_log(),
            ],
        },
    )?;

    let spectrum_x = "1/(1-q)  (10 = p90, 100 = p99, ...)";
    render(
        "percentile_spectrum.png",
        Figure {
            title: "Percentile spectrum".into(),
            cols: 2,
            panels: vec![
                Panel::new(
                    "(a) wake latency",
                    spectrum_x,
                    "wake latency [us]",
                    wake(spectrum),
                )
                .log_log(),
                Panel::new(
                    "(b) compute and sensor to actuator",
                    spectrum_x,
                    "time [us]",
                    vec![
                        Series::new("steadyd compute", 0, spectrum(daemon("compute"))),
                        Series::new("steadyd step", 0, spectrum(daemon("step"))).dashed(),
                        Series::new("plant compute", 1, spectrum(plant("compute"))),
                        Series::new(
                            "sensor to actuator",
                            3,
                            spectrum(plant("sensor_to_actuator")),
                        ),
                    ],
                )
                .log_log(),
            ],
        },
    )?;

    let d = percentiles(daemon("wake_latency"));
    let (limit, limit_name) = match h.cyclictest {
        Some(c) => (c, "cyclictest"),
        None => (h.bare_pm_qos, "bare loop"),
    };
    let ratio = wake_latency_ratio(&d, &percentiles(limit));
    // A level is shown only if the run holds enough cycles to resolve it; the maximum
    // sits at 1/(1-q) = cycles.
    let count = d.count as f64;
    let at = [2.0, 10.0, 100.0, 1e3, 1e4, count];
    let ratio_points: Vec<(f64, f64)> = at
        .iter()
        .zip(ratio)
        .enumerate()
        .filter(|&(i, (&x, _))| i == 5 || x < count)
        .filter_map(|(_, (&x, r))| r.map(|r| (x, r)))
        .collect();
    let goal: Vec<(f64, f64)> = vec![
        (1.0, WAKE_P99_RATIO_GOAL),
        (count.max(10.0), WAKE_P99_RATIO_GOAL),
    ];
    let mut wake = vec![
        Series::new("bare loop, no PM QoS", 8, spectrum(h.bare_no_pm_qos)).dashed(),
        Series::new("bare loop, PM QoS", 7, spectrum(h.bare_pm_qos)).dashed(),
    ];
    wake.extend(
        h.cyclictest
            .map(|c| Series::new("cyclictest", 2, spectrum(c)).dashed()),
    );
    wake.push(Series::new("steadyd", 0, spectrum(daemon("wake_latency"))));
    render(
        "daemon_vs_bare.png",
        Figure {
            title: "steadyd against the OS limit on its core (same run, same priority)".into(),
            cols: 2,
            panels: vec![
                Panel::new("(a) wake latency", spectrum_x, "wake latency [us]", wake).log_log(),
                Panel {
                    log_x: true,
                    ..Panel::new(
                        format!("(b) steadyd / {limit_name} at p50, p90, p99, p99.9, p99.99, max"),
                        spectrum_x,
                        "wake-latency ratio",
                        vec![
                            Series::new("ratio", 0, ratio_points),
                            Series::new("goal (p99)", 3, goal).dashed(),
                        ],
                    )
                },
            ],
        },
    )?;
    Ok(written)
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
