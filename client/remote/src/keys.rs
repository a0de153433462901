//! The key expressions, all under `steady/<arm>/` (docs/remote.md).

use crate::RemoteError;

#[derive(Debug, Clone)]
pub struct Keys {
    root: String,
}

impl Keys {
    pub fn new(arm: &str) -> Result<Self, RemoteError> {
        one_chunk(arm)?;
        Ok(Self {
            root: format!("steady/{arm}"),
        })
    }

    /// A recording channel's topic (`/joint_states`) under `telemetry`.
    pub fn channel(&self, topic: &str) -> String {
        format!("{}/telemetry{topic}", self.root)
    }

    /// Every key of the arm.
    pub fn all(&self) -> String {
        format!("{}/**", self.root)
    }

    /// Publisher: each relayed cycle's `Telemetry`, its bytes as docs/ipc.md lays them out.
    pub fn cycle(&self) -> String {
        format!("{}/cycle", self.root)
    }

    /// Queryable: the daemon's status, for every name the access control admits.
    pub fn status(&self) -> String {
        format!("{}/status", self.root)
    }

    /// Queryable: a loop's timing statistics, read-only (`daemon` or `plant`).
    pub fn stats(&self, plant: bool) -> String {
        format!(
            "{}/stats/{}",
            self.root,
            if plant { "plant" } else { "daemon" }
        )
    }

    /// Queryable: the plant's status.
    pub fn plant_status(&self) -> String {
        format!("{}/plant/status", self.root)
    }

    /// Queryable: a simulation event (payload, push, guide) from the certificate `name`.
    pub fn plant_command(&self, name: &str) -> String {
        format!("{}/plant/command/{name}", self.root)
    }

    pub fn plant_commands(&self) -> String {
        format!("{}/plant/command/*", self.root)
    }

    /// Queryable: a command from the certificate `name`; access control lets only that
    /// certificate query this key, so the name in it is who sent the command.
    pub fn command(&self, name: &str) -> String {
        format!("{}/command/{name}", self.root)
    }

    pub fn commands(&self) -> String {
        format!("{}/command/*", self.root)
    }

    /// The sender's name in a command or plant command key.
    pub fn sender<'k>(&self, key: &'k str) -> Option<&'k str> {
        let rest = key.strip_prefix(&self.root)?;
        rest.strip_prefix("/command/")
            .or_else(|| rest.strip_prefix("/plant/command/"))
    }
}

/// An arm's or a certificate's name in a key is one chunk: letters, digits, `-` and `_`
/// (no `/`, `*` or `$` that would make it another key or a wildcard).
pub fn one_chunk(name: &str) -> Result<(), RemoteError> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(RemoteError::Name {
            name: name.to_string(),
            reason: "must be letters, digits, - and _ only",
        });
    }
    Ok(())
}
