//! The bench's results as JSON (for machines), text (for people) and CSV (for plots
//! elsewhere). Every percentile is in nanoseconds; ratios are the daemon's wake latency
//! over a baseline's (cyclictest's, the bare loop's) on the same core in the same run.

use super::Baseline;
use super::bare::BareLoop;
use hdrhistogram::Histogram;
use serde_json::{Value, json};
use steady_ipc::timing::percentiles;
use steady_ipc::{LoopStats, Percentiles};

pub struct Settings {
    pub seconds: f64,
    pub bare_seconds: f64,
    pub sync: super::SyncArg,
    pub load: super::load::LoadKind,
    pub period_ns: i64,
    pub priority: i32,
    pub daemon_core: usize,
    pub plant_core: usize,
}

/// The baselines before and after the live window, and both merged.
pub struct Baselines {
    pub before: Baseline,
    pub after: Baseline,
    pub bare_no_pm_qos: BareLoop,
    pub bare_pm_qos: BareLoop,
    pub cyclictest: Option<Histogram<u64>>,
}

impl Baselines {
    pub fn new(before: Baseline, after: Baseline) -> Self {
        let cyclictest = match (&before.cyclictest, &after.cyclictest) {
            (Some(a), Some(b)) => {
                let mut h = a.wake_latency.clone();
                let _ = h.add(&b.wake_latency);
                Some(h)
            }
            _ => None,
        };
        Self {
            bare_no_pm_qos: BareLoop::merged(&before.bare_no_pm_qos, &after.bare_no_pm_qos),
            bare_pm_qos: BareLoop::merged(&before.bare_pm_qos, &after.bare_pm_qos),
            cyclictest,
            before,
            after,
        }
    }
}

pub struct BenchResult {
    pub settings: Settings,
    pub machine: super::machine::Machine,
    pub baseline: Baselines,
    pub daemon: LoopStats,
    pub plant: LoopStats,
    pub daemon_sched_fifo: bool,
    /// Load work per second over the whole bench (sweeps or messages).
    pub load_rate_per_s: f64,
    /// Refusals and other things a reader must know.
    pub notes: Vec<String>,
    pub files: Vec<String>,
    /// The daemon's every cycle, when the bench had a run folder.
    pub recording: Option<steady_record::RecordSummary>,
}

/// Goal: the daemon's wake-latency p99 at most 1.25 times cyclictest's on its core.
pub const WAKE_P99_RATIO_GOAL: f64 = 1.25;
/// Goals for sensor to actuator (the plant's figure): p50 and p99, ns.
pub const SENSOR_TO_ACTUATOR_P50_GOAL_NS: i64 = 60_000;
pub const SENSOR_TO_ACTUATOR_P99_GOAL_NS: i64 = 250_000;
/// Goal: the daemon's cycles without a new sample, as a fraction of its cycles.
pub const STALE_FRACTION_GOAL: f64 = 0.001;
/// Goal: controller compute (the daemon's step figure) p99 under 5 us.
pub const STEP_P99_GOAL_NS: i64 = 5_000;

pub fn percentiles_json(p: &Percentiles) -> Value {
    json!({
        "count": p.count, "p50_ns": p.p50, "p90_ns": p.p90, "p99_ns": p.p99,
        "p999_ns": p.p999, "p9999_ns": p.p9999, "max_ns": p.max,
    })
}

fn levels(p: &Percentiles) -> [i64; 6] {
    [p.p50, p.p90, p.p99, p.p999, p.p9999, p.max]
}

const LEVEL_NAMES: [&str; 6] = ["p50", "p90", "p99", "p999", "p9999", "max"];

/// Daemon over bare loop at each level; None where the bare value is 0.
pub fn wake_latency_ratio(daemon: &Percentiles, bare: &Percentiles) -> [Option<f64>; 6] {
    let (d, b) = (levels(daemon), levels(bare));
    std::array::from_fn(|i| (b[i] > 0).then(|| d[i] as f64 / b[i] as f64))
}

