//! How every steady binary ends: `--help` and `--version` print and exit 0; a bad
//! argument is one line, `<name>: <what is wrong>`, exit 2; a failure is one line,
//! `<name>: <error>`, exit 1. And the value parsers the binaries share.

use std::fmt::Display;
use std::path::{Path, PathBuf};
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

/// A file or folder the tools could not create, read or write, named with the reason:
/// `cannot <action> <path>: <the I/O error>`.
#[derive(Debug, thiserror::Error)]
#[error("cannot {action} {}: {source}", path.display())]
pub struct FileError {
    pub action: &'static str,
    pub path: PathBuf,
    pub source: std::io::Error,
}

impl FileError {
    pub fn new(action: &'static str, path: &Path, source: std::io::Error) -> Self {
        Self {
            action,
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Why an `x,y,z` argument was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum VectorError {
    #[error("'{0}' needs three comma-separated numbers")]
    NotThree(String),
    #[error("'{0}' is not a number")]
    NotANumber(String),
}

/// A clap value parser for `x,y,z`: three numbers (blanks around each allowed) into any
/// type made from `[f64; 3]`, e.g. `value_parser = steady_cli::parse_vector::<[f64; 3]>`.
/// Non-finite numbers pass: what a value may be is the caller's to check.
pub fn parse_vector<T: From<[f64; 3]>>(text: &str) -> Result<T, VectorError> {
    let parts: Vec<&str> = text.split(',').collect();
    let [x, y, z] = parts[..] else {
        return Err(VectorError::NotThree(text.to_string()));
    };
    let number = |part: &str| {
        part.trim()
            .parse::<f64>()
            .map_err(|_| VectorError::NotANumber(part.to_string()))
    };
    Ok(T::from([number(x)?, number(y)?, number(z)?]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vector_is_three_comma_separated_numbers() {
        assert_eq!(
            parse_vector::<[f64; 3]>("1, -2.5,3e-3"),
            Ok([1.0, -2.5, 3e-3])
        );
        let v: [f64; 3] = parse_vector("nan,0,inf").unwrap();
        assert!(v[0].is_nan() && v[2] == f64::INFINITY);
        for (text, message) in [
            (
                "0.01,0.04",
                "'0.01,0.04' needs three comma-separated numbers",
            ),
            ("1,2,3,4", "'1,2,3,4' needs three comma-separated numbers"),
            ("", "'' needs three comma-separated numbers"),
            ("1,x,3", "'x' is not a number"),
            ("1,,3", "'' is not a number"),
        ] {
            assert_eq!(
                parse_vector::<[f64; 3]>(text).unwrap_err().to_string(),
                message
            );
        }
    }

    #[test]
    fn a_message_is_cut_to_its_first_line_without_the_prefix() {
        assert_eq!(
            first_line("error: unexpected argument '--x' found\n\nUsage: ..."),
            "unexpected argument '--x' found"
        );
        assert_eq!(first_line(""), "invalid arguments");
    }

    #[test]
    fn a_file_error_names_the_action_the_path_and_the_reason() {
        let e = FileError::new(
            "write",
            Path::new("/x/y.csv"),
            std::io::Error::from(std::io::ErrorKind::NotFound),
        );
        assert_eq!(e.to_string(), "cannot write /x/y.csv: entity not found");
    }
}
