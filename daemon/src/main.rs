use clap::{Parser, ValueEnum};

#[global_allocator]
static ALLOCATOR: steady_daemon::alloc_count::CountingAllocator =
    steady_daemon::alloc_count::CountingAllocator;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use steady_control::cycle::CycleConfig;
use steady_control::{SetPoint, StandardReference};
use steady_daemon::config::Config;
use steady_daemon::rt::{self, RtConfig};
use steady_daemon::sample_source::Sync;
use steady_daemon::service;
use steady_ipc::ServiceNames;
use steady_model::PhantomModel;

/// Cycles over which the torque ramps to zero on a fault or at shutdown: 0.2 s at 1 kHz.
const RAMP_CYCLES: u32 = 200;

#[derive(Parser)]
#[command(
    name = "steadyd",
    version,
    about = "steady's real-time Git-impedance daemon"
)]
struct Cli {
    /// TOML configuration (see daemon/config/steadyd.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Pin the RT thread to this core.
    #[arg(long)]
    core: Option<usize>,
    /// SCHED_FIFO priority of the RT thread.
    #[arg(long)]
    priority: Option<i32>,
    #[arg(long)]
    period_us: Option<u32>,
    #[arg(long, default_value = steady_ipc::DEFAULT_PREFIX)]
    prefix: String,
    /// lockstep: wait for the sample that answers each command (deterministic); free: run
    /// on the plant's clock, each cycle started by its sample ([timing] sync).
    #[arg(long, value_enum, default_value_t = ClockArg::Free)]
    clock: ClockArg,
    /// Lockstep only: do not pace at the period, run as fast as the plant answers.
    #[arg(long)]
    no_pacing: bool,
    /// Publish telemetry every N cycles.
    #[arg(long)]
    telemetry_every: Option<u32>,
    /// Where the black box (the last 2 s of cycles) is written on every fault.
    #[arg(long)]
    blackbox_dir: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockArg {
    Lockstep,
    Free,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if !e.use_stderr() => {
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.to_string();
            eprintln!(
                "steadyd: {}",
                text.lines()
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    match start(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("steadyd: {e}");
            ExitCode::FAILURE
        }
    }
}

fn start(cli: Cli) -> Result<(), String> {
    let mut config = match &cli.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    if let Some(v) = cli.core {
        config.core = Some(v);
    }
    if let Some(v) = cli.priority {
        config.priority = v;
    }
    if let Some(v) = cli.period_us {
        config.period_us = v;
    }
    if let Some(v) = cli.telemetry_every {
        config.telemetry_every = v;
    }
    if let Some(v) = &cli.blackbox_dir {
        config.blackbox_dir = v.clone();
    }
    if let Some(core) = config.core
        && !steady_rt::core_exists(core)
    {
        return Err(format!("core {core} does not exist on this machine"));
    }
    let controller = config.controller()?;
    let calibration = config.calibration.calibration()?;
    let safety = config.safety.limits()?;
    let limits = config.limits;
    let names = ServiceNames::new(&cli.prefix).map_err(|e| e.to_string())?;
    let lockstep = cli.clock == ClockArg::Lockstep;
    if cli.no_pacing && !lockstep {
        return Err(
            "--no-pacing needs --clock lockstep: a free-running loop must keep its period".into(),
        );
    }
    let mut timing = config.timing.resolve(config.period_s() * 1e3)?;
    if lockstep {
        // Not real time: each cycle waits up to 50 ms for its answer.
        timing.stale_timeout_ms = timing
            .stale_timeout_ms
            .max(steady_rt::TimingProfile::LOCKSTEP_TIMEOUT_MS);
    }
    let sync = match (lockstep, timing.phase_offset_ns) {
        (true, _) => Sync::Lockstep {
            pacing: !cli.no_pacing,
            wait_ns: 50_000_000,
        },
        (false, None) => Sync::Event,
        (false, Some(offset_ns)) => Sync::Phase { offset_ns },
    };

    // Before any thread starts: two daemons must never drive one plant.
    let instance =
        steady_ipc::services::claim_instance(&names, "steadyd").map_err(|e| e.to_string())?;
    if instance.dead_nodes_cleaned > 0 {
        eprintln!(
            "steadyd: removed the stale iceoryx2 resources of {} dead process node(s)",
            instance.dead_nodes_cleaned
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(|e| e.to_string())?;
    }
    let rt_done = Arc::new(AtomicBool::new(false));
    let (cmd_tx, cmd_rx) = rtrb::RingBuffer::new(64);
    let (out_tx, out_rx) = rtrb::RingBuffer::new(8192);
    // Ten seconds of cycle timings: the service thread drains it every millisecond.
    let (timing_tx, timing_rx) = rtrb::RingBuffer::new(10_000);
    let (blackbox_tx, blackbox_rx) = rtrb::RingBuffer::new(4 * steady_daemon::blackbox::CYCLES);
    let blackbox = steady_daemon::blackbox::BlackBox::new(&config.blackbox_dir);

    // Process-wide, before any thread maps its ports, so that no page faults come later.
    if let Err(e) = steady_rt::lock_memory() {
        eprintln!("steadyd: mlockall refused ({e}); memory is not locked");
    }
    // Held until the process ends: the kernel drops the request when the file closes.
    let pm_qos = match timing.cpu_dma_latency_us {
        Some(us) => match steady_rt::hold_cpu_dma_latency(us) {
            Ok(guard) => Some(guard),
            Err(e) => {
                eprintln!("steadyd: PM QoS refused: {e}");
                None
            }
        },
        None => None,
    };
    eprintln!(
        "steadyd: timing profile {} (stale fault after {} ms without a sample); {}; cpu_dma_latency {}",
        timing.profile,
        timing.stale_timeout_ms,
        match sync {
            Sync::Event => "each cycle starts on the plant's sample".to_string(),
            Sync::Phase { offset_ns } => format!(
                "each cycle phase-locked to the plant's sample + {} us",
                offset_ns / 1000
            ),
            Sync::Lockstep { .. } => "lockstep".to_string(),
        },
        match &pm_qos {
            Some(g) => format!("held at {} us", g.latency_us),
            None => "not held".to_string(),
        }
    );
    let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
    let service_thread = {
        let (names, stop, rt_done) = (names.clone(), Arc::clone(&stop), Arc::clone(&rt_done));
        let rt_core = config.core;
        std::thread::Builder::new()
            .name("steadyd-service".into())
            .spawn(move || {
                // The RT core is the RT thread's alone.
                if let Some(core) = rt_core
                    && !steady_rt::keep_off_core(core)
                {
                    eprintln!("steadyd: could not keep the service thread off core {core}");
                }
                let from_rt = service::FromRt {
                    outbound: out_rx,
                    timings: timing_rx,
                    cycles: blackbox_rx,
                };
                service::run(names, cmd_tx, from_rt, blackbox, stop, rt_done, ready_tx)
                    .map_err(|e| e.to_string())
            })
            .map_err(|e| e.to_string())?
    };
    // The RT loop starts once the service side is set up; if that failed, its error is the
    // one to report.
    if ready_rx.recv().is_err() {
        return match service_thread.join() {
            Ok(Err(e)) => Err(e),
            _ => Err("the service thread ended before it was ready".into()),
        };
    }

    let rt_thread = {
        let stop = Arc::clone(&stop);
        let core = config.core;
        let priority = config.priority;
        let set_point_m = nalgebra::Vector3::from(config.set_point_m);
        let telemetry_every = config.telemetry_every;
        let stale_timeout_ns = (timing.stale_timeout_ms * 1e6).round() as i64;
        std::thread::Builder::new()
            .name("steadyd-rt".into())
            .spawn(move || {
                if let Some(core) = core
                    && !steady_rt::pin_to_core(core)
                {
                    eprintln!("steadyd: could not pin the RT thread to core {core}");
                }
                let sched_fifo = match steady_rt::set_fifo_priority(priority) {
                    Ok(()) => true,
                    Err(e) => {
                        eprintln!(
                            "steadyd: SCHED_FIFO {priority} refused ({e}); running SCHED_OTHER"
                        );
                        false
                    }
                };
                let cfg = RtConfig {
                    cycle: CycleConfig {
                        controller,
                        model: PhantomModel::default(),
                        reference: StandardReference::SetPoint(SetPoint(set_point_m)),
                        calibration,
                        calibration_id: 0,
                        stale_timeout_ns,
                        ramp_cycles: RAMP_CYCLES,
                        safety,
                        limits,
                        lockstep,
                    },
                    names,
                    sync,
                    telemetry_every,
                    sched_fifo,
                };
                let queues = rt::Queues {
                    commands: cmd_rx,
                    out: out_tx,
                    timings: timing_tx,
                    blackbox: blackbox_tx,
                };
                rt::run(cfg, queues, stop).map_err(|e| e.to_string())
            })
            .map_err(|e| e.to_string())?
    };

    let summary = rt_thread
        .join()
        .map_err(|_| "the RT thread panicked".to_string())?;
    rt_done.store(true, Ordering::Relaxed);
    let service_result = service_thread
        .join()
        .map_err(|_| "the service thread panicked".to_string())?;
    let summary = summary?;
    service_result?;
    let w = steady_ipc::timing::percentiles(&summary.timing.wake_latency);
    let c = steady_ipc::timing::percentiles(&summary.timing.compute);
    eprintln!(
        "steadyd: RT thread allocations after warm-up: {} in project code, {} inside iceoryx2 calls, over {} cycles; {} from the RT pool, {} calls into the system allocator",
        summary.project_allocations,
        summary.ipc_allocations,
        summary.measured_cycles,
        summary.pool_allocations,
        summary.system_allocator_calls
    );
    drop(pm_qos);
    eprintln!(
        "steadyd: stopped after {} cycles; {} overruns, {} stale samples; wake latency p50 {} ns p99 {} ns max {} ns; compute p50 {} ns p99 {} ns; final command {}",
        summary.cycles,
        summary.overruns,
        summary.stale_samples,
        w.p50,
        w.p99,
        w.max,
        c.p50,
        c.p99,
        if summary.final_command_zero {
            "zero torque"
        } else {
            "NOT zero"
        }
    );
    Ok(())
}
