//! Zenoh sessions as steady opens them: peer to peer with no scouting (a bridge listens,
//! clients connect to it by name), and with a TLS directory, mutual TLS.
//!
//! A TLS directory holds `ca.pem` (the lab's CA, the only one trusted), `cert.pem` and
//! `key.pem` (this side's certificate and key) and, for a client, `name` (its
//! certificate's common name, which its command key carries).

use crate::RemoteError;
use crate::endpoint::Endpoint;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use zenoh::Wait;

pub struct TlsDir(PathBuf);

impl TlsDir {
    pub fn new(dir: &Path) -> Result<Self, RemoteError> {
        for file in ["ca.pem", "cert.pem", "key.pem"] {
            let path = dir.join(file);
            if !path.is_file() {
                return Err(RemoteError::File {
                    path: path.display().to_string(),
                    reason: "is missing: a TLS directory holds ca.pem, cert.pem and key.pem"
                        .to_string(),
                });
            }
        }
        Ok(Self(dir.to_path_buf()))
    }

    fn file(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }

    /// The client's certificate name, from `name`.
    pub fn name(&self) -> Result<String, RemoteError> {
        let path = self.0.join("name");
        let text = std::fs::read_to_string(&path).map_err(|e| RemoteError::File {
            path: path.display().to_string(),
            reason: format!(
                "{e}: it names this client's certificate (its common name), for the command key"
            ),
        })?;
        let name = text.trim();
        crate::keys::one_chunk(name)?;
        Ok(name.to_string())
    }
}

fn base() -> Value {
    json!({
        "mode": "peer",
        "scouting": { "multicast": { "enabled": false }, "gossip": { "enabled": false } },
    })
}

/// The bridge's session: listening on `endpoint`, with mutual TLS from `tls` and the
/// access control of `acl` (JSON5, Zenoh's `access_control` block).
pub fn listening(
    endpoint: &Endpoint,
    tls: Option<&TlsDir>,
    acl: Option<&str>,
) -> Result<zenoh::Session, RemoteError> {
    let mut config = base();
    config["listen"] = json!({ "endpoints": [endpoint.zenoh()] });
    config["connect"] = json!({ "endpoints": [] });
    // Batches leave every millisecond; Zenoh's 2 queued for the data priority are 2 ms of
    // telemetry, and a tokio thread held off its core longer on a busy host dropped a
    // cycle. 16 (Zenoh's most) ride out 16 ms; a subscriber that stops reading still
    // only costs the 1 ms wait before each drop.
    // A sample waits up to 10 ms (Zenoh: 1) for a batch before it is dropped; a queue
    // once congested drops at once until it drains, so a subscriber that stops reading
    // costs one such wait, not one a sample.
    config["transport"] = json!({ "link": { "tx": { "queue": {
        "size": { "data": 16 },
        "congestion_control": { "drop": { "wait_before_drop": 10_000 } },
    } } } });
    if let Some(tls) = tls {
        config["transport"]["link"]["tls"] = json!({
            "root_ca_certificate": tls.file("ca.pem"),
            "listen_certificate": tls.file("cert.pem"),
            "listen_private_key": tls.file("key.pem"),
            "enable_mtls": true,
        });
    }
    let mut config = zenoh::Config::from_json5(&config.to_string())?;
    if let Some(acl) = acl {
        config.insert_json5("access_control", acl)?;
    }
    Ok(zenoh::open(config).wait()?)
}

/// A client's session, connected to the bridge at `endpoint` or failing at once (a wrong
/// certificate or no bridge is an error, not a silent retry).
pub fn connected(
    endpoint: &Endpoint,
    tls: Option<&TlsDir>,
    timeout: std::time::Duration,
) -> Result<zenoh::Session, RemoteError> {
    let mut config = base();
    config["connect"] = json!({
        "endpoints": [endpoint.zenoh()],
        "exit_on_failure": true,
        "timeout_ms": 0,
    });
    config["listen"] = json!({ "endpoints": [] });
    // A port that accepts but never speaks Zenoh is an error within the timeout (Zenoh's
    // own handshake wait is 10 s).
    let open_ms = timeout.as_millis().max(1) as u64;
    config["transport"] = json!({ "unicast": { "open_timeout": open_ms } });
    if let Some(tls) = tls {
        config["transport"]["link"] = json!({ "tls": {
            "root_ca_certificate": tls.file("ca.pem"),
            "connect_certificate": tls.file("cert.pem"),
            "connect_private_key": tls.file("key.pem"),
            "enable_mtls": true,
        }});
    }
    let config = zenoh::Config::from_json5(&config.to_string())?;
    zenoh::open(config).wait().map_err(|e| {
        RemoteError::Zenoh(format!(
            "cannot reach a bridge at {}: {e}",
            endpoint.zenoh()
        ))
    })
}
