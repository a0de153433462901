use clap::{Parser, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use steady_daemon::config::Config;
use steady_daemon::error::DaemonError;
use steady_daemon::launch::{self, Options};

#[global_allocator]
static ALLOCATOR: steady_daemon::alloc_count::CountingAllocator =
    steady_daemon::alloc_count::CountingAllocator;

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
    /// SCHED_FIFO priority of the RT thread, 1 to 99.
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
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
    /// Where `steadyctl stats --hdr NAME` has the histogram log written (hdr_dir).
    #[arg(long)]
    hdr_dir: Option<PathBuf>,
    /// Relay the telemetry, read-only, into this second IPC root (view_root).
    #[arg(long)]
    view_root: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ClockArg {
    Lockstep,
    Free,
}

fn main() -> ExitCode {
    if std::env::args().nth(1).as_deref() == Some(steady_ipc::gate::SERVE_CLIENTS) {
        return steady_cli::main("steadyd (client services)", serve_clients);
    }
    steady_cli::main("steadyd", start)
}

fn serve_clients(cli: steady_daemon::clients::ClientsCli) -> Result<(), DaemonError> {
    steady_rt::sigbus::survive_truncated_mappings().map_err(DaemonError::Signals)?;
    steady_daemon::clients::serve(cli)
}

/// The command line over the configuration file.
fn start(cli: Cli) -> Result<(), DaemonError> {
    // Before any thread: a client's file cut short under a mapping must not end the loop.
    steady_rt::sigbus::survive_truncated_mappings().map_err(DaemonError::Signals)?;
    let mut config = match &cli.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    config.core = cli.core.or(config.core);
    config.priority = cli.priority.unwrap_or(config.priority);
    config.period_us = cli.period_us.unwrap_or(config.period_us);
    config.telemetry_every = cli.telemetry_every.unwrap_or(config.telemetry_every);
    if let Some(dir) = cli.blackbox_dir {
        config.blackbox_dir = dir;
    }
    if let Some(dir) = cli.hdr_dir {
        config.hdr_dir = dir;
    }
    if let Some(dir) = cli.view_root {
        config.view_root = Some(dir);
    }
    launch::run(Options {
        config,
        prefix: cli.prefix,
        lockstep: cli.clock == ClockArg::Lockstep,
        no_pacing: cli.no_pacing,
    })
}
