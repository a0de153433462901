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
    let out = &crate::launcher::run_folder(out)?;
    crate::launcher::check_binaries()?;
    // The daemon creates its log new (never over a file): a rerun into this folder
    // replaces the earlier run's.
    let _ = std::fs::remove_file(out.join(TIMING_LOG));
    let wall = Instant::now();
    let launch = Launch {
        hdr_dir: Some(out.to_path_buf()),
        ..Launch::for_tool(prefix, out, DAEMON_CORE, 0)?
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
    let (o, recording) = recorded_script(&c, names, out, json)?;
    steady_record::export::export_csv(&recording.file, &out.join("csv"))?;
    steady_record::plot::plot(&recording.file, out)?;
    // The still second before the 50 g status: what the motors and a hand feel as buzz.
    let hold_sd_nm = hold_torque_sd_nm(
        &out.join("csv/torque.csv"),
        o.s50.cycle.saturating_sub(HOLD_SD_CYCLES),
        o.s50.cycle,
    )?;
    let summary = summary_json(&o, hold_sd_nm, &recording, out, wall);
    let path = out.join("summary.json");
    std::fs::write(&path, format!("{summary:#}")).map_err(|e| FileError::new("write", &path, e))?;
    if json {
        println!("{summary}");
    } else {
        println!("{}", summary_line(&o, hold_sd_nm, out, wall));
    }
    if o.last.fault_bits != 0 {
        return Err(RigError::Faults(
            fault_bits::describe(o.last.fault_bits).join(", "),
        ));
    }
    Ok(())
}

/// The script with the daemon's every cycle recorded into the run folder.
fn recorded_script(
    c: &Clients,
    names: &ServiceNames,
    out: &Path,
    json: bool,
) -> Result<(Observed, steady_record::RecordSummary), RigError> {
    let recorder = steady_record::Background::start(
        names,
        out.join("recording.mcap"),
        DAEMON_CORE,
        "steadyctl demo",
        Duration::from_secs(10),
    );
    let observed = script(c, json);
    // Finished either way: a failed demo's recording is the one worth reading.
    let recording = recorder.finish();
    let o = observed.map_err(|e| match &recording {
        Ok(r) => RigError::Session {
            source: Box::new(e),
            recording: r.file.clone(),
        },
        Err(_) => e,
    })?;
    Ok((o, recording?))
}

fn us(ns: i64) -> f64 {
    ns as f64 / 1e3
}

fn summary_json(
    o: &Observed,
    hold_sd_nm: [f64; 3],
    recording: &steady_record::RecordSummary,
    out: &Path,
    wall: Instant,
) -> serde_json::Value {
    let (last, wake, compute) = (&o.last, &o.stats.wake_latency, &o.stats.compute);
    json!({
        "learned_g": {"after_25g": o.s25.payload_estimate_kg * 1e3, "after_50g": o.s50.payload_estimate_kg * 1e3},
        "attached_g": 50.0,
        "learn_time_s": {"first_25g": o.learn25_s, "second_25g": o.learn50_s},
        "hold_error_mm": {"no_payload": dist(&o.hold0.x_m, &o.hold0.set_point_m) * 1e3, "after_phri": o.hold_error_m * 1e3},
        "drift_after_release_mm": o.drift_m * 1e3,
        "hold_torque_sd_mnm": hold_sd_nm.map(|v| v * 1e3),
        "wake_latency_us": {"p50": us(last.wake_latency_ns[0]), "p99": us(last.wake_latency_ns[1]), "p999": us(last.wake_latency_ns[2]), "max": us(last.wake_latency_ns[3])},
        "compute_us": {"p50": us(last.compute_ns[0]), "p99": us(last.compute_ns[1]), "max": us(last.compute_ns[3])},
        "cycles": last.cycle, "overruns": last.overruns, "stale_samples": last.stale_samples,
        "daemon_stale_timeout_ms": steady_rt::TimingProfile::default().stale_timeout_ms(),
        "histograms": {
            "wake_latency_us": {"p50": us(wake.p50), "p90": us(wake.p90), "p99": us(wake.p99), "p999": us(wake.p999), "max": us(wake.max), "count": wake.count},
            "compute_us": {"p50": us(compute.p50), "p99": us(compute.p99), "max": us(compute.max), "count": compute.count},
            "hdr_log": out.join(TIMING_LOG),
        },
        "faults": fault_bits::describe(last.fault_bits),
        "fault_resets": o.resets,
        "recording": recording,
        "run_folder": out,
        "wall_s": wall.elapsed().as_secs_f64(),
    })
}

