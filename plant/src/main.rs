use clap::{Parser, Subcommand, ValueEnum};
use nalgebra::Vector3;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use steady_ipc::ServiceNames;
use steady_model::{
    Calibration, JointFriction, JointState, PhantomModel, PhantomParams, PlantExtras,
    PlantSimulator,
};
use steady_plant::backend::Backend;
use steady_plant::backend::{SimBackend, SimLimits};
use steady_plant::error::PlantError;
use steady_plant::hw::backend::HwBackend;
use steady_plant::hw::board::{Board, BoardWatchdog};
use steady_plant::hw::calibration::HwCalibration;
use steady_plant::hw::comedi::ComediBoard;
use steady_plant::hw::quanser::QuanserBoard;
use steady_plant::runner::{Clock, PlantConfig, run};

#[derive(Parser)]
#[command(
    name = "steady-plant",
    version,
    about = "The PHANTOM plant process: encoder counts out, DAC codes in, over iceoryx2"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ClockArg {
    Lockstep,
    Free,
}

#[derive(Subcommand)]
enum Command {
    /// A simulated PHANTOM Premium 1.5A.
    Sim(SimArgs),
    /// A real PHANTOM through a board: quanser:<type>:<id> (e.g. quanser:q8_usb:0) or
    /// comedi:<device> (e.g. comedi:/dev/comedi0), the vendor's library loaded at run time
    /// (docs/hardware.md).
    Hw(HwArgs),
}

#[derive(clap::Args)]
struct SimArgs {
    #[arg(long, value_enum, default_value_t = ClockArg::Lockstep)]
    clock: ClockArg,
    #[command(flatten)]
    run: LoopArgs,
    /// Payload carried from the start, kg.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    payload: f64,
    #[arg(long)]
    friction: bool,
    /// The simulated arm's masses and inertias off the nominal model by this fraction.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    model_error: f64,
    /// Initial joint angles, rad.
    #[arg(long, value_parser = steady_cli::parse_vector::<Vector3<f64>>, allow_hyphen_values = true)]
    q0: Option<Vector3<f64>>,
    /// RK4 sub-steps per 1 ms period (2, as in steady-lab, keeps runs comparable).
    #[arg(long, default_value_t = 2)]
    substeps: u32,
    /// Start with the arm held still where it is (a person holding it while its plant is
    /// replaced), let go once steadyd drives it after its outputs were zero.
    #[arg(long)]
    held_until_driven: bool,
}

#[derive(clap::Args)]
struct HwArgs {
    #[arg(long)]
    board: String,
    /// Wiring and constants (TOML); default: the reference PHANTOM wiring.
    #[arg(long)]
    calibration: Option<std::path::PathBuf>,
    /// The arm is at its reset pose: zero the counters here.
    #[arg(long)]
    home: bool,
    /// Run a board that cannot zero its own outputs (Comedi's, a Quanser card without the
    /// watchdog): then only this process's watchdog stops the torque, and only while it
    /// runs. Without this such a board is refused.
    #[arg(long)]
    without_board_watchdog: bool,
    #[command(flatten)]
    run: LoopArgs,
}

/// The loop's settings, the same for the simulation and the hardware.
#[derive(clap::Args)]
struct LoopArgs {
    /// Pin the plant loop to this core.
    #[arg(long)]
    core: Option<usize>,
    /// Run the plant loop SCHED_FIFO at this priority (1-99), with memory locked (hw: 80
    /// when not given).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    priority: Option<i32>,
    #[arg(long, default_value = steady_ipc::DEFAULT_PREFIX)]
    prefix: String,
    /// general (an ordinary Linux host) or strict (PREEMPT_RT): how long the loop runs on
    /// without a command before the watchdog zeroes the output (40 or 5 ms), as steadyd's
    /// [timing] profile does for samples.
    #[arg(long, default_value = "general")]
    timing_profile: steady_rt::TimingProfile,
    /// Overrides the profile's watchdog, ms (a lockstep plant waits 500 ms by default).
    #[arg(long)]
    watchdog_ms: Option<f64>,
    /// Where `steadyctl stats --plant --hdr NAME` has the histogram log written (made if
    /// missing, checked writable at start).
    #[arg(long, default_value = "runs/steady-plant")]
    hdr_dir: std::path::PathBuf,
    /// Hold /dev/cpu_dma_latency at this bound while running (PM QoS), us.
    #[arg(long, default_value_t = 0)]
    cpu_dma_latency_us: u32,
    /// Do not hold /dev/cpu_dma_latency.
    #[arg(long)]
    no_pm_qos: bool,
}

