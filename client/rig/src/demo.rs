//! `steadyctl demo`: the paper's use in one scripted session against the simulated plant:
//! hold, learn one 25 g tool, then a second, move the tool by hand with pHRI, hold there,
//! and track the concave square. Prints progress and a summary, writes a run folder.

use crate::RigError;
use crate::launcher::Launch;
use nalgebra::Vector3;
use serde_json::json;
use std::path::Path;
use std::time::{Duration, Instant};
use steady_cli::FileError;
use steady_ipc::client::Clients;
use steady_ipc::*;

const MAX_FAULT_RESETS: u32 = 3;
/// The daemon's HdrHistogram log in the run folder.
const TIMING_LOG: &str = "timing.hlog";
/// The daemon's core; the plant runs on core 0.
const DAEMON_CORE: usize = 1;
/// The still hold whose torque noise the summary reports: the second before the 50 g
/// status is read.
const HOLD_SD_CYCLES: u64 = 1000;

fn say(json: bool, text: &str) {
    if !json {
        println!("{text}");
    }
}

fn ok(s: DaemonStatus) -> Result<DaemonStatus, RigError> {
    if s.result == RESULT_OK {
        Ok(s)
    } else {
        Err(RigError::Refused(s.reason.text()))
    }
}

pub fn run(prefix: &str, out: &Path, json: bool) -> Result<(), RigError> {
    // A prefix of its own, so a demo never talks to a daemon someone else is running.
    let prefix = format!("{prefix}-demo-{}", std::process::id());
    let names = ServiceNames::new(&prefix)?;
    std::fs::create_dir_all(out).map_err(|e| FileError::new("create", out, e))?;
    let out = &out
        .canonicalize()
        .map_err(|e| FileError::new("resolve", out, e))?;
    crate::launcher::check_binaries()?;
    // The daemon creates its log new (never over a file): a rerun into this folder
    // replaces the earlier run's.
    let _ = std::fs::remove_file(out.join(TIMING_LOG));
    let config = crate::launcher::write_tool_config(out)?;
    let wall = Instant::now();
    let launch = Launch {
        prefix: prefix.clone(),
        clock: "free".into(),
        daemon_core: Some(DAEMON_CORE),
        plant_core: Some(0),
        config: Some(config),
        priority: None,
        quiet: true,
        log_dir: None,
        plant_args: Vec::new(),
        own_process_groups: false,
        hdr_dir: Some(out.to_path_buf()),
    };
    let children = launch.start()?;
    let result = session(&names, out, json, wall);
    children.stop();
    result
}

/// What the script observed, for the summary.
struct Observed {
    hold0: DaemonStatus,
    s25: DaemonStatus,
    learn25_s: f64,
    s50: DaemonStatus,
    learn50_s: f64,
    hold_error_m: f64,
    drift_m: f64,
    last: DaemonStatus,
    stats: LoopStats,
    resets: u32,
}

