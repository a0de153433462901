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
use steady_plant::backend::SimBackend;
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
    Sim {
        #[arg(long, value_enum, default_value_t = ClockArg::Lockstep)]
        clock: ClockArg,
        /// Pin the plant loop to this core.
        #[arg(long)]
        core: Option<usize>,
        /// Run the plant loop SCHED_FIFO at this priority (1-99), with memory locked.
        #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
        priority: Option<i32>,
        /// Payload carried from the start, kg.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        payload: f64,
        #[arg(long)]
        friction: bool,
        /// The simulated arm's masses and inertias off the nominal model by this fraction.
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        model_error: f64,
        /// Initial joint angles, rad.
        #[arg(long, value_parser = parse_vector, allow_hyphen_values = true)]
        q0: Option<Vector3<f64>>,
        #[arg(long, default_value = steady_ipc::DEFAULT_PREFIX)]
        prefix: String,
        /// No command for this long zeroes the output (default 3 ms free, 500 ms lockstep).
        #[arg(long)]
        watchdog_ms: Option<f64>,
        /// RK4 sub-steps per 1 ms period (2, as in steady-lab, keeps runs comparable).
        #[arg(long, default_value_t = 2)]
        substeps: u32,
    },
}

fn parse_vector(s: &str) -> Result<Vector3<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != 3 {
        return Err(format!("'{s}' needs three comma-separated numbers"));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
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
                "steady-plant: {}",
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
            eprintln!("steady-plant: {e}");
            ExitCode::FAILURE
        }
    }
}

fn start(cli: Cli) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let Command::Sim {
        clock,
        core,
        priority,
        payload,
        friction,
        model_error,
        q0,
        prefix,
        watchdog_ms,
        substeps,
    } = cli.command;
    let names = ServiceNames::new(&prefix)?;
    let model =
        PhantomModel::new(PhantomParams::with_error(model_error)?)?.with_payload(payload)?;
    let q0 = q0.unwrap_or_else(Vector3::zeros);
    if let Some(v) = steady_model::JointLimits::default().violation(&q0) {
        return Err(format!("--q0 is outside the joint range: {v}").into());
    }
    let extras = PlantExtras {
        friction: friction.then(JointFriction::default),
        rotor_inertia_kg_m2: None,
    };
    if substeps == 0 || substeps > 64 {
        return Err(format!("substeps = {substeps} is out of range: must be 1 to 64").into());
    }
    let plant = PlantSimulator::new(model, extras, JointState::at_rest(q0), substeps)?;
    let clock = match clock {
        ClockArg::Lockstep => Clock::Lockstep,
        ClockArg::Free => Clock::Free,
    };
    if let Some(core) = core
        && !steady_ipc::rt::core_exists(core)
    {
        return Err(format!("--core {core} does not exist on this machine").into());
    }
    let watchdog_ms = watchdog_ms.unwrap_or(if clock == Clock::Free { 3.0 } else { 500.0 });
    steady_model::validate::positive("watchdog_ms", watchdog_ms)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let cfg = PlantConfig {
        clock,
        period_s: 0.001,
        watchdog_ns: (watchdog_ms * 1e6) as i64,
        names,
        core,
        priority,
    };
    run(
        Box::new(SimBackend::new(plant, Calibration::default())),
        &cfg,
        stop,
    )
}