fn main() -> ExitCode {
    steady_cli::main("steady-plant", start)
}

fn start(cli: Cli) -> Result<(), PlantError> {
    // Before any thread: a client's file cut short under a mapping must not end the loop.
    steady_rt::sigbus::survive_truncated_mappings().map_err(PlantError::Signals)?;
    match cli.command {
        Command::Sim(a) => start_sim(a),
        Command::Hw(a) => start_hw(a),
    }
}

/// The loop's settings, checked before any backend (or board) is touched.
fn loop_config(clock: Clock, a: &LoopArgs) -> Result<PlantConfig, PlantError> {
    let names = ServiceNames::new(&a.prefix)?;
    if let Some(core) = a.core
        && !steady_rt::core_exists(core)
    {
        return Err(PlantError::NoSuchCore(core));
    }
    let watchdog_ms = match (a.watchdog_ms, clock) {
        (Some(ms), _) => ms,
        // Lockstep waits for a daemon that may step slower than real time.
        (None, Clock::Lockstep) => steady_rt::TimingProfile::LOCKSTEP_TIMEOUT_MS,
        (None, Clock::Free) => a.timing_profile.stale_timeout_ms(),
    };
    steady_rt::profile::check_stale_timeout_ms("--watchdog-ms", watchdog_ms, 1.0)?;
    if a.cpu_dma_latency_us > steady_rt::pm_qos::MAX_LATENCY_US {
        return Err(PlantError::DmaLatency {
            value: a.cpu_dma_latency_us,
            max: steady_rt::pm_qos::MAX_LATENCY_US,
        });
    }
    Ok(PlantConfig {
        clock,
        period_s: 0.001,
        watchdog_ns: (watchdog_ms * 1e6) as i64,
        names,
        core: a.core,
        priority: a.priority,
        cpu_dma_latency_us: (!a.no_pm_qos).then_some(a.cpu_dma_latency_us),
        hdr_dir: steady_ipc::files::OutputDir::prepare("--hdr-dir", &a.hdr_dir)?,
        profile: a.timing_profile,
    })
}

/// Before the plant opens anything (a board included): two plants under one prefix would
/// both take the daemon's commands. Held until the process ends.
fn claim_instance(cfg: &PlantConfig) -> Result<steady_ipc::services::InstanceLock, PlantError> {
    Ok(steady_ipc::services::claim_instance(&cfg.names, "plant")?)
}

/// Runs until SIGINT or SIGTERM; the backend is dropped (outputs zeroed) on every way out.
fn run_until_signal(backend: Box<dyn Backend>, cfg: &PlantConfig) -> Result<(), PlantError> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).map_err(PlantError::Signals)?;
    }
    run(backend, cfg, stop)
}

fn start_sim(a: SimArgs) -> Result<(), PlantError> {
    let clock = match a.clock {
        ClockArg::Lockstep => Clock::Lockstep,
        ClockArg::Free => Clock::Free,
    };
    let cfg = loop_config(clock, &a.run)?;
    let _instance = claim_instance(&cfg)?;
    // The start payload is held to the limit a later ATTACH_PAYLOAD is.
    let payload_kg = SimLimits::default()
        .payload_kg(a.payload)
        .map_err(PlantError::Payload)?;
    let model =
        PhantomModel::new(PhantomParams::with_error(a.model_error)?)?.with_payload(payload_kg)?;
    let q0 = a.q0.unwrap_or_else(Vector3::zeros);
    if let Some(v) = steady_model::JointLimits::default().violation(&q0) {
        return Err(PlantError::InitialPose(v));
    }
    let extras = PlantExtras {
        friction: a.friction.then(JointFriction::default),
        rotor_inertia_kg_m2: None,
    };
    if a.substeps == 0 || a.substeps > 64 {
        return Err(PlantError::Substeps(a.substeps));
    }
    let plant = PlantSimulator::new(model, extras, JointState::at_rest(q0), a.substeps)?;
    let mut backend = SimBackend::new(plant, Calibration::default());
    if a.held_until_driven {
        backend = backend.held_until_driven();
    }
    run_until_signal(Box::new(backend), &cfg)
}