fn summary_line(o: &Observed, hold_sd_nm: [f64; 3], out: &Path, wall: Instant) -> String {
    let (learned_g, last) = (o.s50.payload_estimate_kg * 1e3, &o.last);
    format!(
        "summary: learned {learned_g:.1} g for 50 g attached ({:+.1} %); hold error {:.3} mm; torque on the 50 g hold sd {:.1} / {:.1} / {:.1} mN m; wake latency p50 {:.0} us p99 {:.0} us; compute p50 {:.1} us; {} cycles, {} overruns; {:.0} s; run folder {}",
        (learned_g / 50.0 - 1.0) * 100.0,
        o.hold_error_m * 1e3,
        hold_sd_nm[0] * 1e3,
        hold_sd_nm[1] * 1e3,
        hold_sd_nm[2] * 1e3,
        us(last.wake_latency_ns[0]),
        us(last.wake_latency_ns[1]),
        us(last.compute_ns[0]),
        last.cycle,
        last.overruns,
        wall.elapsed().as_secs_f64(),
        out.display()
    )
}

/// The paper's use, step by step, against the running daemon and plant.
fn script(c: &Clients, json: bool) -> Result<Observed, RigError> {
    let mut s = Script { c, json, resets: 0 };
    let hold0 = s.hold_without_payload()?;
    s.say("2/6 attaching a 25 g tool; Git learns its weight");
    let (s25, learn25_s) = s.learn(25.0, "learning 25 g", 0.0)?;
    s.say("3/6 attaching a second 25 g tool");
    // A second on the learned weight before the status the hold's torque noise ends at.
    let (s50, learn50_s) = s.learn(50.0, "learning 50 g", 1.0)?;
    let (hold_error_m, drift_m) = s.guide_and_hold()?;
    let last = s.track_the_square()?;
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
        resets: s.resets,
    })
}

/// The script's requests: each answer checked, and a fault met on the way reset.
struct Script<'a> {
    c: &'a Clients,
    json: bool,
    resets: u32,
}

