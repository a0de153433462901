//! `watch [--once]`: the live view (crate::watch) in the terminal, or one frame as text.

use super::{ask, connect, report};
use crate::cli::Cli;
use crate::error::CtlError;
use crate::watch;
use steady_ipc::Command;

pub fn watch(cli: &Cli, once: bool) -> Result<(), CtlError> {
    let c = connect(cli)?;
    if once && cli.json {
        return report(cli, ask(&c, &Command::Status)?, "");
    }
    if once {
        print!("{}", watch::snapshot(&c, 110, 16)?);
        return Ok(());
    }
    let mut terminal = ratatui::try_init().map_err(CtlError::Terminal)?;
    let result = watch::run(&mut terminal, &c);
    ratatui::restore();
    result
}
