//! steadyctl: parses the command line (crate::cli) and runs one subcommand (crate::commands);
//! an error (crate::error) is one line on stderr and exit code 1 (2 for bad arguments), as
//! steady-cli ends every steady binary.

mod cli;
mod commands;
mod error;
mod status;
mod tools;
mod watch;

use cli::{Cli, Cmd};
use commands::{daemon, learn, plant, recording, runs, stats, up};
use error::CtlError;
use std::process::ExitCode;

fn main() -> ExitCode {
    steady_cli::main("steadyctl", |cli: Cli| {
        let result = run(&cli);
        // Every port is gone by now: remove the connections this user made to a daemon of
        // another user, which that daemon cannot remove (steady_ipc::access).
        steady_ipc::access::remove_noted_connections();
        result
    })
}

/// The subcommands that start or serve the arm's own processes, or read files: they run
/// on the arm's host (or anywhere, for files) and take no bridge.
fn host_only(command: &Cmd) -> Option<&'static str> {
    match command {
        Cmd::Up(_) => Some("up"),
        Cmd::Bench(_) => Some("bench"),
        Cmd::Soak(_) => Some("soak"),
        Cmd::Demo { .. } => Some("demo"),
        Cmd::Export { .. } => Some("export"),
        Cmd::Plot { .. } => Some("plot"),
        Cmd::Remote(cli::RemoteCmd::Serve { .. }) => Some("remote serve"),
        _ => None,
    }
}

/// The subcommands that run until stopped and own children, sessions or files: a reader
/// that goes away must not end them mid-way (they keep Rust's ignored SIGPIPE, and their
/// writes to it fail instead).
fn long_running(command: &Cmd) -> bool {
    matches!(
        command,
        Cmd::Up(_)
            | Cmd::Demo { .. }
            | Cmd::Bench(_)
            | Cmd::Soak(_)
            | Cmd::Record { .. }
            | Cmd::Foxglove { .. }
            | Cmd::Watch { .. }
            | Cmd::Remote(_)
    )
}

fn run(cli: &Cli) -> Result<(), CtlError> {
    if !long_running(&cli.command) {
        // A one-shot command whose reader has closed its end (`| head`) ends as Unix
        // tools do, by SIGPIPE, instead of panicking on the failed print.
        // SAFETY: signal(2) restoring the default action; no handler is installed.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    if let (Some(endpoint), Some(name)) = (&cli.remote, host_only(&cli.command)) {
        return Err(CtlError::NotRemote {
            command: name,
            endpoint: endpoint.clone(),
        });
    }
    match &cli.command {
        Cmd::Status => daemon::status(cli),
        Cmd::Phri { state } => daemon::phri(cli, *state),
        Cmd::Hold => daemon::hold(cli),
        Cmd::Reset => daemon::reset(cli),
        Cmd::Setpoint { x, over } => daemon::setpoint(cli, x, *over),
        Cmd::Track {
            trajectory,
            radius,
            period,
        } => daemon::track(cli, *trajectory, *radius, *period),
        Cmd::Learn { action, name } => learn::learn(cli, action, name.as_deref()),
        Cmd::Set { assignments } => daemon::set_gains(cli, assignments),
        Cmd::Payload { action, kg } => plant::payload(cli, action, *kg),
        Cmd::Push { force, for_s } => plant::push(cli, force, *for_s),
        Cmd::Watch { once } => commands::watch::watch(cli, *once),
        Cmd::Stats { plant, reset, hdr } => stats::stats(cli, *plant, *reset, hdr.as_deref()),
        Cmd::Up(a) => up::up(cli, a),
        Cmd::Bench(a) => runs::bench(cli, a),
        Cmd::Soak(a) => runs::soak(cli, a),
        Cmd::RoundTrip {
            count,
            every_ms,
            hold,
        } => commands::round_trip::round_trip(cli, *count, *every_ms, *hold),
        Cmd::Record {
            file,
            force,
            for_s,
            wait,
            ros2,
            namespace,
        } => {
            let ros2 = ros2.then_some(namespace.as_str());
            recording::record(cli, file, *force, *for_s, *wait, ros2)
        }
        Cmd::Foxglove {
            port,
            bind,
            allow_commands,
            wait,
        } => recording::foxglove(cli, bind, *port, *allow_commands, *wait),
        Cmd::Export { file, csv } => recording::export(file, csv, cli.json),
        Cmd::Plot { file, out } => recording::plot(file, out, cli.json),
        Cmd::Remote(r) => commands::remote::remote(cli, r),
        Cmd::Demo { out } => runs::demo(cli, out),
    }
}
