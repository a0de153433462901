//! `steadyctl remote serve`, and the remote client the other subcommands use with
//! --remote.

use crate::cli::{Cli, RemoteCmd};
use crate::error::CtlError;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use steady_ipc::ServiceNames;
use steady_remote::bridge::{self, Options};
use steady_remote::client::Remote;
use steady_remote::endpoint::Endpoint;

pub fn connect(cli: &Cli) -> Result<Remote, CtlError> {
    let endpoint = Endpoint::parse(cli.remote.as_deref().unwrap_or_default())?;
    Ok(Remote::connect(
        &endpoint,
        &cli.arm,
        cli.tls_dir.as_deref(),
        Duration::from_millis(cli.timeout_ms),
    )?)
}

pub fn remote(cli: &Cli, command: &RemoteCmd) -> Result<(), CtlError> {
    let RemoteCmd::Serve {
        listen,
        acl,
        allow_commands,
        every_cycle,
        wait,
    } = command;
    let options = Options {
        names: ServiceNames::new(&cli.prefix)?,
        arm: cli.arm.clone(),
        listen: Endpoint::parse(listen)?,
        tls_dir: cli.tls_dir.clone(),
        acl: acl.clone(),
        allow_commands: *allow_commands,
        every_cycle: *every_cycle,
        timeout: Duration::from_millis(cli.timeout_ms),
        wait_for_daemon: steady_rig::args::seconds("--wait", *wait)?,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, Arc::clone(&stop)).map_err(CtlError::Signals)?;
    }
    let served = bridge::serve(&options, &stop, || {
        let mode = if *allow_commands {
            "commands allowed"
        } else {
            "read-only"
        };
        println!(
            "serving steady/{}/** on {} ({mode})",
            cli.arm,
            options.listen.zenoh()
        );
        use std::io::Write as _;
        let _ = std::io::stdout().flush();
    })?;
    eprintln!(
        "steadyctl remote: served {} cycles, {} queries, {} of them commands",
        served.cycles, served.queries, served.commands
    );
    Ok(())
}
