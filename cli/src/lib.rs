//! How every steady binary ends: `--help` and `--version` print and exit 0; a bad
//! argument is one line, `<name>: <what is wrong>`, exit 2; a failure is one line,
//! `<name>: <error>`, exit 1.

use std::fmt::Display;
use std::process::ExitCode;

/// Exit code of a bad argument (as clap's own).
pub const USAGE: u8 = 2;

/// Parses the command line into `C` and runs `run` on it, reporting as above.
pub fn main<C: clap::Parser, E: Display>(
    name: &str,
    run: impl FnOnce(C) -> Result<(), E>,
) -> ExitCode {
    let cli = match C::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage(name, &e),
    };
    finish(name, run(cli))
}

/// `--help`/`--version` printed (exit 0), or the error's first line (exit 2).
pub fn usage(name: &str, e: &clap::Error) -> ExitCode {
    if !e.use_stderr() {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    eprintln!("{name}: {}", first_line(&e.to_string()));
    ExitCode::from(USAGE)
}

/// Exit 0, or the error in one line and exit 1.
pub fn finish<E: Display>(name: &str, result: Result<(), E>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {}", first_line(&e.to_string()));
            ExitCode::FAILURE
        }
    }
}

/// The first line of a message without clap's "error: " prefix.
pub fn first_line(text: &str) -> &str {
    text.lines()
        .next()
        .unwrap_or("invalid arguments")
        .trim_start_matches("error: ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_is_cut_to_its_first_line_without_the_prefix() {
        assert_eq!(
            first_line("error: unexpected argument '--x' found\n\nUsage: ..."),
            "unexpected argument '--x' found"
        );
        assert_eq!(first_line(""), "invalid arguments");
    }
}
