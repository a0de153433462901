//! `stats [--plant] [--reset] [--hdr NAME]`: the daemon's (or the plant's) timing
//! histograms as a table or JSON, optionally written as an HdrHistogram log: a new file
//! NAME in that process's `hdr_dir`.

use super::connect;
use crate::cli::Cli;
use crate::error::CtlError;
use serde_json::json;
use std::path::Path;
use steady_ipc::{LoopStats, RESULT_OK};
use steady_rig::bench::report::percentiles_json;

pub fn stats(cli: &Cli, plant: bool, reset: bool, hdr: Option<&Path>) -> Result<(), CtlError> {
    let c = connect(cli)?;
    // The serving process writes the file, in its own folder: a name, never a path.
    let name = match hdr {
        Some(p) if p.components().count() != 1 || p.is_absolute() => {
            return Err(CtlError::HdrNotAName(p.display().to_string()));
        }
        Some(p) => Some(p.display().to_string()),
        None => None,
    };
    if name
        .as_ref()
        .is_some_and(|p| p.len() > steady_ipc::files::MAX_NAME_LEN)
    {
        return Err(CtlError::HdrTooLong);
    }
    let path = name;
    let st = c.stats(plant, reset, path.as_deref())?;
    if st.result != RESULT_OK {
        return Err(CtlError::Refused(st.reason.text()));
    }
    // The reply names the file the process wrote.
    let written = path.as_ref().map(|_| st.reason.text());
    print_stats(cli, &st, written.as_deref());
    Ok(())
}

fn print_stats(cli: &Cli, s: &LoopStats, hdr: Option<&str>) {
    let figures = [
        ("wake_latency", &s.wake_latency),
        ("compute", &s.compute),
        ("step", &s.step),
        ("sensor_to_actuator", &s.sensor_to_actuator),
        ("period", &s.period),
    ];
    if cli.json {
        let mut obj = serde_json::Map::new();
        for (name, p) in figures {
            obj.insert(name.into(), percentiles_json(p));
        }
        obj.insert("cycles".into(), json!(s.cycles));
        obj.insert("overruns".into(), json!(s.overruns));
        obj.insert("stale_cycles".into(), json!(s.stale_cycles));
        obj.insert("dropped_records".into(), json!(s.dropped_records));
        obj.insert(
            "rt_system_allocations".into(),
            json!(s.rt_system_allocations),
        );
        obj.insert("rt_pool_allocations".into(), json!(s.rt_pool_allocations));
        obj.insert("hdr_file".into(), json!(hdr));
        println!("{}", serde_json::Value::Object(obj));
        return;
    }
    println!(
        "{:<20}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
        "figure [us]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max"
    );
    for (name, p) in figures {
        let us = |v: i64| format!("{:.1}", v as f64 / 1e3);
        println!(
            "{:<20}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
            name,
            p.count,
            us(p.p50),
            us(p.p90),
            us(p.p99),
            us(p.p999),
            us(p.p9999),
            us(p.max)
        );
    }
    println!(
        "cycles {}, overruns {}, stale cycles {}, dropped records {}",
        s.cycles, s.overruns, s.stale_cycles, s.dropped_records
    );
    if s.rt_pool_allocations > 0 || s.rt_system_allocations > 0 {
        println!(
            "RT thread since warm-up: {} blocks from its pool, {} calls into the system allocator",
            s.rt_pool_allocations, s.rt_system_allocations
        );
    }
    if let Some(h) = hdr {
        println!("histograms written to {h}");
    }
}
