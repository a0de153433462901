use std::process::ExitCode;
use steady_lab::cli::{Cli, Command};

fn main() -> ExitCode {
    steady_cli::main("steady-lab", |cli: Cli| match cli.command {
        Command::Model(args) => steady_lab::commands::model(&args),
        Command::Run(args) => steady_lab::commands::run(&args),
        Command::Reproduce(args) => args
            .encoder_velocity()
            .and_then(|v| steady_lab::figures::reproduce(&args.out, v)),
        Command::Certify(args) => steady_lab::commands::certify(&args),
    })
}
