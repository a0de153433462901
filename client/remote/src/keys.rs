//! The key expressions, all under `steady/<arm>/` (docs/remote.md).

use crate::RemoteError;

#[derive(Debug, Clone)]
pub struct Keys {
    root: String,
}

impl Keys {
    /// An arm name is one key chunk: letters, digits, `-` and `_`.
    pub fn new(arm: &str) -> Result<Self, RemoteError> {
        if arm.is_empty()
            || !arm
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(RemoteError::ArmName {
                name: arm.to_string(),
                reason: "must be letters, digits, - and _ only",
            });
        }
        Ok(Self {
            root: format!("steady/{arm}"),
        })
    }

    /// A recording channel's topic (`/joint_states`) under `telemetry`.
    pub fn channel(&self, topic: &str) -> String {
        format!("{}/telemetry{topic}", self.root)
    }

    pub fn telemetry(&self) -> String {
        format!("{}/telemetry/**", self.root)
    }

    /// Queryable: the daemon's status, for every name the access control admits.
    pub fn status(&self) -> String {
        format!("{}/status", self.root)
    }

    /// Queryable: a command from the certificate `name`; access control lets only that
    /// certificate query this key, so the name in it is who sent the command.
    pub fn command(&self, name: &str) -> String {
        format!("{}/command/{name}", self.root)
    }

    pub fn commands(&self) -> String {
        format!("{}/command/*", self.root)
    }

    /// The sender's name in a command key.
    pub fn sender<'k>(&self, key: &'k str) -> Option<&'k str> {
        key.strip_prefix(&self.root)?.strip_prefix("/command/")
    }
}
