//! `round-trip [--count N] [--every-ms MS] [--command KIND]`: how long a client waits for
//! the daemon's answer, from send to answer, against the running daemon (or with --remote
//! a bridge): the figures of docs/performance.md's command round trip.

use super::arm::Arm;
use crate::cli::Cli;
use crate::error::CtlError;
use hdrhistogram::Histogram;
use serde_json::json;
use std::time::{Duration, Instant};
use steady_ipc::{Command, RESULT_OK};

/// The requests timed: a status (answered from the latest snapshot) and a hold (taken by
/// the loop's next cycle, answered with that cycle's snapshot).
pub fn round_trip(cli: &Cli, count: u32, every_ms: f64, hold: bool) -> Result<(), CtlError> {
    let every = steady_rig::args::seconds("--every-ms", every_ms / 1e3)?;
    let arm = Arm::open(cli)?;
    // The first request opens the ports (and, remotely, the route): not timed.
    arm.request(&Command::Status)?;
    let mut rows = Vec::new();
    let kinds: &[(&str, Command)] = if hold {
        &[("status", Command::Status), ("hold", Command::Hold)]
    } else {
        &[("status", Command::Status)]
    };
    for (name, command) in kinds {
        let h = time(&arm, command, count, every)?;
        rows.push((*name, h));
    }
    if cli.json {
        let obj: serde_json::Map<_, _> = rows
            .iter()
            .map(|(name, h)| (name.to_string(), percentiles(h)))
            .collect();
        println!("{}", serde_json::Value::Object(obj));
        return Ok(());
    }
    println!(
        "{:<10}{:>8}{:>10}{:>10}{:>10}{:>10}",
        "request [us]", "count", "p50", "p90", "p99", "max"
    );
    for (name, h) in &rows {
        let us = |q: f64| format!("{:.0}", h.value_at_quantile(q) as f64 / 1e3);
        println!(
            "{:<12}{:>6}{:>10}{:>10}{:>10}{:>10}",
            name,
            h.len(),
            us(0.5),
            us(0.9),
            us(0.99),
            format!("{:.0}", h.max() as f64 / 1e3)
        );
    }
    Ok(())
}

/// `count` requests `every` apart, each from send to its answer, in ns.
fn time(
    arm: &Arm,
    command: &Command,
    count: u32,
    every: Duration,
) -> Result<Histogram<u64>, CtlError> {
    // Three significant figures up to 10 s.
    let mut h = Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3)
        .map_err(|e| CtlError::Histogram(e.to_string()))?;
    for _ in 0..count {
        let sent = Instant::now();
        let s = arm.request(command)?;
        let took = sent.elapsed();
        if s.result != RESULT_OK {
            return Err(CtlError::Refused(s.reason.text()));
        }
        let _ = h.record(took.as_nanos() as u64);
        std::thread::sleep(every.saturating_sub(took));
    }
    Ok(h)
}

fn percentiles(h: &Histogram<u64>) -> serde_json::Value {
    json!({
        "count": h.len(),
        "p50_ns": h.value_at_quantile(0.5),
        "p90_ns": h.value_at_quantile(0.9),
        "p99_ns": h.value_at_quantile(0.99),
        "max_ns": h.max(),
    })
}
