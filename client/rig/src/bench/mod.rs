//! `steadyctl bench`: steadyd and the simulated plant pinned on their cores for N seconds,
//! with the OS limit measured before and after in the same run, on the daemon's core:
//! steady-rt's pacer with nothing in it (the bare loop), without and with
//! /dev/cpu_dma_latency held, and cyclictest when it is installed. docs/performance.md
//! explains each figure.

mod bare;
mod cyclictest;
pub mod load;
mod machine;
mod plots;
pub mod report;

use crate::RigError;
use crate::launcher::{Launch, stop_child};
use load::{Load, LoadKind};
use report::{BenchResult, Settings};
use std::path::{Path, PathBuf};
use std::process::Child;
use std::time::{Duration, Instant};
use steady_cli::FileError;
use steady_ipc::client::Clients;
use steady_ipc::{Command, LoopStats, Mode, RESULT_OK, ServiceNames, status_flags};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SyncArg {
    Event,
    Phase,
}

impl SyncArg {
    pub fn name(self) -> &'static str {
        match self {
            Self::Event => "event",
            Self::Phase => "phase",
        }
    }
}

pub struct Options {
    pub prefix: String,
    pub seconds: f64,
    pub bare_seconds: Option<f64>,
    pub sync: SyncArg,
    pub load: LoadKind,
    pub out: Option<PathBuf>,
    pub daemon_core: usize,
    pub plant_core: usize,
    pub priority: i32,
    pub json: bool,
}

/// steadyd's default period; the simulated plant runs at the same fixed 1 kHz.
const PERIOD_NS: i64 = 1_000_000;
/// After start-up, before the histograms are reset: iceoryx2 connects lazily.
const WARM_UP: Duration = Duration::from_millis(500);

pub fn run(o: &Options) -> Result<(), RigError> {
    check(o)?;
    let names = ServiceNames::new(&o.prefix)?;
    // Each baseline runs three times this (bare loop without and with PM QoS, cyclictest),
    // before and after: as long as the live window in all.
    let bare_seconds = o.bare_seconds.unwrap_or(o.seconds / 6.0);
    let out = o.out.as_deref().map(prepare_out).transpose()?;
    crate::launcher::check_binaries()?;
    let mut notes = Vec::new();
    if let Err(e) = steady_rt::lock_memory() {
        notes.push(format!("mlockall refused for steadyctl ({e})"));
    }
    // The children's stderr is kept, so their refusals (no SCHED_FIFO, no pinning) reach
    // the report.
    let log_dir = match &out {
        Some(dir) => dir.clone(),
        None => {
            let dir = std::env::temp_dir().join(format!("steady-bench-{}", std::process::id()));
            std::fs::create_dir_all(&dir).map_err(|e| FileError::new("create", &dir, e))?;
            dir
        }
    };
    let launch = launch(o, &log_dir, out.clone())?;
    let started = Instant::now();
    let load = Load::start(o.load, &o.prefix)?;
    let measured = measure(o, &launch, &names, bare_seconds, out.as_deref());
    let load_work = load.stop();
    notes.extend(refusals(&log_dir));
    if out.is_none() {
        let _ = std::fs::remove_dir_all(&log_dir);
    }
    let m = measured?;
    let load_rate_per_s = load_work? as f64 / started.elapsed().as_secs_f64();
    m.add_notes(&mut notes);
    let mut result = BenchResult {
        settings: Settings {
            seconds: o.seconds,
            bare_seconds,
            sync: o.sync,
            load: o.load,
            period_ns: PERIOD_NS,
            priority: o.priority,
            daemon_core: o.daemon_core,
            plant_core: o.plant_core,
        },
        machine: machine::Machine::detect(),
        baseline: report::Baselines::new(m.before, m.after),
        daemon: m.daemon,
        plant: m.plant,
        daemon_sched_fifo: m.daemon_sched_fifo,
        load_rate_per_s,
        notes,
        files: Vec::new(),
        recording: m.recording,
    };
    if let Some(dir) = &out {
        result.files = write_files(dir, &result)?;
    }
    if o.json {
        println!("{}", result.to_json());
    } else {
        print!("{}", result.to_text());
    }
    Ok(())
}

/// The pair on the bench's cores and priority, logging into `log_dir`, with the daemon
/// clocked as `--sync` says.
fn launch(o: &Options, log_dir: &Path, hdr_dir: Option<PathBuf>) -> Result<Launch, RigError> {
    let launch = Launch {
        priority: Some(o.priority),
        hdr_dir,
        ..Launch::for_tool(o.prefix.clone(), log_dir, o.daemon_core, o.plant_core)?
            .logging_to(log_dir)
    };
    if o.sync == SyncArg::Phase
        && let Some(config) = &launch.config
    {
        // Only the clocking differs from production's steadyd.toml.
        let mut text =
            std::fs::read_to_string(config).map_err(|e| FileError::new("read", config, e))?;
        text += "[timing]\nsync = \"phase\"\n";
        std::fs::write(config, text).map_err(|e| FileError::new("write", config, e))?;
    }
    Ok(launch)
}

