//! `steadyctl up`: the plant and the daemon launched pinned (steady-rig's launcher) and
//! supervised (steady-rig's supervisor) until Ctrl-C or SIGTERM, or until the session
//! cannot go on (the daemon died, or the plant crashed more often than allowed).

use crate::cli::{Cli, UpArgs};
use crate::error::CtlError;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use steady_ipc::ServiceNames;
use steady_rig::launcher::Launch;
use steady_rig::supervisor::{self, Supervision};

pub fn up(cli: &Cli, o: &UpArgs) -> Result<(), CtlError> {
    if o.plant != "sim" {
        return Err(CtlError::PlantKind(o.plant.clone()));
    }
    if o.clock != "free" && o.clock != "lockstep" {
        return Err(CtlError::ClockKind(o.clock.clone()));
    }
    ServiceNames::new(&cli.prefix)?;
    let stop = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(s, Arc::clone(&stop)).map_err(CtlError::Signals)?;
    }
    let launch = Launch {
        prefix: cli.prefix.clone(),
        clock: o.clock.clone(),
        daemon_core: Some(o.daemon_core),
        plant_core: Some(o.plant_core),
        config: o.config.clone(),
        priority: None,
        quiet: false,
        log_dir: None,
        plant_args: Vec::new(),
        own_process_groups: true,
        hdr_dir: None,
    };
    let supervision = Supervision {
        max_plant_restarts: o.max_plant_restarts,
        restart_window: Duration::from_secs(60),
        confirm_timeout: Duration::from_secs(20),
    };
    Ok(supervisor::up(&launch, &supervision, &stop)?)
}
