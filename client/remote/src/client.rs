//! A client of a remote bridge: the daemon's status and its replies to commands, as a
//! local client gets them.

use crate::RemoteError;
use crate::endpoint::Endpoint;
use crate::keys::Keys;
use crate::session::{self, TlsDir};
use std::path::Path;
use std::time::Duration;
use steady_ipc::{Command, DaemonRequest, DaemonStatus};
use zenoh::Wait;

pub struct Remote {
    session: zenoh::Session,
    keys: Keys,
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
            session: session::connected(endpoint, tls.as_ref())?,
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
        let name = self.name.as_deref().ok_or_else(|| RemoteError::Refused {
            key: self.keys.commands(),
            reason: "commands go over mutual TLS only: give --tls-dir".to_string(),
        })?;
        let request = DaemonRequest::encode(command);
        self.ask(&self.keys.command(name), Some(request.as_bytes()))
    }

    fn ask(&self, key: &str, payload: Option<&[u8]>) -> Result<DaemonStatus, RemoteError> {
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
            Ok(sample) => Ok(DaemonStatus::read_bytes(&sample.payload().to_bytes())?),
            Err(e) => Err(RemoteError::Refused {
                key: key.to_string(),
                reason: e.payload().try_to_string().map_or_else(
                    |_| "an error the bridge could not put in words".to_string(),
                    |s| s.into_owned(),
                ),
            }),
        }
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
