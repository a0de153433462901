//! The commands that run a session of their own (steady-rig) and leave a run folder: the
//! demo, the soak and the bench.

use crate::cli::{BenchArgs, Cli, SoakArgs};
use crate::error::CtlError;
use std::path::Path;
use steady_rig::{bench, demo, soak};

pub fn demo(cli: &Cli, out: &Path) -> Result<(), CtlError> {
    Ok(demo::run(&cli.prefix, out, cli.json)?)
}

/// Exit 1 when a check failed.
pub fn soak(cli: &Cli, a: &SoakArgs) -> Result<(), CtlError> {
    let passed = soak::run(&soak::Options {
        prefix: cli.prefix.clone(),
        seconds: a.seconds,
        out: a.out.clone(),
        seed: a.seed,
        kill_plant_every_s: a.kill_plant_every,
        json: cli.json,
    })?;
    if passed {
        Ok(())
    } else {
        Err(CtlError::SoakFailed)
    }
}

pub fn bench(cli: &Cli, a: &BenchArgs) -> Result<(), CtlError> {
    Ok(bench::run(&bench::Options {
        prefix: cli.prefix.clone(),
        seconds: a.seconds,
        bare_seconds: a.bare_seconds,
        sync: a.sync,
        load: a.load,
        out: a.out.clone(),
        daemon_core: a.daemon_core,
        plant_core: a.plant_core,
        priority: a.priority,
        json: cli.json,
    })?)
}
