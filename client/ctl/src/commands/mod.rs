//! The subcommands, one module per kind, and what the ones that talk to a running daemon
//! share: connecting under `--prefix` and printing its answer.

pub mod arm;
pub mod daemon;
pub mod learn;
pub mod plant;
pub mod recording;
pub mod remote;
pub mod round_trip;
pub mod runs;
pub mod stats;
pub mod up;
pub mod watch;

use crate::cli::Cli;
use crate::error::CtlError;
use crate::status;
use arm::Arm;
use steady_ipc::{Command, DaemonStatus, RESULT_OK, result_code};

/// The local daemon, or with --remote a bridge.
pub fn connect(cli: &Cli) -> Result<Arm, CtlError> {
    Arm::open(cli)
}

/// One request to the daemon; its status comes back, refused or not.
pub fn ask(c: &Arm, request: &Command) -> Result<DaemonStatus, CtlError> {
    c.request(request)
}

/// Prints the daemon's answer: `done` (or the status when `done` is empty), or the status as
/// JSON with `--json`; a refusal is the error.
pub fn report(cli: &Cli, s: DaemonStatus, done: &str) -> Result<(), CtlError> {
    if s.result != RESULT_OK {
        return Err(CtlError::Refused(refusal_line(&s)));
    }
    if cli.json {
        println!("{}", status::to_json(&s));
    } else if done.is_empty() {
        println!("{}", status::to_text(&s));
    } else {
        println!("{done}");
    }
    Ok(())
}

/// The refusal as one readable line: the reason, and for the kinds a user acts on
/// differently, what kind it is.
fn refusal_line(s: &DaemonStatus) -> String {
    let reason = s.reason.text();
    match s.result {
        result_code::UNSAFE_COMBINATION => format!("unsafe combination, nothing changed: {reason}"),
        _ => reason,
    }
}

/// Connects (to the local daemon, or with --remote to a bridge), sends one request and
/// reports the answer.
pub fn request(cli: &Cli, request: &Command, done: &str) -> Result<(), CtlError> {
    let c = connect(cli)?;
    report(cli, ask(&c, request)?, done)
}
