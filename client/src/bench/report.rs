//! The bench's results as JSON (for machines), text (for people) and CSV (for plots
//! elsewhere). Every percentile is in nanoseconds; ratios are daemon over bare loop.

use super::bare::BareLoop;
use serde_json::{Value, json};
use steady_ipc::timing::percentiles;
use steady_ipc::{LoopStats, Percentiles};

pub struct Settings {
    pub seconds: f64,
    pub bare_seconds: f64,
    pub load: super::load::LoadKind,
    pub period_ns: i64,
    pub priority: i32,
    pub daemon_core: usize,
    pub plant_core: usize,
}

pub struct BenchResult {
    pub settings: Settings,
    pub machine: super::machine::Machine,
    pub bare_before: BareLoop,
    pub bare_after: BareLoop,
    /// Before and after merged: what the daemon is compared with.
    pub bare_all: BareLoop,
    pub daemon: LoopStats,
    pub plant: LoopStats,
    pub daemon_sched_fifo: bool,
    /// Load work per second over the whole bench (sweeps or messages).
    pub load_rate_per_s: f64,
    /// Refusals and other things a reader must know.
    pub notes: Vec<String>,
    pub files: Vec<String>,
    /// The daemon's every cycle, when the bench had a run folder.
    pub recording: Option<crate::record::RecordSummary>,
}

/// Goal of the timing issue: the daemon's wake-latency p99 within 10 % of the OS limit.
pub const WAKE_P99_RATIO_GOAL: f64 = 1.10;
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
    })
}

fn bare_json(b: &BareLoop) -> Value {
    json!({
        "cycles": b.cycles,
        "overruns": b.overruns,
        "wake_latency": percentiles_json(&percentiles(&b.wake_latency)),
        "period": percentiles_json(&percentiles(&b.period)),
    })
}

impl BenchResult {
    pub fn ratio(&self) -> [Option<f64>; 6] {
        wake_latency_ratio(
            &self.daemon.wake_latency,
            &percentiles(&self.bare_all.wake_latency),
        )
    }

    fn step_goal_met(&self) -> bool {
        self.daemon.step.count > 0 && self.daemon.step.p99 < STEP_P99_GOAL_NS
    }

    pub fn to_json(&self) -> Value {
        let s = &self.settings;
        let ratio = self.ratio();
        let ratio_json: serde_json::Map<String, Value> = LEVEL_NAMES
            .iter()
            .zip(ratio)
            .map(|(n, r)| (n.to_string(), json!(r)))
            .collect();
        json!({
            "machine": self.machine.to_json(),
            "settings": {
                "seconds": s.seconds,
                "bare_seconds_each": s.bare_seconds,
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
                "before": bare_json(&self.bare_before),
                "after": bare_json(&self.bare_after),
                "all": bare_json(&self.bare_all),
            },
            "daemon": loop_json(&self.daemon),
            "plant": loop_json(&self.plant),
            "wake_latency_ratio": ratio_json,
            "goals": {
                "wake_latency_p99_ratio_max": WAKE_P99_RATIO_GOAL,
                "wake_latency_p99_met": ratio[2].is_some_and(|r| r <= WAKE_P99_RATIO_GOAL),
                "controller_step_p99_max_ns": STEP_P99_GOAL_NS,
                "controller_step_p99_met": self.step_goal_met(),
            },
            "notes": self.notes,
            "files": self.files,
            "recording": self.recording,
        })
    }

    /// Rows of (source, figure, percentiles), in the order the text and the CSV show them.
    pub fn rows(&self) -> Vec<(&'static str, &'static str, Percentiles)> {
        let mut rows = Vec::new();
        for (name, b) in [
            ("bare_before", &self.bare_before),
            ("bare_after", &self.bare_after),
            ("bare_all", &self.bare_all),
        ] {
            rows.push((name, "wake_latency", percentiles(&b.wake_latency)));
            rows.push((name, "period", percentiles(&b.period)));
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
        let s = &self.settings;
        let mut out = format!(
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
        );
        out += &format!(
            "{:<26}{:>8}{:>9}{:>9}{:>9}{:>9}{:>9}{:>9}\n",
            "figure [us]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
        );
        let us = |v: i64| format!("{:.1}", v as f64 / 1e3);
        for (source, figure, p) in self.rows() {
            let [a, b, c, d, e, f] = levels(&p);
            out += &format!(
                "{:<26}{:>8}{:>9}{:>9}{:>9}{:>9}{:>9}{:>9}\n",
                format!("{source} {figure}"),
                p.count,
                us(a),
                us(b),
                us(c),
                us(d),
                us(e),
                us(f)
            );
        }
        let ratio = self.ratio();
        let shown: Vec<String> = LEVEL_NAMES
            .iter()
            .zip(ratio)
            .map(|(n, r)| match r {
                Some(r) => format!("{n} {r:.2}x"),
                None => format!("{n} -"),
            })
            .collect();
        out += &format!("\nwake latency, daemon / bare loop: {}\n", shown.join(", "));
        out += &format!(
            "overruns: bare {}, daemon {}, plant {}; stale: daemon {} cycles without a new \
             sample, plant {} ticks without a new command; dropped records: daemon {}, plant {}\n",
            self.bare_all.overruns,
            self.daemon.overruns,
            self.plant.overruns,
            self.daemon.stale_cycles,
            self.plant.stale_cycles,
            self.daemon.dropped_records,
            self.plant.dropped_records,
        );
        let met = |b: bool| if b { "met" } else { "NOT met" };
        out += &format!(
            "goals: daemon wake-latency p99 within 10 % of the bare loop's: {} ({}); \
             controller step p99 under 5 us: {} ({} us; the whole cycle's compute, IPC \
             included: {} us)\n",
            met(ratio[2].is_some_and(|r| r <= WAKE_P99_RATIO_GOAL)),
            ratio[2].map_or("-".into(), |r| format!("{r:.2}x")),
            met(self.step_goal_met()),
            us(self.daemon.step.p99),
            us(self.daemon.compute.p99),
        );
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