/// The lines where steadyd or the plant said the OS refused something.
fn refusals(log_dir: &Path) -> Vec<String> {
    let mut notes = Vec::new();
    for name in ["steadyd", "steady-plant"] {
        let text = std::fs::read_to_string(log_dir.join(format!("{name}.log"))).unwrap_or_default();
        notes.extend(
            text.lines()
                .filter(|l| l.contains("refused") || l.contains("could not"))
                .map(str::to_string),
        );
    }
    notes
}

fn check(o: &Options) -> Result<(), RigError> {
    crate::args::seconds("--seconds", o.seconds)?;
    if let Some(b) = o.bare_seconds {
        crate::args::seconds("--bare-seconds", b)?;
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for (name, core) in [
        ("--daemon-core", o.daemon_core),
        ("--plant-core", o.plant_core),
    ] {
        if core >= cores {
            return Err(RigError::NoSuchCore { name, core, cores });
        }
    }
    Ok(())
}

fn prepare_out(dir: &Path) -> Result<PathBuf, RigError> {
    let abs = crate::launcher::run_folder(dir)?;
    // The daemon and the plant create their logs new (never over a file): this run's
    // logs replace an earlier run's in the same folder.
    for name in ["steadyd.hlog", "steady-plant.hlog"] {
        let _ = std::fs::remove_file(abs.join(name));
    }
    Ok(abs)
}

/// The OS limit on the daemon's core at one point of the run.
pub struct Baseline {
    pub bare_no_pm_qos: bare::BareLoop,
    pub bare_pm_qos: bare::BareLoop,
    pub cyclictest: Option<cyclictest::Cyclictest>,
}

impl Baseline {
    /// Nothing else of the bench runs meanwhile (the plant and steadyd hold PM QoS while
    /// they run, which would hide the cost of idle states from the first loop).
    fn measure(o: &Options, bare_seconds: f64) -> Result<Self, RigError> {
        let cycles = (bare_seconds * 1e9 / PERIOD_NS as f64).round().max(1.0) as u64;
        Ok(Self {
            bare_no_pm_qos: bare::run(o.daemon_core, o.priority, PERIOD_NS, cycles, false)?,
            bare_pm_qos: bare::run(o.daemon_core, o.priority, PERIOD_NS, cycles, true)?,
            cyclictest: cyclictest::run(o.daemon_core, o.priority, PERIOD_NS, bare_seconds)?,
        })
    }

    fn refusals(&self) -> Vec<String> {
        let mut out = self.bare_no_pm_qos.refused.clone();
        out.extend(self.bare_pm_qos.refused.iter().cloned());
        out
    }
}

struct Measured {
    before: Baseline,
    after: Baseline,
    daemon: LoopStats,
    plant: LoopStats,
    daemon_sched_fifo: bool,
    recording: Option<steady_record::RecordSummary>,
}

impl Measured {
    /// What the reader must know about how the figures were taken, each said once.
    fn add_notes(&self, notes: &mut Vec<String>) {
        for refused in self
            .before
            .refusals()
            .into_iter()
            .chain(self.after.refusals())
        {
            if !notes.contains(&refused) {
                notes.push(refused);
            }
        }
        if self.before.cyclictest.is_none() {
            notes.push("cyclictest (rt-tests) is not installed: no cyclictest baseline".into());
        }
        if !self.daemon_sched_fifo {
            notes.push("steadyd ran SCHED_OTHER: SCHED_FIFO was refused (see steadyd.log)".into());
        }
    }
}

fn measure(
    o: &Options,
    launch: &Launch,
    names: &ServiceNames,
    bare_seconds: f64,
    out: Option<&Path>,
) -> Result<Measured, RigError> {
    let clients = Clients::new(names, Duration::from_secs(2))?;
    let before = Baseline::measure(o, bare_seconds)?;
    let mut plant = launch.start_plant()?;
    let live = measure_live(o, launch, names, &clients, out, &mut plant);
    stop_child(&mut plant);
    let (daemon, plant, daemon_sched_fifo, recording) = live?;
    let after = Baseline::measure(o, bare_seconds)?;
    Ok(Measured {
        before,
        after,
        daemon,
        plant,
        daemon_sched_fifo,
        recording,
    })
}

type Live = (
    LoopStats,
    LoopStats,
    bool,
    Option<steady_record::RecordSummary>,
);

fn measure_live(
    o: &Options,
    launch: &Launch,
    names: &ServiceNames,
    clients: &Clients,
    out: Option<&Path>,
    plant: &mut Child,
) -> Result<Live, RigError> {
    alive(plant, "steady-plant")?;

    // With a run folder, the daemon's every cycle is recorded there too.
    let recorder = out.map(|dir| {
        steady_record::Background::start(
            names,
            dir.join("recording.mcap"),
            o.daemon_core,
            "steadyctl bench",
            Duration::from_secs(30),
        )
    });
    let mut daemon = launch.start_daemon()?;
    let window = (|| {
        let status = wait_for_holding(clients, &mut daemon)?;
        std::thread::sleep(WARM_UP);
        for (who, reset) in [
            ("steadyd", clients.stats(true, None)),
            ("steady-plant", clients.plant_stats(true, None)),
        ] {
            answered(who, reset)?;
        }
        let until = Instant::now() + Duration::from_secs_f64(o.seconds);
        while Instant::now() < until {
            alive(&mut daemon, "steadyd")?;
            alive(plant, "steady-plant")?;
            std::thread::sleep(Duration::from_millis(50).min(until - Instant::now()));
        }
        // Each writes its log in its --hdr-dir, the output folder.
        let name = |name: &'static str| out.map(|_| name);
        let daemon_stats = answered("steadyd", clients.stats(false, name("steadyd.hlog")))?;
        let plant_stats = answered(
            "steady-plant",
            clients.plant_stats(false, name("steady-plant.hlog")),
        )?;
        Ok::<_, RigError>((
            daemon_stats,
            plant_stats,
            status.flags & status_flags::SCHED_FIFO != 0,
        ))
    })();
    stop_child(&mut daemon);
    let recording = recorder.map(|r| r.finish()).transpose()?;
    let (daemon_stats, plant_stats, daemon_sched_fifo) = window?;
    Ok((daemon_stats, plant_stats, daemon_sched_fifo, recording))
}

fn answered(
    who: &'static str,
    r: Result<LoopStats, steady_ipc::IpcError>,
) -> Result<LoopStats, RigError> {
    let s = r?;
    if s.result != RESULT_OK {
        return Err(RigError::StatsRefused {
            who,
            reason: s.reason.text(),
        });
    }
    Ok(s)
}

fn alive(child: &mut Child, name: &'static str) -> Result<(), RigError> {
    match child.try_wait() {
        Ok(Some(status)) => Err(RigError::ExitedDuring {
            name,
            run: "bench",
            status,
        }),
        _ => Ok(()),
    }
}

fn wait_for_holding(
    clients: &Clients,
    daemon: &mut Child,
) -> Result<steady_ipc::DaemonStatus, RigError> {
    let since = Instant::now();
    loop {
        alive(daemon, "steadyd")?;
        if let Ok(s) = clients.request(&Command::Status) {
            if s.mode == Mode::Holding as u32 {
                return Ok(s);
            }
            if s.mode == Mode::Fault as u32 {
                return Err(RigError::FaultedAtStart(
                    steady_ipc::fault_bits::describe(s.fault_bits).join(", "),
                ));
            }
        }
        if since.elapsed() > Duration::from_secs(20) {
            return Err(RigError::NotHolding(20));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn write_files(dir: &Path, r: &BenchResult) -> Result<Vec<String>, RigError> {
    let write = |name: &str, text: &str| -> Result<String, RigError> {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| FileError::new("write", &path, e))?;
        Ok(path.display().to_string())
    };
    let mut files = vec![
        dir.join("steadyd.hlog").display().to_string(),
        dir.join("steady-plant.hlog").display().to_string(),
    ];
    let b = &r.baseline;
    let bare_path = dir.join("bare-loop.hlog");
    let start = std::time::SystemTime::now()
        - Duration::from_secs_f64(r.settings.seconds + 6.0 * r.settings.bare_seconds);
    let mut logged = vec![
        ("wake_latency_no_pm_qos", &b.bare_no_pm_qos.wake_latency),
        ("period_no_pm_qos", &b.bare_no_pm_qos.period),
        ("wake_latency", &b.bare_pm_qos.wake_latency),
        ("period", &b.bare_pm_qos.period),
    ];
    if let Some(c) = &b.cyclictest {
        logged.push(("cyclictest_wake_latency", c));
    }
    steady_ipc::timing::write_interval_log(
        &bare_path.display().to_string(),
        "steadyctl bench: the OS limit on the daemon's core: steady-rt's pacer with nothing in it, without and with PM QoS (before and after merged), and cyclictest",
        start,
        Duration::from_secs_f64(6.0 * r.settings.bare_seconds),
        &logged,
    )
    .map_err(RigError::IntervalLog)?;
    files.push(bare_path.display().to_string());
    files.push(write("percentiles.csv", &r.to_csv())?);
    let daemon = steady_ipc::timing::read_interval_log(&dir.join("steadyd.hlog"))
        .map_err(RigError::IntervalLog)?;
    let plant = steady_ipc::timing::read_interval_log(&dir.join("steady-plant.hlog"))
        .map_err(RigError::IntervalLog)?;
    files.extend(plots::write(
        dir,
        &plots::Histograms {
            bare_no_pm_qos: &b.bare_no_pm_qos.wake_latency,
            bare_pm_qos: &b.bare_pm_qos.wake_latency,
            cyclictest: b.cyclictest.as_ref(),
            daemon: &daemon,
            plant: &plant,
        },
    )?);
    // The report itself, so the folder stands alone.
    files.push(dir.join("bench.json").display().to_string());
    let mut json = r.to_json();
    json["files"] = serde_json::json!(files);
    write("bench.json", &json.to_string())?;
    Ok(files)
}