fn loop_json(s: &LoopStats) -> Value {
    json!({
        "cycles": s.cycles,
        "overruns": s.overruns,
        "stale_cycles": s.stale_cycles,
        "dropped_records": s.dropped_records,
        "wake_latency": percentiles_json(&s.wake_latency),
        "compute": percentiles_json(&s.compute),
        "step": percentiles_json(&s.step),
        "sensor_to_actuator": percentiles_json(&s.sensor_to_actuator),
        "period": percentiles_json(&s.period),
        "rt_system_allocations": s.rt_system_allocations,
        "rt_pool_allocations": s.rt_pool_allocations,
    })
}

fn bare_json(b: &BareLoop) -> Value {
    json!({
        "cycles": b.cycles,
        "overruns": b.overruns,
        "pm_qos_held": b.pm_qos,
        "wake_latency": percentiles_json(&percentiles(&b.wake_latency)),
        "period": percentiles_json(&percentiles(&b.period)),
    })
}

fn ratio_json(ratio: [Option<f64>; 6]) -> Value {
    let map: serde_json::Map<String, Value> = LEVEL_NAMES
        .iter()
        .zip(ratio)
        .map(|(n, r)| (n.to_string(), json!(r)))
        .collect();
    Value::Object(map)
}

impl BenchResult {
    /// The daemon's wake latency over cyclictest's, if it ran.
    pub fn ratio_vs_cyclictest(&self) -> Option<[Option<f64>; 6]> {
        let c = self.baseline.cyclictest.as_ref()?;
        Some(wake_latency_ratio(
            &self.daemon.wake_latency,
            &percentiles(c),
        ))
    }

    /// The daemon's wake latency over the bare loop's with PM QoS held (as steadyd runs).
    pub fn ratio_vs_bare(&self) -> [Option<f64>; 6] {
        wake_latency_ratio(
            &self.daemon.wake_latency,
            &percentiles(&self.baseline.bare_pm_qos.wake_latency),
        )
    }

    fn wake_goal_met(&self) -> Option<bool> {
        self.ratio_vs_cyclictest()
            .map(|r| r[2].is_some_and(|r| r <= WAKE_P99_RATIO_GOAL))
    }

    pub fn stale_fraction(&self) -> f64 {
        self.daemon.stale_cycles as f64 / self.daemon.cycles.max(1) as f64
    }

    fn sensor_to_actuator_met(&self) -> bool {
        let p = &self.plant.sensor_to_actuator;
        p.count > 0
            && p.p50 <= SENSOR_TO_ACTUATOR_P50_GOAL_NS
            && p.p99 <= SENSOR_TO_ACTUATOR_P99_GOAL_NS
    }

    fn step_goal_met(&self) -> bool {
        self.daemon.step.count > 0 && self.daemon.step.p99 < STEP_P99_GOAL_NS
    }