fn session(names: &ServiceNames, out: &Path, json: bool, wall: Instant) -> Result<(), RigError> {
    let c = Clients::new(names, Duration::from_secs(2))?;
    let recorder = steady_record::Background::start(
        names,
        out.join("recording.mcap"),
        DAEMON_CORE,
        "steadyctl demo",
        Duration::from_secs(10),
    );
    let observed = script(&c, json);
    // Finished either way: a failed demo's recording is the one worth reading.
    let recording = recorder.finish();
    let o = observed.map_err(|e| match &recording {
        Ok(r) => RigError::Session {
            source: Box::new(e),
            recording: r.file.clone(),
        },
        Err(_) => e,
    })?;
    let recording = recording?;
    let hlog = out.join(TIMING_LOG);
    steady_record::export::export_csv(&recording.file, &out.join("csv"))?;
    steady_record::plot::plot(&recording.file, out)?;
    // The still second before the 50 g status: what the motors and a hand feel as buzz.
    let hold_sd_nm = hold_torque_sd_nm(
        &out.join("csv/torque.csv"),
        o.s50.cycle.saturating_sub(HOLD_SD_CYCLES),
        o.s50.cycle,
    )?;
    let (last, stats) = (&o.last, &o.stats);
    let summary = json!({
        "learned_g": {"after_25g": o.s25.payload_estimate_kg * 1e3, "after_50g": o.s50.payload_estimate_kg * 1e3},
        "attached_g": 50.0,
        "learn_time_s": {"first_25g": o.learn25_s, "second_25g": o.learn50_s},
        "hold_error_mm": {"no_payload": dist(&o.hold0.x_m, &o.hold0.set_point_m) * 1e3, "after_phri": o.hold_error_m * 1e3},
        "drift_after_release_mm": o.drift_m * 1e3,
        "hold_torque_sd_mnm": hold_sd_nm.map(|v| v * 1e3),
        "wake_latency_us": {"p50": last.wake_latency_ns[0] as f64 / 1e3, "p99": last.wake_latency_ns[1] as f64 / 1e3, "p999": last.wake_latency_ns[2] as f64 / 1e3, "max": last.wake_latency_ns[3] as f64 / 1e3},
        "compute_us": {"p50": last.compute_ns[0] as f64 / 1e3, "p99": last.compute_ns[1] as f64 / 1e3, "max": last.compute_ns[3] as f64 / 1e3},
        "cycles": last.cycle, "overruns": last.overruns, "stale_samples": last.stale_samples,
        "daemon_stale_timeout_ms": steady_rt::TimingProfile::default().stale_timeout_ms(),
        "histograms": {
            "wake_latency_us": {"p50": stats.wake_latency.p50 as f64 / 1e3, "p90": stats.wake_latency.p90 as f64 / 1e3, "p99": stats.wake_latency.p99 as f64 / 1e3, "p999": stats.wake_latency.p999 as f64 / 1e3, "max": stats.wake_latency.max as f64 / 1e3, "count": stats.wake_latency.count},
            "compute_us": {"p50": stats.compute.p50 as f64 / 1e3, "p99": stats.compute.p99 as f64 / 1e3, "max": stats.compute.max as f64 / 1e3, "count": stats.compute.count},
            "hdr_log": hlog,
        },
        "faults": fault_bits::describe(last.fault_bits),
        "fault_resets": o.resets,
        "recording": recording,
        "run_folder": out,
        "wall_s": wall.elapsed().as_secs_f64(),
    });
    let path = out.join("summary.json");
    std::fs::write(&path, format!("{summary:#}")).map_err(|e| FileError::new("write", &path, e))?;
    if json {
        println!("{summary}");
    } else {
        println!(
            "summary: learned {:.1} g for 50 g attached ({:+.1} %); hold error {:.3} mm; torque on the 50 g hold sd {:.1} / {:.1} / {:.1} mN m; wake latency p50 {:.0} us p99 {:.0} us; compute p50 {:.1} us; {} cycles, {} overruns; {:.0} s; run folder {}",
            o.s50.payload_estimate_kg * 1e3,
            (o.s50.payload_estimate_kg * 1e3 / 50.0 - 1.0) * 100.0,
            o.hold_error_m * 1e3,
            hold_sd_nm[0] * 1e3,
            hold_sd_nm[1] * 1e3,
            hold_sd_nm[2] * 1e3,
            last.wake_latency_ns[0] as f64 / 1e3,
            last.wake_latency_ns[1] as f64 / 1e3,
            last.compute_ns[0] as f64 / 1e3,
            last.cycle,
            last.overruns,
            wall.elapsed().as_secs_f64(),
            out.display()
        );
    }
    if last.fault_bits != 0 {
        return Err(RigError::Faults(
            fault_bits::describe(last.fault_bits).join(", "),
        ));
    }
    Ok(())
}

