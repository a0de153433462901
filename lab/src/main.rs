use clap::Parser;
use std::process::ExitCode;
use steady_lab::cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.to_string();
            let line = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("steady-lab: {}", line.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Model(args) => steady_lab::commands::model(&args),
        Command::Run(args) => steady_lab::commands::run(&args),
        Command::Reproduce(args) => steady_lab::figures::reproduce(&args.out),
        Command::Certify(args) => steady_lab::commands::certify(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("steady-lab: {e}");
            ExitCode::FAILURE
        }
    }
}