/// The backend behind the trait. A board that cannot zero its own outputs is refused
/// unless the operator said `--without-board-watchdog`; then one line says what is left.
fn boxed<B: Board + 'static>(
    backend: HwBackend<B>,
    board: &str,
    watchdog: PlantWatchdog,
) -> Result<Box<dyn Backend>, PlantError> {
    if let BoardWatchdog::Absent(why) = backend.board_watchdog() {
        if !watchdog.without_board_watchdog {
            return Err(PlantError::NoBoardWatchdog {
                board: board.into(),
                why: why.clone(),
            });
        }
        eprintln!(
            "steady-plant: {board} has no board watchdog ({why}): only the plant's own ({} ms) zeroes the outputs, and only while this process runs",
            watchdog.ms
        );
    }
    Ok(Box::new(backend))
}

/// What stops the torque when the daemon goes silent, for a hardware plant.
#[derive(Clone, Copy)]
struct PlantWatchdog {
    ms: f64,
    without_board_watchdog: bool,
}

/// The longest silence a hardware plant holds the last torque through: past it a dead
/// daemon's torque drives the arm on (the simulation's lockstep may wait 1 s).
const HW_WATCHDOG_MAX_MS: f64 = 100.0;

/// The hardware plant's loop priority when `--priority` names none: steadyd's default.
/// A board watchdog (50 ms) must be reloaded whatever else the machine runs, which a
/// SCHED_OTHER process cannot be sure of under load; refused, it runs on SCHED_OTHER and
/// says so in one line.
const HW_PRIORITY: i32 = 80;

fn start_hw(a: HwArgs) -> Result<(), PlantError> {
    let mut cfg = loop_config(Clock::Free, &a.run)?;
    cfg.priority = Some(a.run.priority.unwrap_or(HW_PRIORITY));
    let _instance = claim_instance(&cfg)?;
    let watchdog = PlantWatchdog {
        ms: cfg.watchdog_ns as f64 / 1e6,
        without_board_watchdog: a.without_board_watchdog,
    };
    if watchdog.ms > HW_WATCHDOG_MAX_MS {
        return Err(PlantError::HwWatchdog {
            ms: watchdog.ms,
            max_ms: HW_WATCHDOG_MAX_MS,
        });
    }
    let wiring = match &a.calibration {
        Some(path) => HwCalibration::load(path)?,
        None => HwCalibration::reference_phantom(),
    };
    let board = a.board.as_str();
    let backend: Box<dyn Backend> = match board.split_once(':') {
        Some(("quanser", rest)) => match rest.split_once(':') {
            Some((card_type, identifier)) if !card_type.is_empty() && !identifier.is_empty() => {
                let card = QuanserBoard::open(card_type, identifier, wiring.board.watchdog_s)?;
                boxed(HwBackend::new(card, wiring, a.home)?, board, watchdog)?
            }
            _ => {
                return Err(PlantError::BoardName {
                    board: board.into(),
                    expected: "quanser:<type>:<id>",
                });
            }
        },
        Some(("comedi", path)) if !path.is_empty() => {
            let device = ComediBoard::open(
                path,
                &wiring.encoder_channels(),
                &wiring.dac_channels(),
                wiring.board.encoder_bits,
            )?;
            boxed(HwBackend::new(device, wiring, a.home)?, board, watchdog)?
        }
        _ => {
            return Err(PlantError::BoardName {
                board: board.into(),
                expected: "quanser:<type>:<id> (e.g. quanser:q8_usb:0) or comedi:<device> (e.g. comedi:/dev/comedi0)",
            });
        }
    };
    run_until_signal(backend, &cfg)
}
