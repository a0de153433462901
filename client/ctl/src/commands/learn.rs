//! `learn on|off|reset|save NAME|load NAME`: the daemon's learning, and the learned term
//! of a tool kept on disk (crate::tools).

use super::{ask, connect, report};
use crate::cli::Cli;
use crate::error::CtlError;
use crate::tools;
use nalgebra::Vector3;
use serde_json::json;
use steady_ipc::Command;

pub fn learn(cli: &Cli, action: &str, name: Option<&str>) -> Result<(), CtlError> {
    let c = connect(cli)?;
    match (action, name) {
        ("on", None) => report(cli, ask(&c, &Command::LearnOn)?, "learning on"),
        ("off", None) => report(cli, ask(&c, &Command::LearnOff)?, "learning off: u frozen"),
        ("reset", None) => report(
            cli,
            ask(&c, &Command::LearnReset)?,
            "learned force reset to zero",
        ),
        ("save", Some(n)) => {
            tools::check_name(n)?;
            let s = ask(&c, &Command::Status)?;
            let path = tools::save(n, s.learned_force_n)?;
            if cli.json {
                println!(
                    "{}",
                    json!({"saved": n, "path": path, "learned_force_n": s.learned_force_n})
                );
            } else {
                println!(
                    "saved tool '{n}' (u_y {:.4} N) to {}",
                    s.learned_force_n[1],
                    path.display()
                );
            }
            Ok(())
        }
        ("load", Some(n)) => {
            let u = tools::load(n)?;
            report(
                cli,
                ask(&c, &Command::LearnLoad(Vector3::from(u)))?,
                &format!("loaded tool '{n}' (u_y {:.4} N)", u[1]),
            )
        }
        (a, _) => Err(CtlError::LearnUsage(a.into())),
    }
}
