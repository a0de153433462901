//! steadyctl: parses the command line (crate::cli) and runs one subcommand (crate::commands);
//! an error is one line on stderr and exit code 1 (2 for bad arguments).

mod cli;
mod commands;
mod status;
mod tools;
mod watch;

use clap::Parser;
use cli::{Cli, Cmd};
use commands::{daemon, learn, plant, recording, runs, stats, up};
use std::process::ExitCode;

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
                "steadyctl: {}",
                text.lines()
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
            );
            return ExitCode::from(2);
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("steadyctl: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: &Cli) -> Result<(), String> {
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
        Cmd::Record { file, for_s, wait } => {
            recording::record(&cli.prefix, file, *for_s, *wait, cli.json)
        }
        Cmd::Export { file, csv } => recording::export(file, csv, cli.json),
        Cmd::Plot { file, out } => recording::plot(file, out, cli.json),
        Cmd::Demo { out } => runs::demo(cli, out),
    }
}