/// The paper's use, step by step, against the running daemon and plant.
fn script(c: &Clients, json: bool) -> Result<Observed, RigError> {
    // A fault on this non-RT host is a real event: it is reported, reset (at most
    // MAX_FAULT_RESETS times in a demo) and the demo goes on; the summary counts them.
    let resets = std::cell::Cell::new(0u32);
    let reset_fault = |s: &DaemonStatus| -> Result<(), RigError> {
        let why = fault_bits::describe(s.fault_bits).join(", ");
        if resets.get() >= MAX_FAULT_RESETS {
            return Err(RigError::TooManyFaults {
                times: resets.get() + 1,
                faults: why,
            });
        }
        resets.set(resets.get() + 1);
        say(
            json,
            &format!("    the daemon faulted ({why}); resetting and continuing"),
        );
        ok(c.request(&Command::ResetFault)?).map(drop)
    };
    let d = |request: Command| -> Result<DaemonStatus, RigError> {
        let s = c.request(&request)?;
        if s.result != RESULT_OK && s.fault_bits != 0 {
            reset_fault(&s)?;
            return ok(c.request(&request)?);
        }
        ok(s)
    };
    let p = |kind, v: [f64; 6]| -> Result<PlantStatus, RigError> {
        let r = c.plant(kind, v)?;
        if r.result == RESULT_OK {
            Ok(r)
        } else {
            Err(RigError::PlantRefused(r.reason.text()))
        }
    };
    let wait_for = |what: &'static str,
                    limit_s: f64,
                    done: &dyn Fn(&DaemonStatus) -> bool|
     -> Result<DaemonStatus, RigError> {
        let since = Instant::now();
        loop {
            if let Ok(s) = c.request(&Command::Status)
                && s.result == RESULT_OK
            {
                if s.fault_bits != 0 {
                    reset_fault(&s)?;
                    continue;
                }
                if done(&s) {
                    return Ok(s);
                }
            }
            if since.elapsed().as_secs_f64() > limit_s {
                return Err(RigError::NotReached { what, limit_s });
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    };
    let pause = |s: f64| std::thread::sleep(Duration::from_secs_f64(s));
    let estimate_within = |grams: f64| {
        move |s: &DaemonStatus| (s.payload_estimate_kg * 1e3 - grams).abs() < 0.02 * grams
    };

    say(
        json,
        "1/6 holding the set-point [10, 40, 0] mm with no payload",
    );
    wait_for("daemon start", 10.0, &|s| s.cycle > 0)?;
    // The hold error means something once the hold has settled, not during the start.
    let hold0 = wait_for("the hold to settle", 15.0, &|s| {
        s.flags & status_flags::HOLD_SETTLED != 0
    })?;

    say(json, "2/6 attaching a 25 g tool; Git learns its weight");
    p(
        plant_request::ATTACH_PAYLOAD,
        [0.025, 0.0, 0.0, 0.0, 0.0, 0.0],
    )?;
    let t = Instant::now();
    let s25 = wait_for("learning 25 g", 25.0, &estimate_within(25.0))?;
    let learn25_s = t.elapsed().as_secs_f64();
    say(
        json,
        &format!(
            "    learned {:.1} g in {learn25_s:.1} s",
            s25.payload_estimate_kg * 1e3
        ),
    );

    say(json, "3/6 attaching a second 25 g tool");
    p(
        plant_request::ATTACH_PAYLOAD,
        [0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
    )?;
    let t = Instant::now();
    wait_for("learning 50 g", 25.0, &estimate_within(50.0))?;
    pause(1.0);
    let s50 = d(Command::Status)?;
    let learn50_s = t.elapsed().as_secs_f64();
    say(
        json,
        &format!(
            "    learned {:.1} g in {learn50_s:.1} s",
            s50.payload_estimate_kg * 1e3
        ),
    );

    say(
        json,
        "4/6 pHRI on: a hand moves the tool to [20, 30, 10] mm",
    );
    d(Command::PhriOn)?;
    p(plant_request::GUIDE, [0.02, 0.03, 0.01, 2.0, 40.0, 0.0])?;
    pause(2.5);

    say(json, "5/6 pHRI off: holding the new pose");
    let released = d(Command::PhriOff)?;
    pause(2.0);
    let held = d(Command::Status)?;
    let hold_error_m = dist(&held.x_m, &held.set_point_m);
    let drift_m = dist(&held.x_m, &released.x_m);
    say(
        json,
        &format!(
            "    hold error {:.3} mm, {:.3} mm from where it was released",
            hold_error_m * 1e3,
            drift_m * 1e3
        ),
    );

    say(
        json,
        "6/6 tracking the concave square (R = 20 mm, one period of 6.3 s)",
    );
    d(Command::SetPoint {
        target_m: Vector3::new(0.02, 0.02, 0.0),
        over_s: Some(1.5),
    })?;
    pause(2.0);
    d(Command::Track {
        radius_m: 0.02,
        period_s: std::f64::consts::TAU,
    })?;
    pause(std::f64::consts::TAU);
    let last = d(Command::Hold)?;
    // The daemon writes it in its hdr_dir, the run folder.
    let stats = c.stats(false, Some(TIMING_LOG))?;
    if stats.result != RESULT_OK {
        return Err(RigError::StatsRefused {
            who: "steadyd",
            reason: stats.reason.text(),
        });
    }

    Ok(Observed {
        hold0,
        s25,
        learn25_s,
        s50,
        learn50_s,
        hold_error_m,
        drift_m,
        last,
        stats,
        resets: resets.get(),
    })
}

/// Per joint, the standard deviation of the torque sent over cycles (from, to] of the
/// recording's export (columns cycle, tau_nm[0..3]).
fn hold_torque_sd_nm(csv: &Path, from: u64, to: u64) -> Result<[f64; 3], RigError> {
    let text = std::fs::read_to_string(csv).map_err(|e| FileError::new("read", csv, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name);
    let (Some(cycle), Some(tau)) = (column("cycle"), column("tau_nm[0]")) else {
        return Err(RigError::Recording(format!(
            "{} has no cycle and tau_nm columns",
            csv.display()
        )));
    };
    let mut rows = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let parse = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
        if let (Some(c), Some(a), Some(b), Some(d)) =
            (parse(cycle), parse(tau), parse(tau + 1), parse(tau + 2))
            && c > from as f64
            && c <= to as f64
        {
            rows.push([a, b, d]);
        }
    }
    if rows.len() < 100 {
        return Err(RigError::Recording(format!(
            "{} holds {} torque rows between cycles {from} and {to}, not a hold",
            csv.display(),
            rows.len()
        )));
    }
    let n = rows.len() as f64;
    Ok(std::array::from_fn(|j| {
        let mean = rows.iter().map(|r| r[j]).sum::<f64>() / n;
        (rows.iter().map(|r| (r[j] - mean).powi(2)).sum::<f64>() / n).sqrt()
    }))
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}
