//! `steadyctl soak`: steadyd and the simulated plant free-running for a given time under
//! random client commands, payload events and pushes, with the plant killed and restarted
//! now and then (the injected faults). It checks that no other fault occurs, that neither
//! process's RSS grows, that project code allocates nothing per cycle on the RT thread and
//! that no NaN appears in the telemetry; it writes soak.json and exits 1 if a check fails.

use crate::RigError;
use crate::launcher::{ArmState, Launch, resume_args, stop_child};
use nalgebra::Vector3;
use serde_json::json;
use std::path::PathBuf;
use std::process::Child;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use steady_cli::FileError;
use steady_ipc::IpcError;
use steady_ipc::client::Clients;
use steady_ipc::verdict::FaultVerdict;
use steady_ipc::*;

pub struct Options {
    pub prefix: String,
    pub seconds: f64,
    pub out: PathBuf,
    pub seed: u64,
    /// Kill and restart the plant this often (0: never).
    pub kill_plant_every_s: f64,
    pub json: bool,
}

/// xorshift64*: reproducible from --seed, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Default)]
struct Tally {
    actions: u64,
    refused: u64,
    injected_faults: u64,
    unexpected_faults: Vec<String>,
    /// Timing faults while a loop measurably woke past the host-stall bound: the host's,
    /// reported and recovered from like any fault, but not steady's failure.
    host_stalls: Vec<String>,
}

impl Tally {
    /// A fault nobody injected, judged by both loops' timing since the last one.
    fn fault(&mut self, c: &Clients, s: &DaemonStatus, when: String) {
        let verdict = c.fault_verdict(s);
        // The next fault is judged by its own window.
        let _ = c.stats(true, None);
        match verdict {
            FaultVerdict::Host(note) => self.host_stalls.push(format!("{when}: {note}")),
            _ => self
                .unexpected_faults
                .push(format!("{when}: {}", s.fault_reason.text())),
        }
    }
}

