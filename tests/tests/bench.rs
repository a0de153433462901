//! `steadyctl bench` as a user runs it: the real daemon and plant, the OS limit before and
//! after (the bare loop without and with PM QoS, cyclictest when installed). Timing goals
//! are not asserted here (they live in docs/performance.md); what is asserted is that
//! every figure is there, that the counts add up and that each figure and ratio is read
//! off the histograms the run logged.

use hdrhistogram::Histogram;
use serde_json::Value;
use std::time::Instant;
use steady_tests::{command, unique_prefix};

fn bench(args: &[&str]) -> Value {
    let prefix = unique_prefix("bench");
    let out = command("steadyctl")
        .args(["bench", "--json", "--prefix", &prefix])
        .args(args)
        // Under cargo, steadyctl would first build its sibling binaries; the test has.
        .env_remove("CARGO")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "steadyctl bench {args:?}: {stderr}");
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

fn at<'v>(v: &'v Value, path: &str) -> &'v Value {
    path.split('.').fold(v, |v, key| {
        v.get(key)
            .unwrap_or_else(|| panic!("{path}: '{key}' missing in {v}"))
    })
}

fn n(v: &Value, path: &str) -> f64 {
    at(v, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number"))
}

const LEVELS: [&str; 6] = [
    "p50_ns", "p90_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns",
];

/// A figure with `count` values: every level present, positive and in order.
fn figure(v: &Value, path: &str, count: f64) {
    assert_eq!(n(v, &format!("{path}.count")), count, "{path}.count");
    let levels: Vec<f64> = LEVELS
        .iter()
        .map(|l| n(v, &format!("{path}.{l}")))
        .collect();
    assert!(levels[0] > 0.0, "{path}: p50 {}", levels[0]);
    assert!(
        levels.windows(2).all(|w| w[0] <= w[1]),
        "{path}: levels out of order {levels:?}"
    );
}

/// The figure at `path` is `h`'s: its count and each level as steady-ipc reads them off
/// the histogram.
fn is_logged(v: &Value, path: &str, h: &Histogram<u64>) {
    let p = steady_ipc::timing::percentiles(h);
    assert_eq!(n(v, &format!("{path}.count")), h.len() as f64, "{path}");
    let logged = [p.p50, p.p90, p.p99, p.p999, p.p9999, p.max];
    for (level, value) in LEVELS.iter().zip(logged) {
        assert_eq!(
            n(v, &format!("{path}.{level}")),
            value as f64,
            "{path}.{level}"
        );
    }
}

fn tagged<'h>(logged: &'h [(String, Histogram<u64>)], tag: &str) -> &'h Histogram<u64> {
    &logged
        .iter()
        .find(|(t, _)| t == tag)
        .unwrap_or_else(|| panic!("{tag} not logged"))
        .1
}

/// A wake-latency distribution that can be one: values, in nanoseconds, between what a
/// timer interrupt and a context switch take (a figure in microseconds read as
/// nanoseconds falls below) and the whole bench's wall time (no wake is later than that).
fn plausible_wake(name: &str, h: &Histogram<u64>, wall_ns: f64) {
    assert!(!h.is_empty(), "{name}: empty");
    let (p50, max) = (h.value_at_quantile(0.5) as f64, h.max() as f64);
    assert!(p50 >= 100.0, "{name}: p50 {p50} ns");
    assert!(
        max < wall_ns,
        "{name}: max {max} ns in a {wall_ns} ns bench"
    );
}