    pub fn to_json(&self) -> Value {
        let s = &self.settings;
        let b = &self.baseline;
        let cyclictest = |c: &Option<super::cyclictest::Cyclictest>| {
            c.as_ref().map(|c| {
                json!({
                    "command": c.command,
                    "overflows": c.overflows,
                    "wake_latency": percentiles_json(&percentiles(&c.wake_latency)),
                })
            })
        };
        json!({
            "machine": self.machine.to_json(),
            "settings": {
                "seconds": s.seconds,
                "bare_seconds_each": s.bare_seconds,
                "daemon_sync": s.sync.name(),
                "load": s.load.name(),
                "load_description": s.load.description(),
                "load_rate_per_s": self.load_rate_per_s,
                "period_ns": s.period_ns,
                "priority": s.priority,
                "daemon_core": s.daemon_core,
                "plant_core": s.plant_core,
                "daemon_sched_fifo": self.daemon_sched_fifo,
                "daemon_stale_timeout_ms": steady_rt::TimingProfile::default().stale_timeout_ms(),
            },
            "bare_loop": {
                "without_pm_qos": {
                    "before": bare_json(&b.before.bare_no_pm_qos),
                    "after": bare_json(&b.after.bare_no_pm_qos),
                    "all": bare_json(&b.bare_no_pm_qos),
                },
                "with_pm_qos": {
                    "before": bare_json(&b.before.bare_pm_qos),
                    "after": bare_json(&b.after.bare_pm_qos),
                    "all": bare_json(&b.bare_pm_qos),
                },
            },
            "cyclictest": b.cyclictest.as_ref().map(|all| json!({
                "before": cyclictest(&b.before.cyclictest),
                "after": cyclictest(&b.after.cyclictest),
                "all": {"wake_latency": percentiles_json(&percentiles(all))},
            })),
            "daemon": loop_json(&self.daemon),
            "plant": loop_json(&self.plant),
            "sensor_to_actuator": percentiles_json(&self.plant.sensor_to_actuator),
            "stale_fraction": self.stale_fraction(),
            "wake_latency_ratio": {
                "vs_cyclictest": self.ratio_vs_cyclictest().map(ratio_json),
                "vs_bare_loop_with_pm_qos": ratio_json(self.ratio_vs_bare()),
            },
            "goals": {
                "wake_latency_p99_ratio_max": WAKE_P99_RATIO_GOAL,
                "wake_latency_p99_met": self.wake_goal_met(),
                "sensor_to_actuator_p50_max_ns": SENSOR_TO_ACTUATOR_P50_GOAL_NS,
                "sensor_to_actuator_p99_max_ns": SENSOR_TO_ACTUATOR_P99_GOAL_NS,
                "sensor_to_actuator_met": self.sensor_to_actuator_met(),
                "stale_fraction_max": STALE_FRACTION_GOAL,
                "stale_fraction_met": self.stale_fraction() <= STALE_FRACTION_GOAL,
                "controller_step_p99_max_ns": STEP_P99_GOAL_NS,
                "controller_step_p99_met": self.step_goal_met(),
                "rt_system_allocations_met": self.daemon.rt_system_allocations == 0,
            },
            "notes": self.notes,
            "files": self.files,
            "recording": self.recording,
        })
    }

    /// Rows of (source, figure, percentiles), in the order the text and the CSV show them.
    pub fn rows(&self) -> Vec<(&'static str, &'static str, Percentiles)> {
        let mut rows = Vec::new();
        let b = &self.baseline;
        for (name, bare) in [
            ("bare_no_pm_qos", &b.bare_no_pm_qos),
            ("bare_pm_qos", &b.bare_pm_qos),
        ] {
            rows.push((name, "wake_latency", percentiles(&bare.wake_latency)));
            rows.push((name, "period", percentiles(&bare.period)));
        }
        if let Some(c) = &b.cyclictest {
            rows.push(("cyclictest", "wake_latency", percentiles(c)));
        }
        for (name, s) in [("daemon", &self.daemon), ("plant", &self.plant)] {
            rows.push((name, "wake_latency", s.wake_latency));
            rows.push((name, "compute", s.compute));
            rows.push((name, "step", s.step));
            rows.push((name, "sensor_to_actuator", s.sensor_to_actuator));
            rows.push((name, "period", s.period));
        }
        rows
    }

    pub fn to_csv(&self) -> String {
        let mut out =
            String::from("source,figure,count,p50_ns,p90_ns,p99_ns,p999_ns,p9999_ns,max_ns\n");
        for (source, figure, p) in self.rows() {
            let [a, b, c, d, e, f] = levels(&p);
            out += &format!("{source},{figure},{},{a},{b},{c},{d},{e},{f}\n", p.count);
        }
        out
    }

    pub fn to_text(&self) -> String {
        let mut out = self.heading();
        out += &self.table();
        out += &self.ratio_lines();
        out += &self.counts_line();
        out += &self.goals_line();
        for note in &self.notes {
            out += &format!("note: {note}\n");
        }
        for f in &self.files {
            out += &format!("wrote {f}\n");
        }
        if let Some(r) = &self.recording {
            out += &format!(
                "recorded {} cycles, {} dropped, to {}\n",
                r.cycles,
                r.dropped_cycles,
                r.file.display()
            );
        }
        out
    }

    fn heading(&self) -> String {
        let s = &self.settings;
        format!(
            "steadyctl bench: {} s daemon and plant, bare loop {} s before and after; load {}; \
             period {} us; SCHED_FIFO {}; daemon core {}, plant core {}\n{}\n\n",
            s.seconds,
            s.bare_seconds,
            s.load.name(),
            s.period_ns / 1000,
            s.priority,
            s.daemon_core,
            s.plant_core,
            self.machine.one_line(),
        )
    }