pub fn run(o: &Options) -> Result<bool, RigError> {
    if !(o.seconds.is_finite() && o.seconds > 0.0) {
        return Err(RigError::SoakSeconds(o.seconds));
    }
    if !(o.kill_plant_every_s.is_finite() && o.kill_plant_every_s >= 0.0) {
        return Err(RigError::KillPlantEvery(o.kill_plant_every_s));
    }
    std::fs::create_dir_all(&o.out).map_err(|e| FileError::new("create", &o.out, e))?;
    let out = o
        .out
        .canonicalize()
        .map_err(|e| FileError::new("resolve", &o.out, e))?;
    let prefix = format!("{}-soak-{}", o.prefix, std::process::id());
    let names = ServiceNames::new(&prefix)?;
    crate::launcher::check_binaries()?;
    for name in ["steadyd.log", "steady-plant.log"] {
        let _ = std::fs::remove_file(out.join(name));
    }
    let config = crate::launcher::write_tool_config(&out)?;
    let launch = Launch {
        prefix: prefix.clone(),
        clock: "free".into(),
        daemon_core: Some(1),
        plant_core: Some(0),
        config: Some(config),
        // Both loops real-time (as deployed), so other work on the machine cannot fake a fault.
        priority: Some(80),
        quiet: true,
        log_dir: Some(out.clone()),
        plant_args: Vec::new(),
        own_process_groups: false,
        hdr_dir: None,
    };
    // Ctrl-C or SIGTERM ends the run early, children stopped, with no verdict.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(RigError::Signals)?;
    }
    let mut plant = launch.start_plant()?;
    let mut daemon = match launch.start_daemon() {
        Ok(d) => d,
        Err(e) => {
            stop_child(&mut plant);
            return Err(e.into());
        }
    };
    let watching = Arc::new(AtomicBool::new(true));
    let telemetry = Arc::new(TelemetryCounts::default());
    let watcher = {
        let (names, watching, counts) =
            (names.clone(), Arc::clone(&watching), Arc::clone(&telemetry));
        std::thread::spawn(move || watch(&names, &watching, &counts))
    };
    let started = Instant::now();
    let result = soak(o, &launch, &names, &mut plant, &mut daemon, &stop);
    watching.store(false, Ordering::Relaxed);
    let watched = watcher
        .join()
        .map_err(|_| RigError::Panicked("the telemetry watcher"))?;
    stop_child(&mut daemon);
    stop_child(&mut plant);
    if stop.load(Ordering::Relaxed) {
        return Err(RigError::Signalled(started.elapsed().as_secs_f64()));
    }
    let (tally, rss) = result?;
    watched?;

    let log = std::fs::read_to_string(out.join("steadyd.log")).unwrap_or_default();
    let project_allocations = log
        .lines()
        .find_map(|l| l.split("warm-up: ").nth(1))
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse::<u64>().ok());
    let system_allocator_calls = log
        .lines()
        .find_map(|l| l.split("from the RT pool, ").nth(1))
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse::<u64>().ok());
    // Growth while nothing is restarted: the largest over the windows between plant
    // restarts, each starting once a process has warmed up (a tenth of the run, or half
    // the restart interval, at most 30 s). A new plant process means new connections in
    // the daemon, which is reported apart (growth_in_all).
    let settle = (o.seconds / 10.0).min(30.0);
    let settle_after_restart = (o.kill_plant_every_s / 2.0).min(30.0);
    let rss_growth_kib = |series: &[(f64, u64)]| -> Option<i64> {
        let mut edges = vec![settle];
        edges.extend(rss.restarts_s.iter().map(|r| r + settle_after_restart));
        let mut ends: Vec<f64> = rss.restarts_s.clone();
        ends.push(f64::INFINITY);
        let mut growth = 0;
        let mut windows = 0;
        for (a, b) in edges.iter().zip(&ends) {
            let inside: Vec<u64> = series
                .iter()
                .filter(|(t, _)| t >= a && t < b)
                .map(|s| s.1)
                .collect();
            if let (Some(first), Some(last)) = (inside.first(), inside.last()) {
                growth = growth.max(*last as i64 - *first as i64);
                windows += 1;
            }
        }
        (windows > 0).then_some(growth)
    };
    let daemon_growth = rss_growth_kib(&rss.daemon);
    let plant_growth = rss_growth_kib(&rss.plant);
    let daemon_total = match (rss.daemon.first(), rss.daemon.last()) {
        (Some(a), Some(b)) => b.1 as i64 - a.1 as i64,
        _ => 0,
    };
    const RSS_SLACK_KIB: i64 = 1024;
    let checks = [
        ("no_unexpected_fault", tally.unexpected_faults.is_empty()),
        (
            "no_nan_in_telemetry",
            telemetry.nan.load(Ordering::Relaxed) == 0,
        ),
        (
            "telemetry_received",
            telemetry.messages.load(Ordering::Relaxed) > 0,
        ),
        (
            "daemon_rss_flat",
            daemon_growth.is_some_and(|g| g <= RSS_SLACK_KIB),
        ),
        (
            "plant_rss_flat",
            plant_growth.is_some_and(|g| g <= RSS_SLACK_KIB),
        ),
        (
            "no_project_allocations_on_rt_thread",
            project_allocations == Some(0),
        ),
        (
            "no_system_allocator_calls_on_rt_thread",
            system_allocator_calls == Some(0),
        ),
    ];
    let passed = checks.iter().all(|(_, ok)| *ok);
    let summary = json!({
        "seconds": o.seconds,
        "seed": o.seed,
        "kill_plant_every_s": o.kill_plant_every_s,
        "actions": tally.actions,
        "refused_actions": tally.refused,
        "injected_faults": tally.injected_faults,
        "unexpected_faults": tally.unexpected_faults,
        "host_stalls": tally.host_stalls,
        "telemetry_messages": telemetry.messages.load(Ordering::Relaxed),
        "telemetry_nan": telemetry.nan.load(Ordering::Relaxed),
        "daemon_rss_anon_kib": {"first": rss.daemon.first().map(|r| r.1), "last": rss.daemon.last().map(|r| r.1), "growth_between_restarts": daemon_growth, "growth_in_all": daemon_total},
        "plant_rss_anon_kib": {"first": rss.plant.first().map(|r| r.1), "last": rss.plant.last().map(|r| r.1), "growth_between_restarts": plant_growth},
        "plant_restarts_at_s": rss.restarts_s,
        "rt_project_allocations_after_warm_up": project_allocations,
        "rt_system_allocator_calls_after_warm_up": system_allocator_calls,
        "rss_anon_series_kib": {"t_s": rss.daemon.iter().map(|r| r.0).collect::<Vec<_>>(), "daemon": rss.daemon.iter().map(|r| r.1).collect::<Vec<_>>(), "plant": rss.plant.iter().map(|r| r.1).collect::<Vec<_>>()},
        "checks": checks.iter().map(|(n, ok)| (n.to_string(), json!(ok))).collect::<serde_json::Map<_, _>>(),
        "passed": passed,
        "folder": out,
    });
    let path = out.join("soak.json");
    std::fs::write(&path, summary.to_string()).map_err(|e| FileError::new("write", &path, e))?;
    if o.json {
        println!("{summary}");
    } else {
        println!("{summary:#}");
    }
    Ok(passed)
}

