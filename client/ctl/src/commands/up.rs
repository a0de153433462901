//! `steadyctl up`: the plant and the daemon launched pinned (steady-rig's launcher) and
//! supervised until Ctrl-C or until one of them dies.

use crate::cli::{Cli, UpArgs};
use crate::error::CtlError;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_ipc::ServiceNames;
use steady_rig::launcher::Launch;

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
    };
    let mut children = launch.start()?;
    eprintln!(
        "steadyctl: plant and daemon up under prefix '{}'; Ctrl-C stops both",
        cli.prefix
    );
    loop {
        if stop.load(Ordering::Relaxed) {
            children.stop();
            eprintln!("steadyctl: stopped both");
            return Ok(());
        }
        if let Some(why) = children.died() {
            children.stop();
            return Err(CtlError::Died(why));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