    /// Every row of [`Self::rows`] in microseconds.
    fn table(&self) -> String {
        let row = |cells: [&str; 8]| {
            let [name, count, levels @ ..] = cells;
            let levels: String = levels.iter().map(|l| format!("{l:>9}")).collect();
            format!("{name:<26}{count:>8}{levels}\n")
        };
        let mut out = row([
            "figure [us]",
            "count",
            "p50",
            "p90",
            "p99",
            "p99.9",
            "p99.99",
            "max",
        ]);
        for (source, figure, p) in self.rows() {
            let name = format!("{source} {figure}");
            let count = p.count.to_string();
            let [a, b, c, d, e, f] = levels(&p).map(us);
            out += &row([&name, &count, &a, &b, &c, &d, &e, &f]);
        }
        out
    }

    fn ratio_lines(&self) -> String {
        let shown = |ratio: [Option<f64>; 6]| {
            LEVEL_NAMES
                .iter()
                .zip(ratio)
                .map(|(n, r)| match r {
                    Some(r) => format!("{n} {r:.2}x"),
                    None => format!("{n} -"),
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "\nwake latency, daemon / cyclictest: {}\n\
             wake latency, daemon / bare loop with PM QoS: {}\n",
            self.ratio_vs_cyclictest()
                .map_or("cyclictest not installed".into(), shown),
            shown(self.ratio_vs_bare())
        )
    }

    fn counts_line(&self) -> String {
        format!(
            "overruns: bare {}, daemon {}, plant {}; stale: daemon {} cycles without a new \
             sample ({:.3} %), plant {} ticks without the answering command; dropped records: \
             daemon {}, plant {}; RT thread: {} calls into the system allocator\n",
            self.baseline.bare_pm_qos.overruns,
            self.daemon.overruns,
            self.plant.overruns,
            self.daemon.stale_cycles,
            100.0 * self.stale_fraction(),
            self.plant.stale_cycles,
            self.daemon.dropped_records,
            self.plant.dropped_records,
            self.daemon.rt_system_allocations,
        )
    }

    fn goals_line(&self) -> String {
        let met = |b: bool| if b { "met" } else { "NOT met" };
        let p = &self.plant.sensor_to_actuator;
        let wake = match (self.wake_goal_met(), self.ratio_vs_cyclictest()) {
            (Some(m), Some(r)) => format!(
                "{} ({})",
                met(m),
                r[2].map_or("-".into(), |r| format!("{r:.2}x"))
            ),
            _ => "not measured (no cyclictest)".into(),
        };
        format!(
            "goals: sensor to actuator p50 <= 60 us and p99 <= 250 us: {} ({} / {} us); \
             stale <= 0.1 %: {}; daemon wake-latency p99 <= 1.25x cyclictest's: {wake}; \
             controller step p99 under 5 us: {} ({} us; the whole cycle's compute, IPC \
             included: {} us)\n",
            met(self.sensor_to_actuator_met()),
            us(p.p50),
            us(p.p99),
            met(self.stale_fraction() <= STALE_FRACTION_GOAL),
            met(self.step_goal_met()),
            us(self.daemon.step.p99),
            us(self.daemon.compute.p99),
        )
    }
}

/// Nanoseconds shown in microseconds.
fn us(ns: i64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_is_daemon_over_bare_and_skips_empty_levels() {
        let bare = Percentiles {
            count: 10,
            p50: 10_000,
            p90: 20_000,
            p99: 40_000,
            p999: 0,
            p9999: 0,
            max: 80_000,
        };
        let daemon = Percentiles {
            p50: 11_000,
            p99: 44_000,
            max: 40_000,
            ..bare
        };
        let r = wake_latency_ratio(&daemon, &bare);
        assert!((r[0].unwrap() - 1.1).abs() < 1e-12);
        assert!((r[1].unwrap() - 1.0).abs() < 1e-12);
        assert!((r[2].unwrap() - 1.1).abs() < 1e-12);
        assert_eq!((r[3], r[4]), (None, None));
        assert!((r[5].unwrap() - 0.5).abs() < 1e-12);
    }
}
