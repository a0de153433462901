//! A client of a remote bridge: the daemon's status and its replies to commands, as a
//! local client gets them.

use crate::RemoteError;
use crate::endpoint::Endpoint;
use crate::keys::Keys;
use crate::session::{self, TlsDir};
use std::path::Path;
use std::time::Duration;
use steady_ipc::{
    Command, DaemonRequest, DaemonStatus, LoopStats, PlantRequest, PlantStatus, Telemetry,
    WrongSize, plant_request,
};
use zenoh::Wait;

pub struct Remote {
    pub(crate) session: zenoh::Session,
    pub(crate) keys: Keys,
    /// The certificate's name, for the command key; none over plain TCP.
    name: Option<String>,
    timeout: Duration,
}

impl Remote {
    pub fn connect(
        endpoint: &Endpoint,
        arm: &str,
        tls_dir: Option<&Path>,
        timeout: Duration,
    ) -> Result<Self, RemoteError> {
        let keys = Keys::new(arm)?;
        let tls = tls_dir.map(TlsDir::new).transpose()?;
        let name = tls.as_ref().map(TlsDir::name).transpose()?;
        Ok(Self {
            session: session::connected(endpoint, tls.as_ref(), timeout)?,
            keys,
            name,
            timeout,
        })
    }

    /// The status for `Status`, the daemon's reply for any other command.
    pub fn request(&self, command: &Command) -> Result<DaemonStatus, RemoteError> {
        if *command == Command::Status {
            return self.ask(&self.keys.status(), None);
        }
        let request = DaemonRequest::encode(command);
        self.ask(&self.keys.command(self.name()?), Some(request.as_bytes()))
    }

    /// The plant's status for `STATUS`, its reply for a simulation event (commands only
    /// over mutual TLS, as the daemon's).
    pub fn plant(&self, kind: u32, values: [f64; 6]) -> Result<PlantStatus, RemoteError> {
        if kind == plant_request::STATUS {
            return self.ask(&self.keys.plant_status(), None);
        }
        let request = PlantRequest::new(kind, values);
        let key = self.keys.plant_command(self.name()?);
        self.ask(&key, Some(request.as_bytes()))
    }

    /// A loop's timing statistics; read-only over the network (no reset, no file).
    pub fn stats(&self, plant: bool) -> Result<LoopStats, RemoteError> {
        self.ask(&self.keys.stats(plant), None)
    }

    fn name(&self) -> Result<&str, RemoteError> {
        self.name.as_deref().ok_or_else(|| RemoteError::Refused {
            key: self.keys.commands(),
            reason: "commands go over mutual TLS only: give --tls-dir".to_string(),
        })
    }

    fn ask<M: Reply>(&self, key: &str, payload: Option<&[u8]>) -> Result<M, RemoteError> {
        let mut get = self.session.get(key).timeout(self.timeout);
        if let Some(payload) = payload {
            get = get.payload(payload.to_vec());
        }
        let replies = get.wait()?;
        // No reply at all: no bridge on that key, or the access control kept it from this
        // name (Zenoh answers a denied query with silence, not an error).
        let reply = replies.recv().map_err(|_| RemoteError::NoAnswer {
            key: key.to_string(),
            timeout_ms: self.timeout.as_millis() as u64,
        })?;
        match reply.result() {
            Ok(sample) => Ok(M::read(&sample.payload().to_bytes())?),
            Err(e) => Err(RemoteError::Refused {
                key: key.to_string(),
                reason: e.payload().try_to_string().map_or_else(
                    |_| "an error the bridge could not put in words".to_string(),
                    |s| s.into_owned(),
                ),
            }),
        }
    }

    /// Subscribes to each relayed cycle's `Telemetry` (100 Hz, or every cycle if the
    /// bridge serves so).
    pub fn cycles(&self) -> Result<Cycles, RemoteError> {
        Ok(Cycles(
            self.session.declare_subscriber(self.keys.cycle()).wait()?,
        ))
    }

    /// Subscribes to one telemetry channel (`/joint_states`, …).
    pub fn subscribe(
        &self,
        topic: &str,
    ) -> Result<
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
        RemoteError,
    > {
        Ok(self
            .session
            .declare_subscriber(self.keys.channel(topic))
            .wait()?)
    }
}

/// A reply's message, read from its bytes.
trait Reply: Sized {
    fn read(bytes: &[u8]) -> Result<Self, WrongSize>;
}

macro_rules! reply {
    ($($t:ty),*) => {$(
        impl Reply for $t {
            fn read(bytes: &[u8]) -> Result<Self, WrongSize> {
                Self::read_bytes(bytes)
            }
        }
    )*};
}

reply!(DaemonStatus, PlantStatus, LoopStats);

/// The relayed cycles, as they arrive.
pub struct Cycles(
    zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
);

impl Cycles {
    /// The next cycle, if one has arrived; a sample that is not one is an error.
    pub fn try_next(&self) -> Result<Option<Telemetry>, RemoteError> {
        match self.0.try_recv() {
            Ok(Some(sample)) => Ok(Some(Telemetry::read_bytes(&sample.payload().to_bytes())?)),
            Ok(None) => Ok(None),
            Err(e) => Err(RemoteError::Zenoh(e.to_string())),
        }
    }

    /// The next cycle, waiting up to `timeout` for it.
    pub fn next_within(&self, timeout: Duration) -> Result<Option<Telemetry>, RemoteError> {
        match self.0.recv_timeout(timeout) {
            Ok(Some(sample)) => Ok(Some(Telemetry::read_bytes(&sample.payload().to_bytes())?)),
            Ok(None) => Ok(None),
            Err(e) => Err(RemoteError::Zenoh(e.to_string())),
        }
    }
}