impl Script<'_> {
    fn say(&self, text: &str) {
        say(self.json, text);
    }

    /// A fault on this non-RT host is a real event: it is reported, reset (at most
    /// MAX_FAULT_RESETS times in a demo) and the demo goes on; the summary counts them.
    fn reset_fault(&mut self, s: &DaemonStatus) -> Result<(), RigError> {
        let why = fault_bits::describe(s.fault_bits).join(", ");
        if self.resets >= MAX_FAULT_RESETS {
            return Err(RigError::TooManyFaults {
                times: self.resets + 1,
                faults: why,
            });
        }
        self.resets += 1;
        self.say(&format!(
            "    the daemon faulted ({why}); resetting and continuing"
        ));
        ok(self.c.request(&Command::ResetFault)?).map(drop)
    }

    /// `request`, asked again once after a reset if a fault refused it.
    fn daemon(&mut self, request: Command) -> Result<DaemonStatus, RigError> {
        let s = self.c.request(&request)?;
        if s.result != RESULT_OK && s.fault_bits != 0 {
            self.reset_fault(&s)?;
            return ok(self.c.request(&request)?);
        }
        ok(s)
    }

    fn plant(&self, kind: u32, v: [f64; 6]) -> Result<PlantStatus, RigError> {
        let r = self.c.plant(kind, v)?;
        if r.result == RESULT_OK {
            Ok(r)
        } else {
            Err(RigError::PlantRefused(r.reason.text()))
        }
    }

    fn wait_for(
        &mut self,
        what: &'static str,
        limit_s: f64,
        done: impl Fn(&DaemonStatus) -> bool,
    ) -> Result<DaemonStatus, RigError> {
        let since = Instant::now();
        loop {
            if let Ok(s) = self.c.request(&Command::Status)
                && s.result == RESULT_OK
            {
                if s.fault_bits != 0 {
                    self.reset_fault(&s)?;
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
    }

    fn hold_without_payload(&mut self) -> Result<DaemonStatus, RigError> {
        self.say("1/6 holding the set-point [10, 40, 0] mm with no payload");
        self.wait_for("daemon start", 10.0, |s| s.cycle > 0)?;
        // The hold error means something once the hold has settled, not during the start.
        self.wait_for("the hold to settle", 15.0, |s| {
            s.flags & status_flags::HOLD_SETTLED != 0
        })
    }

    /// `grams` attached in all, learned to within 2 %, then `then_s` more: the status and
    /// the time since attaching.
    fn learn(
        &mut self,
        grams: f64,
        what: &'static str,
        then_s: f64,
    ) -> Result<(DaemonStatus, f64), RigError> {
        let kg = grams / 1e3;
        self.plant(plant_request::ATTACH_PAYLOAD, [kg, 0.0, 0.0, 0.0, 0.0, 0.0])?;
        let t = Instant::now();
        let learned = self.wait_for(what, 25.0, |s| {
            (s.payload_estimate_kg * 1e3 - grams).abs() < 0.02 * grams
        })?;
        let s = if then_s > 0.0 {
            pause(then_s);
            self.daemon(Command::Status)?
        } else {
            learned
        };
        let learn_s = t.elapsed().as_secs_f64();
        self.say(&format!(
            "    learned {:.1} g in {learn_s:.1} s",
            s.payload_estimate_kg * 1e3
        ));
        Ok((s, learn_s))
    }

    /// A hand moves the tool with pHRI on and lets go: the hold error there and the drift
    /// from where it was released.
    fn guide_and_hold(&mut self) -> Result<(f64, f64), RigError> {
        self.say("4/6 pHRI on: a hand moves the tool to [20, 30, 10] mm");
        self.daemon(Command::PhriOn)?;
        self.plant(plant_request::GUIDE, [0.02, 0.03, 0.01, 2.0, 40.0, 0.0])?;
        pause(2.5);
        self.say("5/6 pHRI off: holding the new pose");
        let released = self.daemon(Command::PhriOff)?;
        pause(2.0);
        let held = self.daemon(Command::Status)?;
        let hold_error_m = dist(&held.x_m, &held.set_point_m);
        let drift_m = dist(&held.x_m, &released.x_m);
        self.say(&format!(
            "    hold error {:.3} mm, {:.3} mm from where it was released",
            hold_error_m * 1e3,
            drift_m * 1e3
        ));
        Ok((hold_error_m, drift_m))
    }

    /// To the square's corner, one period of tracking, then a hold: its status.
    fn track_the_square(&mut self) -> Result<DaemonStatus, RigError> {
        self.say("6/6 tracking the concave square (R = 20 mm, one period of 6.3 s)");
        self.daemon(Command::SetPoint {
            target_m: Vector3::new(0.02, 0.02, 0.0),
            over_s: Some(1.5),
        })?;
        pause(2.0);
        self.daemon(Command::Track {
            radius_m: 0.02,
            period_s: std::f64::consts::TAU,
        })?;
        pause(std::f64::consts::TAU);
        self.daemon(Command::Hold)
    }
}

fn pause(s: f64) {
    std::thread::sleep(Duration::from_secs_f64(s));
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
