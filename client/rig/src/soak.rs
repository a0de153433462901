//! `steadyctl soak`: steadyd and the simulated plant free-running for a given time under
//! random client commands, payload events and pushes, with the plant killed and restarted
//! now and then (the injected faults). It checks that no other fault occurs, that neither
//! process's RSS grows, that project code allocates nothing per cycle on the RT thread and
//! that no NaN appears in the telemetry; it writes soak.json and exits 1 if a check fails.

use crate::RigError;
use crate::launcher::{ArmState, Children, Launch, resume_args, stop_child};
use nalgebra::Vector3;
use serde_json::json;
use std::path::{Path, PathBuf};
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
    fn answered(&mut self, result: u32) {
        if result != RESULT_OK {
            self.refused += 1;
        }
    }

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
    check(o)?;
    let out = crate::launcher::run_folder(&o.out)?;
    let prefix = format!("{}-soak-{}", o.prefix, std::process::id());
    let names = ServiceNames::new(&prefix)?;
    crate::launcher::check_binaries()?;
    let launch = Launch {
        // Both loops real-time (as deployed), so other work on the machine cannot fake a fault.
        priority: Some(80),
        ..Launch::for_tool(prefix, &out, 1, 0)?.logging_to(&out)
    };
    let stop = stop_on_signals()?;
    let (tally, rss, telemetry) = soak_watched(o, &launch, &names, &stop)?;
    let log = std::fs::read_to_string(out.join("steadyd.log")).unwrap_or_default();
    let findings = Findings {
        daemon_growth: rss.growth_between_restarts(&rss.daemon, o),
        plant_growth: rss.growth_between_restarts(&rss.plant, o),
        tally,
        rss,
        telemetry_messages: telemetry.messages.into_inner(),
        telemetry_nan: telemetry.nan.into_inner(),
        project_allocations: logged_count(&log, "warm-up: "),
        system_allocator_calls: logged_count(&log, "from the RT pool, "),
    };
    let (passed, summary) = findings.verdict(o, &out);
    let path = out.join("soak.json");
    std::fs::write(&path, summary.to_string()).map_err(|e| FileError::new("write", &path, e))?;
    if o.json {
        println!("{summary}");
    } else {
        println!("{summary:#}");
    }
    Ok(passed)
}

fn check(o: &Options) -> Result<(), RigError> {
    if !(o.seconds.is_finite() && o.seconds > 0.0) {
        return Err(RigError::SoakSeconds(o.seconds));
    }
    if !(o.kill_plant_every_s.is_finite() && o.kill_plant_every_s >= 0.0) {
        return Err(RigError::KillPlantEvery(o.kill_plant_every_s));
    }
    Ok(())
}

/// Ctrl-C or SIGTERM ends the run early, children stopped, with no verdict.
fn stop_on_signals() -> Result<Arc<AtomicBool>, RigError> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(RigError::Signals)?;
    }
    Ok(stop)
}

/// The pair started, soaked while a thread watches the telemetry, and stopped.
fn soak_watched(
    o: &Options,
    launch: &Launch,
    names: &ServiceNames,
    stop: &AtomicBool,
) -> Result<(Tally, Rss, TelemetryCounts), RigError> {
    let mut children = launch.start()?;
    let watching = AtomicBool::new(true);
    let telemetry = TelemetryCounts::default();
    let started = Instant::now();
    let (result, watched) = std::thread::scope(|scope| {
        let watcher = scope.spawn(|| watch(names, &watching, &telemetry));
        let result = soak(o, launch, names, &mut children, stop);
        watching.store(false, Ordering::Relaxed);
        (result, watcher.join())
    });
    children.stop();
    let watched = watched.map_err(|_| RigError::Panicked("the telemetry watcher"))?;
    if stop.load(Ordering::Relaxed) {
        return Err(RigError::Signalled(started.elapsed().as_secs_f64()));
    }
    let (tally, rss) = result?;
    watched?;
    Ok((tally, rss, telemetry))
}

/// The number after `marker` in the daemon's log (its RT thread's allocations after the
/// warm-up), if it said.
fn logged_count(log: &str, marker: &str) -> Option<u64> {
    log.lines()
        .find_map(|l| l.split(marker).nth(1))
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
}

/// What the soak saw, for its checks and its summary.
struct Findings {
    tally: Tally,
    rss: Rss,
    telemetry_messages: u64,
    telemetry_nan: u64,
    daemon_growth: Option<i64>,
    plant_growth: Option<i64>,
    project_allocations: Option<u64>,
    system_allocator_calls: Option<u64>,
}