#[derive(Default)]
struct TelemetryCounts {
    messages: AtomicU64,
    nan: AtomicU64,
}

fn watch(
    names: &ServiceNames,
    watching: &AtomicBool,
    counts: &TelemetryCounts,
) -> Result<(), IpcError> {
    let node = services::node("steadyctl-soak-watch")?;
    let sub = services::open_within(Duration::from_secs(10), || {
        services::subscriber(&services::telemetry(&node, names)?, 4096)
    })?;
    while watching.load(Ordering::Relaxed) {
        while let Some(t) = sub.receive().map_err(IpcError::receiving("telemetry"))? {
            let t = t.payload();
            let fields = [t.q_rad, t.x_m, t.x_d_m, t.tau_nm, t.learned_force_n];
            let finite =
                fields.iter().flatten().all(|v| v.is_finite()) && t.payload_estimate_kg.is_finite();
            counts.messages.fetch_add(1, Ordering::Relaxed);
            if !finite {
                counts.nan.fetch_add(1, Ordering::Relaxed);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

#[derive(Default)]
struct Rss {
    /// (seconds since start, RssAnon in KiB)
    daemon: Vec<(f64, u64)>,
    plant: Vec<(f64, u64)>,
    restarts_s: Vec<f64>,
}

/// RssAnon: the process's own memory (heap, stacks). Shared memory is left out: each
/// new plant maps new iceoryx2 segments into the daemon, which is not a leak.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("RssAnon:"))?
        .trim()
        .trim_end_matches(" kB")
        .trim()
        .parse()
        .ok()
}

fn soak(
    o: &Options,
    launch: &Launch,
    names: &ServiceNames,
    plant: &mut Child,
    daemon: &mut Child,
    stop: &AtomicBool,
) -> Result<(Tally, Rss), RigError> {
    let c = Clients::new(names, Duration::from_secs(2))?;
    let mut rng = Rng(o.seed.max(1));
    let mut tally = Tally::default();
    let mut rss = Rss::default();
    let start = Instant::now();
    let status = |c: &Clients| c.request(&Command::Status);
    // Up and holding before anything random happens.
    while status(&c)
        .map(|s| s.mode != Mode::Holding as u32)
        .unwrap_or(true)
    {
        if start.elapsed() > Duration::from_secs(20) {
            return Err(RigError::NotHolding(20));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut next_kill = o.kill_plant_every_s;
    let mut next_rss = 0.0;
    let mut plant_restarts = 0u32;
    while start.elapsed().as_secs_f64() < o.seconds && !stop.load(Ordering::Relaxed) {
        let t = start.elapsed().as_secs_f64();
        if t >= next_rss {
            if let (Some(d), Some(p)) = (rss_kib(daemon.id()), rss_kib(plant.id())) {
                rss.daemon.push((t, d));
                rss.plant.push((t, p));
            }
            next_rss += (o.seconds / 100.0).clamp(1.0, 10.0);
        }
        if let Ok(Some(status)) = daemon.try_wait() {
            return Err(RigError::ExitedDuring {
                name: "steadyd",
                run: "soak",
                status,
            });
        }
        let s = status(&c)?;
        if s.mode == Mode::Fault as u32 {
            tally.fault(&c, &s, format!("at {t:.1} s"));
            // With zero torque the simulated arm falls and swings: put it back at rest
            // where it started (what a person does with a real one), then reset. A run
            // that cannot recover stops here rather than reset in a loop.
            let payload = c.plant(plant_request::STATUS, [0.0; 6])?.payload_kg;
            stop_child(plant);
            let args = vec!["--payload".into(), payload.to_string()];
            replace_plant(&c, launch, plant, args, &mut plant_restarts)?;
            rss.restarts_s.push(start.elapsed().as_secs_f64());
            continue;
        }
        if o.kill_plant_every_s > 0.0 && t >= next_kill {
            next_kill += o.kill_plant_every_s;
            // The injected fault: SIGKILL, the daemon must fault, a new plant, a reset. The
            // new simulation starts where the old arm was, as a restarted driver would
            // find the real one.
            let before = ArmState::from(&c.plant(plant_request::STATUS, [0.0; 6])?);
            // SAFETY: kill(2) on our own child.
            unsafe { libc::kill(plant.id() as i32, libc::SIGKILL) };
            let _ = plant.wait();
            wait_for(
                &c,
                Duration::from_secs(2),
                "killing the plant did not fault the daemon within 2 s",
                |s| s.mode == Mode::Fault as u32,
            )?;
            let args = resume_args(&before);
            replace_plant(&c, launch, plant, args, &mut plant_restarts)?;
            rss.restarts_s.push(start.elapsed().as_secs_f64());
            tally.injected_faults += 1;
            continue;
        }
        if random_action(&c, &mut rng, &mut tally)? {
            tally.actions += 1;
        }
        std::thread::sleep(Duration::from_secs_f64(rng.uniform(0.3, 1.5)));
    }
    if let (Some(d), Some(p)) = (rss_kib(daemon.id()), rss_kib(plant.id())) {
        let t = start.elapsed().as_secs_f64();
        rss.daemon.push((t, d));
        rss.plant.push((t, p));
    }
    // A fault in the last moments counts as much as any other.
    let s = status(&c)?;
    if s.mode == Mode::Fault as u32 {
        tally.fault(&c, &s, "at the end".into());
    }
    Ok((tally, rss))
}

/// A new plant (the old one is gone), then as soon as the daemon sees it (with zero
/// torque the arm falls), a reset and Holding again.
fn replace_plant(
    c: &Clients,
    launch: &Launch,
    plant: &mut Child,
    plant_args: Vec<String>,
    plant_restarts: &mut u32,
) -> Result<(), RigError> {
    *plant = launch.spawn_plant_with(plant_args)?;
    *plant_restarts += 1;
    let n = *plant_restarts;
    wait_for(
        c,
        Duration::from_secs(5),
        "the daemon did not see the new plant within 5 s",
        |s| s.plant_restarts >= n,
    )?;
    let r = c.request(&Command::ResetFault)?;
    if r.result != RESULT_OK {
        return Err(RigError::ResetRefused(r.reason.text()));
    }
    wait_for(
        c,
        Duration::from_secs(10),
        "not holding 10 s after the reset",
        |s| s.mode == Mode::Holding as u32,
    )
}

/// Until `done` or `timeout`; then `what`, with the last status seen.
fn wait_for(
    c: &Clients,
    timeout: Duration,
    what: &'static str,
    done: impl Fn(&DaemonStatus) -> bool,
) -> Result<(), RigError> {
    let since = Instant::now();
    let mut last = String::from("no answer");
    while since.elapsed() < timeout {
        if let Ok(s) = c.request(&Command::Status) {
            if done(&s) {
                return Ok(());
            }
            last = format!("mode {}, fault: {}", s.mode, s.fault_reason.text());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Err(RigError::Waited { what, last })
}

/// One random client action; a refusal is counted, not an error (the daemon validates).
fn random_action(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<bool, IpcError> {
    let answered = |r: u32, tally: &mut Tally| {
        if r != RESULT_OK {
            tally.refused += 1;
        }
    };
    let pick = rng.uniform(0.0, 1.0);
    if pick < 0.2 {
        let r = if rng.uniform(0.0, 1.0) < 0.7 {
            c.plant(
                plant_request::ATTACH_PAYLOAD,
                [rng.uniform(0.0, 0.15), 0.0, 0.0, 0.0, 0.0, 0.0],
            )
        } else {
            c.plant(plant_request::DETACH_PAYLOAD, [0.0; 6])
        }?;
        answered(r.result, tally);
        // A changed tool is learned before it is used (the paper's order): with pHRI on
        // too soon, a learned force larger than the new payload floats the tool away.
        answered(c.request(&Command::Hold)?.result, tally);
        std::thread::sleep(Duration::from_secs(5));
    } else if pick < 0.4 {
        let f = [
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-2.0, 2.0),
        ];
        let r = c.plant(
            plant_request::PUSH,
            [f[0], f[1], f[2], rng.uniform(0.2, 0.8), 0.0, 0.0],
        )?;
        answered(r.result, tally);
    } else if pick < 0.6 {
        let x = [
            0.01 + rng.uniform(-0.02, 0.02),
            0.04 + rng.uniform(-0.02, 0.02),
            rng.uniform(-0.02, 0.02),
        ];
        let over = rng.uniform(0.5, 2.0);
        let r = c.request(&Command::SetPoint {
            target_m: Vector3::from(x),
            over_s: Some(over),
        })?;
        answered(r.result, tally);
    } else if pick < 0.7 {
        // As a user would: to the square's start first, then track (a jump in the
        // reference is what the force limit is there to stop).
        let r = rng.uniform(0.01, 0.02);
        let moved = c.request(&Command::SetPoint {
            target_m: Vector3::new(r, r, 0.0),
            over_s: Some(1.0),
        })?;
        answered(moved.result, tally);
        std::thread::sleep(Duration::from_millis(1300));
        let tracked = c.request(&Command::Track {
            radius_m: r,
            period_s: std::f64::consts::TAU,
        })?;
        answered(tracked.result, tally);
    } else if pick < 0.8 {
        // pHRI with a light touch: the hand moves the tool against damping alone, and
        // leans back toward the working region, so many sessions do not random-walk the
        // held pose to the workspace box (which the 30-minute record showed they do).
        let r = c.request(&Command::PhriOn)?;
        answered(r.result, tally);
        let x = r.x_m;
        let centre = [0.01, 0.04, 0.0];
        let f: [f64; 3] = std::array::from_fn(|i| {
            rng.uniform(-0.4, 0.4) + (20.0 * (centre[i] - x[i])).clamp(-0.4, 0.4)
        });
        let _ = c.plant(plant_request::PUSH, [f[0], f[1], f[2], 0.4, 0.0, 0.0]);
        std::thread::sleep(Duration::from_millis(600));
        let r = c.request(&Command::PhriOff)?;
        answered(r.result, tally);
    } else if pick < 0.86 {
        // Learning frozen for a while, then on again.
        answered(c.request(&Command::LearnOff)?.result, tally);
        std::thread::sleep(Duration::from_secs_f64(rng.uniform(0.5, 2.0)));
        answered(c.request(&Command::LearnOn)?.result, tally);
    } else if pick < 0.92 {
        let gains = Command::SetGains(GainsChange {
            stiffness_n_per_m: Some(rng.uniform(25.0, 60.0)),
            damping_n_s_per_m: Some(rng.uniform(8.0, 16.0)),
            eta: None,
            gamma: None,
            t_it_s: None,
        });
        answered(c.request(&gains)?.result, tally);
    } else {
        answered(c.request(&Command::Hold)?.result, tally);
    }
    Ok(true)
}
