//! The arm a subcommand talks to: the local daemon and plant over iceoryx2, or with
//! --remote a bridge over Zenoh. Both answer with the daemon's and the plant's own
//! messages, so every subcommand reads one reply whichever way it came.

use crate::cli::Cli;
use crate::error::CtlError;
use std::time::Duration;
use steady_ipc::client::Clients;
use steady_ipc::{Command, DaemonStatus, LoopStats, PlantStatus, ServiceNames};
use steady_remote::client::Remote;

pub enum Arm {
    /// Boxed: its ports are kilobytes, the remote's session a handle.
    Local(Box<Clients>),
    Remote(Remote),
}

impl Arm {
    pub fn open(cli: &Cli) -> Result<Self, CtlError> {
        if cli.remote.is_some() {
            return Ok(Self::Remote(super::remote::connect(cli)?));
        }
        let names = ServiceNames::new(&cli.prefix)?;
        Ok(Self::Local(Box::new(Clients::new(
            &names,
            Duration::from_millis(cli.timeout_ms),
        )?)))
    }

    /// One request to the daemon; its status comes back, refused or not.
    pub fn request(&self, command: &Command) -> Result<DaemonStatus, CtlError> {
        Ok(match self {
            Self::Local(c) => c.request(command)?,
            Self::Remote(r) => r.request(command)?,
        })
    }

    /// One request to the plant.
    pub fn plant(&self, kind: u32, values: [f64; 6]) -> Result<PlantStatus, CtlError> {
        Ok(match self {
            Self::Local(c) => c.plant(kind, values)?,
            Self::Remote(r) => r.plant(kind, values)?,
        })
    }

    /// A loop's timing statistics; a reset or a histogram file only on the arm's host.
    pub fn stats(
        &self,
        plant: bool,
        reset: bool,
        hdr_name: Option<&str>,
    ) -> Result<LoopStats, CtlError> {
        match self {
            Self::Local(c) if plant => Ok(c.plant_stats(reset, hdr_name)?),
            Self::Local(c) => Ok(c.stats(reset, hdr_name)?),
            Self::Remote(_) if reset || hdr_name.is_some() => Err(CtlError::RemoteStatsReadOnly),
            Self::Remote(r) => Ok(r.stats(plant)?),
        }
    }
}