impl Findings {
    fn checks(&self) -> [(&'static str, bool); 7] {
        const RSS_SLACK_KIB: i64 = 1024;
        let flat = |growth: Option<i64>| growth.is_some_and(|g| g <= RSS_SLACK_KIB);
        [
            (
                "no_unexpected_fault",
                self.tally.unexpected_faults.is_empty(),
            ),
            ("no_nan_in_telemetry", self.telemetry_nan == 0),
            ("telemetry_received", self.telemetry_messages > 0),
            ("daemon_rss_flat", flat(self.daemon_growth)),
            ("plant_rss_flat", flat(self.plant_growth)),
            (
                "no_project_allocations_on_rt_thread",
                self.project_allocations == Some(0),
            ),
            (
                "no_system_allocator_calls_on_rt_thread",
                self.system_allocator_calls == Some(0),
            ),
        ]
    }

    /// Whether every check passed, and soak.json's content.
    fn verdict(&self, o: &Options, out: &Path) -> (bool, serde_json::Value) {
        let (tally, rss) = (&self.tally, &self.rss);
        let checks = self.checks();
        let passed = checks.iter().all(|(_, ok)| *ok);
        let kib = |series: &[(f64, u64)]| series.iter().map(|r| r.1).collect::<Vec<_>>();
        let daemon_total = match (rss.daemon.first(), rss.daemon.last()) {
            (Some(a), Some(b)) => b.1 as i64 - a.1 as i64,
            _ => 0,
        };
        let summary = json!({
            "seconds": o.seconds,
            "seed": o.seed,
            "kill_plant_every_s": o.kill_plant_every_s,
            "actions": tally.actions,
            "refused_actions": tally.refused,
            "injected_faults": tally.injected_faults,
            "unexpected_faults": tally.unexpected_faults,
            "host_stalls": tally.host_stalls,
            "telemetry_messages": self.telemetry_messages,
            "telemetry_nan": self.telemetry_nan,
            "daemon_rss_anon_kib": {"first": rss.daemon.first().map(|r| r.1), "last": rss.daemon.last().map(|r| r.1), "growth_between_restarts": self.daemon_growth, "growth_in_all": daemon_total},
            "plant_rss_anon_kib": {"first": rss.plant.first().map(|r| r.1), "last": rss.plant.last().map(|r| r.1), "growth_between_restarts": self.plant_growth},
            "plant_restarts_at_s": rss.restarts_s,
            "rt_project_allocations_after_warm_up": self.project_allocations,
            "rt_system_allocator_calls_after_warm_up": self.system_allocator_calls,
            "rss_anon_series_kib": {"t_s": rss.daemon.iter().map(|r| r.0).collect::<Vec<_>>(), "daemon": kib(&rss.daemon), "plant": kib(&rss.plant)},
            "checks": checks.iter().map(|(n, ok)| (n.to_string(), json!(ok))).collect::<serde_json::Map<_, _>>(),
            "passed": passed,
            "folder": out,
        });
        (passed, summary)
    }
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

impl Rss {
    /// Both processes' RssAnon at `t`, when both can be read.
    fn sample(&mut self, t: f64, daemon: &Child, plant: &Child) {
        if let (Some(d), Some(p)) = (rss_kib(daemon.id()), rss_kib(plant.id())) {
            self.daemon.push((t, d));
            self.plant.push((t, p));
        }
    }

    /// Growth while nothing is restarted: the largest over the windows between plant
    /// restarts, each starting once a process has warmed up (a tenth of the run, or half
    /// the restart interval, at most 30 s). A new plant process means new connections in
    /// the daemon, which is reported apart (growth_in_all).
    fn growth_between_restarts(&self, series: &[(f64, u64)], o: &Options) -> Option<i64> {
        let settle = (o.seconds / 10.0).min(30.0);
        let settle_after_restart = (o.kill_plant_every_s / 2.0).min(30.0);
        let starts =
            std::iter::once(settle).chain(self.restarts_s.iter().map(|r| r + settle_after_restart));
        let ends = self.restarts_s.iter().copied().chain([f64::INFINITY]);
        starts
            .zip(ends)
            .filter_map(|(from, to)| {
                let mut inside = series.iter().filter(|(t, _)| *t >= from && *t < to);
                let first = inside.next()?.1;
                let last = inside.next_back().map_or(first, |s| s.1);
                Some(last as i64 - first as i64)
            })
            .max()
            .map(|g| g.max(0))
    }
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

/// The soak's state while it runs.
struct Soak<'a> {
    launch: &'a Launch,
    children: &'a mut Children,
    c: Clients,
    rng: Rng,
    tally: Tally,
    rss: Rss,
    start: Instant,
    plant_restarts: u32,
}

fn soak(
    o: &Options,
    launch: &Launch,
    names: &ServiceNames,
    children: &mut Children,
    stop: &AtomicBool,
) -> Result<(Tally, Rss), RigError> {
    let mut s = Soak {
        launch,
        children,
        c: Clients::new(names, Duration::from_secs(2))?,
        rng: Rng(o.seed.max(1)),
        tally: Tally::default(),
        rss: Rss::default(),
        start: Instant::now(),
        plant_restarts: 0,
    };
    s.until_holding()?;
    let mut next_kill = o.kill_plant_every_s;
    let mut next_rss = 0.0;
    while s.start.elapsed().as_secs_f64() < o.seconds && !stop.load(Ordering::Relaxed) {
        let t = s.start.elapsed().as_secs_f64();
        if t >= next_rss {
            s.sample_rss(t);
            next_rss += (o.seconds / 100.0).clamp(1.0, 10.0);
        }
        if let Ok(Some(status)) = s.children.daemon.try_wait() {
            return Err(RigError::ExitedDuring {
                name: "steadyd",
                run: "soak",
                status,
            });
        }
        let status = s.c.request(&Command::Status)?;
        if status.mode == Mode::Fault as u32 {
            s.recover(&status, t)?;
        } else if o.kill_plant_every_s > 0.0 && t >= next_kill {
            next_kill += o.kill_plant_every_s;
            s.kill_plant()?;
        } else {
            random_action(&s.c, &mut s.rng, &mut s.tally)?;
            s.tally.actions += 1;
            std::thread::sleep(Duration::from_secs_f64(s.rng.uniform(0.3, 1.5)));
        }
    }
    s.sample_rss(s.start.elapsed().as_secs_f64());
    // A fault in the last moments counts as much as any other.
    let last = s.c.request(&Command::Status)?;
    if last.mode == Mode::Fault as u32 {
        s.tally.fault(&s.c, &last, "at the end".into());
    }
    Ok((s.tally, s.rss))
}

impl Soak<'_> {
    /// Up and holding before anything random happens.
    fn until_holding(&self) -> Result<(), RigError> {
        while !self
            .c
            .request(&Command::Status)
            .is_ok_and(|s| s.mode == Mode::Holding as u32)
        {
            if self.start.elapsed() > Duration::from_secs(20) {
                return Err(RigError::NotHolding(20));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(())
    }

    fn sample_rss(&mut self, t: f64) {
        let Children { plant, daemon } = &*self.children;
        self.rss.sample(t, daemon, plant);
    }

    /// A fault nobody injected: tallied, then the arm put back at rest where it started
    /// (with zero torque the simulated arm falls and swings; a person does the same with
    /// a real one) and a reset. A run that cannot recover stops here rather than reset in
    /// a loop.
    fn recover(&mut self, s: &DaemonStatus, t: f64) -> Result<(), RigError> {
        self.tally.fault(&self.c, s, format!("at {t:.1} s"));
        let payload = self.c.plant(plant_request::STATUS, [0.0; 6])?.payload_kg;
        stop_child(&mut self.children.plant);
        self.replace_plant(vec!["--payload".into(), payload.to_string()])
    }

    /// The injected fault: SIGKILL, the daemon must fault, a new plant, a reset. The new
    /// simulation starts where the old arm was, as a restarted driver would find the real
    /// one.
    fn kill_plant(&mut self) -> Result<(), RigError> {
        let before = ArmState::from(&self.c.plant(plant_request::STATUS, [0.0; 6])?);
        let plant = &mut self.children.plant;
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(plant.id() as i32, libc::SIGKILL) };
        let _ = plant.wait();
        wait_for(
            &self.c,
            Duration::from_secs(2),
            "killing the plant did not fault the daemon within 2 s",
            |s| s.mode == Mode::Fault as u32,
        )?;
        self.replace_plant(resume_args(&before))?;
        self.tally.injected_faults += 1;
        Ok(())
    }

    /// A new plant (the old one is gone), then as soon as the daemon sees it (with zero
    /// torque the arm falls), a reset and Holding again.
    fn replace_plant(&mut self, plant_args: Vec<String>) -> Result<(), RigError> {
        self.children.plant = self.launch.spawn_plant_with(plant_args)?;
        self.plant_restarts += 1;
        let n = self.plant_restarts;
        wait_for(
            &self.c,
            Duration::from_secs(5),
            "the daemon did not see the new plant within 5 s",
            |s| s.plant_restarts >= n,
        )?;
        let r = self.c.request(&Command::ResetFault)?;
        if r.result != RESULT_OK {
            return Err(RigError::ResetRefused(r.reason.text()));
        }
        wait_for(
            &self.c,
            Duration::from_secs(10),
            "not holding 10 s after the reset",
            |s| s.mode == Mode::Holding as u32,
        )?;
        self.rss.restarts_s.push(self.start.elapsed().as_secs_f64());
        Ok(())
    }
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
fn random_action(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let action: Action = match rng.uniform(0.0, 1.0) {
        p if p < 0.2 => change_payload,
        p if p < 0.4 => push,
        p if p < 0.6 => move_to_random_point,
        p if p < 0.7 => track_the_square,
        p if p < 0.8 => guide_by_hand,
        p if p < 0.86 => pause_learning,
        p if p < 0.92 => set_random_gains,
        _ => hold,
    };
    action(c, rng, tally)
}

type Action = fn(&Clients, &mut Rng, &mut Tally) -> Result<(), RigError>;

fn change_payload(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let r = if rng.uniform(0.0, 1.0) < 0.7 {
        let kg = rng.uniform(0.0, 0.15);
        c.plant(plant_request::ATTACH_PAYLOAD, [kg, 0.0, 0.0, 0.0, 0.0, 0.0])
    } else {
        c.plant(plant_request::DETACH_PAYLOAD, [0.0; 6])
    }?;
    tally.answered(r.result);
    // A changed tool is learned before it is used (the paper's order): with pHRI on
    // too soon, a learned force larger than the new payload floats the tool away.
    hold(c, rng, tally)?;
    std::thread::sleep(Duration::from_secs(5));
    Ok(())
}

fn push(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let f: [f64; 3] = std::array::from_fn(|_| rng.uniform(-2.0, 2.0));
    let over_s = rng.uniform(0.2, 0.8);
    let r = c.plant(plant_request::PUSH, [f[0], f[1], f[2], over_s, 0.0, 0.0])?;
    tally.answered(r.result);
    Ok(())
}

fn move_to_random_point(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let centre = Vector3::new(0.01, 0.04, 0.0);
    let off = Vector3::from_fn(|_, _| rng.uniform(-0.02, 0.02));
    let over = rng.uniform(0.5, 2.0);
    let r = c.request(&Command::SetPoint {
        target_m: centre + off,
        over_s: Some(over),
    })?;
    tally.answered(r.result);
    Ok(())
}

/// As a user would: to the square's start first, then track (a jump in the reference is
/// what the force limit is there to stop).
fn track_the_square(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let r = rng.uniform(0.01, 0.02);
    let moved = c.request(&Command::SetPoint {
        target_m: Vector3::new(r, r, 0.0),
        over_s: Some(1.0),
    })?;
    tally.answered(moved.result);
    std::thread::sleep(Duration::from_millis(1300));
    let tracked = c.request(&Command::Track {
        radius_m: r,
        period_s: std::f64::consts::TAU,
    })?;
    tally.answered(tracked.result);
    Ok(())
}

/// pHRI with a light touch: the hand moves the tool against damping alone, and leans back
/// toward the working region, so many sessions do not random-walk the held pose to the
/// workspace box (which the 30-minute record showed they do).
fn guide_by_hand(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let r = c.request(&Command::PhriOn)?;
    tally.answered(r.result);
    let centre = [0.01, 0.04, 0.0];
    let f: [f64; 3] = std::array::from_fn(|i| {
        rng.uniform(-0.4, 0.4) + (20.0 * (centre[i] - r.x_m[i])).clamp(-0.4, 0.4)
    });
    let _ = c.plant(plant_request::PUSH, [f[0], f[1], f[2], 0.4, 0.0, 0.0]);
    std::thread::sleep(Duration::from_millis(600));
    tally.answered(c.request(&Command::PhriOff)?.result);
    Ok(())
}

/// Learning frozen for a while, then on again.
fn pause_learning(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    tally.answered(c.request(&Command::LearnOff)?.result);
    std::thread::sleep(Duration::from_secs_f64(rng.uniform(0.5, 2.0)));
    tally.answered(c.request(&Command::LearnOn)?.result);
    Ok(())
}

fn set_random_gains(c: &Clients, rng: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    let gains = Command::SetGains(GainsChange {
        stiffness_n_per_m: Some(rng.uniform(25.0, 60.0)),
        damping_n_s_per_m: Some(rng.uniform(8.0, 16.0)),
        eta: None,
        gamma: None,
        t_it_s: None,
    });
    tally.answered(c.request(&gains)?.result);
    Ok(())
}

fn hold(c: &Clients, _: &mut Rng, tally: &mut Tally) -> Result<(), RigError> {
    tally.answered(c.request(&Command::Hold)?.result);
    Ok(())
}