/// Counts that must add up for a loop's figures.
fn loop_figures(v: &Value, who: &str) -> f64 {
    let cycles = n(v, &format!("{who}.cycles"));
    let stale = n(v, &format!("{who}.stale_cycles"));
    let dropped = n(v, &format!("{who}.dropped_records"));
    at(v, &format!("{who}.overruns"));
    let recorded = cycles - dropped;
    figure(v, &format!("{who}.period"), recorded);
    // The daemon's cycles start from the plant's samples: it wakes for, computes and
    // times each new sample; a cycle without one (stale) has none of these. The plant
    // ticks on its own clock and steps every tick.
    let (woke, worked) = if who == "plant" {
        (recorded, recorded)
    } else {
        (recorded - stale, recorded - stale)
    };
    figure(v, &format!("{who}.wake_latency"), woke);
    figure(v, &format!("{who}.compute"), worked);
    figure(v, &format!("{who}.step"), worked);
    cycles
}

#[test]
fn bench_reports_every_figure_with_counts_that_add_up() {
    let _cores = steady_tests::exclusive("cores");
    let dir = std::env::temp_dir().join(format!("steady-bench-{}", std::process::id()));
    let started = Instant::now();
    let v = bench(&[
        "--seconds",
        "3",
        "--bare-seconds",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let wall_ns = started.elapsed().as_nanos() as f64;

    for key in [
        "machine.cpu_model",
        "machine.cores",
        "machine.kernel",
        "machine.preempt_rt",
        "machine.isolated_cpus",
        "machine.governor",
        "settings.load_description",
        "settings.daemon_sched_fifo",
        "goals.wake_latency_p99_met",
        "goals.sensor_to_actuator_met",
        "goals.stale_fraction_met",
        "goals.controller_step_p99_met",
        "goals.rt_system_allocations_met",
        "notes",
    ] {
        at(&v, key);
    }
    let notes = at(&v, "notes").to_string();
    assert!(!notes.contains("pin"), "a loop ran unpinned: {notes}");
    assert_eq!(n(&v, "settings.seconds"), 3.0);
    assert_eq!(n(&v, "settings.period_ns"), 1e6);
    assert_eq!(at(&v, "settings.load").as_str(), Some("none"));
    // Production's timing: the general profile, each cycle started by the plant's sample.
    assert_eq!(n(&v, "settings.daemon_stale_timeout_ms"), 40.0);
    assert_eq!(at(&v, "settings.daemon_sync").as_str(), Some("event"));
    assert_eq!(
        (n(&v, "settings.daemon_core"), n(&v, "settings.plant_core")),
        (1.0, 0.0)
    );

    // The bare loop runs exactly its cycles, one wake each, before and after, without and
    // with PM QoS; its first wake has no period.
    for pm in ["without_pm_qos", "with_pm_qos"] {
        for phase in ["before", "after"] {
            let b = format!("bare_loop.{pm}.{phase}");
            assert_eq!(n(&v, &format!("{b}.cycles")), 1000.0);
            figure(&v, &format!("{b}.wake_latency"), 1000.0);
            figure(&v, &format!("{b}.period"), 999.0);
            assert_eq!(
                at(&v, &format!("{b}.pm_qos_held")).as_bool(),
                Some(pm == "with_pm_qos")
            );
        }
        figure(&v, &format!("bare_loop.{pm}.all.wake_latency"), 2000.0);
        assert_eq!(
            n(&v, &format!("bare_loop.{pm}.all.overruns")),
            n(&v, &format!("bare_loop.{pm}.before.overruns"))
                + n(&v, &format!("bare_loop.{pm}.after.overruns"))
        );
    }
    // cyclictest, when installed, on the daemon's core for the same second each time.
    let cyclictest = at(&v, "cyclictest");
    if !cyclictest.is_null() {
        let count = |p: &str| n(&v, &format!("cyclictest.{p}.wake_latency.count"));
        // One second each: at most a wake a period, and some.
        for phase in ["before", "after"] {
            assert!((1.0..=1100.0).contains(&count(phase)), "{cyclictest}");
        }
        assert_eq!(count("all"), count("before") + count("after"));
    } else {
        assert!(at(&v, "notes").to_string().contains("cyclictest"));
        assert!(at(&v, "wake_latency_ratio.vs_cyclictest").is_null());
    }

    // Both loops ran, never faster than 1 kHz, and counted the same periods give or take
    // the stats requests' own spacing. How many of the 3 000 periods a stalled host lost
    // is a figure this reports (docs/performance.md), not a goal this test holds it to.
    let daemon_cycles = loop_figures(&v, "daemon");
    let plant_cycles = loop_figures(&v, "plant");
    for (who, cycles) in [("daemon", daemon_cycles), ("plant", plant_cycles)] {
        assert!(
            cycles > 0.0 && cycles < 3300.0,
            "{who}: {cycles} cycles in 3 s"
        );
    }
    assert!(
        (daemon_cycles - plant_cycles).abs() < 0.03 * plant_cycles + 30.0,
        "daemon {daemon_cycles} vs plant {plant_cycles} cycles"
    );
    // The periods are in nanoseconds and are periods: their medians near 1 ms (a unit or
    // a figure mixed up is off by 1 000, not by a stall).
    for p in [
        "daemon.period.p50_ns",
        "plant.period.p50_ns",
        "bare_loop.with_pm_qos.all.period.p50_ns",
    ] {
        assert!((5e5..2e6).contains(&n(&v, p)), "{p} = {}", n(&v, p));
    }
    // Sensor to actuator: the plant times every tick whose sample was answered before the
    // next, and the daemon sees each of those reports once, carried back in a sample.
    let plant_recorded = n(&v, "plant.cycles") - n(&v, "plant.dropped_records");
    let answered = plant_recorded - n(&v, "plant.stale_cycles");
    figure(&v, "plant.sensor_to_actuator", answered);
    assert_eq!(v["sensor_to_actuator"], v["plant"]["sensor_to_actuator"]);
    let reported = n(&v, "daemon.sensor_to_actuator.count");
    assert!(
        (reported - answered).abs() <= 0.01 * plant_recorded + 5.0,
        "daemon saw {reported} reports of {answered} answered ticks"
    );
    let stale_fraction = n(&v, "daemon.stale_cycles") / n(&v, "daemon.cycles");
    assert!((n(&v, "stale_fraction") - stale_fraction).abs() < 1e-12);
    // The RT thread never called the system allocator; its pool served each publish.
    assert_eq!(n(&v, "daemon.rt_system_allocations"), 0.0);
    assert!(n(&v, "daemon.rt_pool_allocations") >= n(&v, "daemon.compute.count"));

    // The files hold the same histograms the JSON summarises.
    let files: Vec<&str> = at(&v, "files")
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    for name in [
        "steadyd.hlog",
        "steady-plant.hlog",
        "bare-loop.hlog",
        "percentiles.csv",
        "latency_histogram.png",
        "percentile_spectrum.png",
        "daemon_vs_bare.png",
        "bench.json",
    ] {
        let path = dir.join(name);
        assert!(files.contains(&path.to_str().unwrap()), "{name} not listed");
        assert!(
            std::fs::metadata(&path).unwrap().len() > 100,
            "{name} empty"
        );
    }
    for png in [
        "latency_histogram.png",
        "percentile_spectrum.png",
        "daemon_vs_bare.png",
    ] {
        assert!(
            std::fs::read(dir.join(png))
                .unwrap()
                .starts_with(b"\x89PNG")
        );
    }
    let read_log = |file: &str| steady_ipc::timing::read_interval_log(&dir.join(file)).unwrap();
    let daemon_log = read_log("steadyd.hlog");
    for (logged, file, who) in [
        (&daemon_log, "steadyd.hlog", "daemon"),
        (&read_log("steady-plant.hlog"), "steady-plant.hlog", "plant"),
    ] {
        let tags: Vec<&str> = logged.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(tags, steady_ipc::timing::FIGURES, "{file}");
        for (tag, h) in logged {
            is_logged(&v, &format!("{who}.{tag}"), h);
        }
    }
    let bare_log = read_log("bare-loop.hlog");
    for (tag, figure) in [
        ("wake_latency", "with_pm_qos.all.wake_latency"),
        ("period", "with_pm_qos.all.period"),
        ("wake_latency_no_pm_qos", "without_pm_qos.all.wake_latency"),
        ("period_no_pm_qos", "without_pm_qos.all.period"),
    ] {
        is_logged(&v, &format!("bare_loop.{figure}"), tagged(&bare_log, tag));
    }
    // The ratios are the daemon's measured wake latency over a baseline's, level by level:
    // both distributions as logged, each of the samples the run took and plausible.
    let daemon_wake = tagged(&daemon_log, "wake_latency");
    plausible_wake("daemon", daemon_wake, wall_ns);
    let mut baselines = vec![("vs_bare_loop_with_pm_qos", "wake_latency")];
    if !cyclictest.is_null() {
        is_logged(
            &v,
            "cyclictest.all.wake_latency",
            tagged(&bare_log, "cyclictest_wake_latency"),
        );
        baselines.push(("vs_cyclictest", "cyclictest_wake_latency"));
    }
    let level = |h: &Histogram<u64>, q: f64| {
        if q < 1.0 {
            h.value_at_quantile(q) as f64
        } else {
            h.max() as f64
        }
    };
    for (ratio, tag) in baselines {
        let baseline = tagged(&bare_log, tag);
        plausible_wake(tag, baseline, wall_ns);
        for (name, q) in ["p50", "p90", "p99", "p999", "p9999", "max"]
            .into_iter()
            .zip([0.5, 0.9, 0.99, 0.999, 0.9999, 1.0])
        {
            let expected = level(daemon_wake, q) / level(baseline, q);
            let reported = n(&v, &format!("wake_latency_ratio.{ratio}.{name}"));
            assert!(
                (reported - expected).abs() <= 1e-12 * expected,
                "{ratio}.{name}: {reported}, the logs give {expected}"
            );
        }
    }
    let csv = std::fs::read_to_string(dir.join("percentiles.csv")).unwrap();
    let cyclictest_rows = usize::from(!cyclictest.is_null());
    assert_eq!(csv.lines().count(), 1 + 4 + cyclictest_rows + 10, "{csv}");
    assert!(csv.lines().any(|l| l.starts_with("daemon,step,")));
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("bench.json")).unwrap()).unwrap();
    assert_eq!(saved["daemon"], v["daemon"]);
    // The daemon's whole run, from its first cycle, recorded in the run folder.
    assert_eq!(n(&v, "recording.first_cycle"), 1.0);
    // It holds the measured window and more (the start-up before it).
    assert!(
        n(&v, "recording.cycles") > n(&v, "daemon.cycles"),
        "{}",
        v["recording"]
    );
    assert_eq!(
        n(&v, "recording.cycles") + n(&v, "recording.dropped_cycles"),
        n(&v, "recording.last_cycle")
    );
    let mcap = std::fs::read(dir.join("recording.mcap")).unwrap();
    let stats = mcap::read::Summary::read(&mcap)
        .unwrap()
        .unwrap()
        .stats
        .unwrap();
    assert_eq!(
        stats.channel_count as usize,
        steady_record::channels::TOPICS.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn background_loads_run_and_do_work() {
    let _cores = steady_tests::exclusive("cores");
    for load in ["cpu", "ipc"] {
        let v = bench(&["--seconds", "1", "--bare-seconds", "0.5", "--load", load]);
        assert_eq!(at(&v, "settings.load").as_str(), Some(load));
        assert!(
            n(&v, "settings.load_rate_per_s") > 1.0,
            "{load}: load did no work: {}",
            at(&v, "settings")
        );
        loop_figures(&v, "daemon");
        figure(&v, "bare_loop.with_pm_qos.all.wake_latency", 1000.0);
        assert!(at(&v, "files").as_array().unwrap().is_empty());
        assert!(at(&v, "recording").is_null());
    }
}
