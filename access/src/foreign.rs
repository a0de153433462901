//! A service another user made under the root: found by its static config (iceoryx2 keeps
//! one per service in `services/`, with a `service_name` line), and refused by the process
//! that serves it.

use super::{IpcRoot, euid, users::user_name};
use std::os::unix::fs::MetadataExt;
use std::path::PathBuf;

/// Who made the service `name` under the root: "uid N (user)" and its file, from the
/// static config iceoryx2 keeps in `services/` (its `service_name` line).
pub fn service_creator(root: &IpcRoot, name: &str) -> Option<String> {
    let (path, uid) = service_file(root, name)?;
    Some(format!(
        "uid {uid} ({}), {}",
        user_name(uid),
        path.display()
    ))
}

fn service_file(root: &IpcRoot, name: &str) -> Option<(PathBuf, u32)> {
    let wanted = format!("service_name = \"{name}\"");
    let dir = root.path.join("services");
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        if text.lines().any(|line| line == wanted) {
            let uid = std::fs::symlink_metadata(&path).ok()?.uid();
            return Some((path, uid));
        }
    }
    None
}

/// A service another user made under the root, refused by the process that serves it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "service {service} was made by uid {uid} ({user}), not by this service's user (uid {me}): stop that process (iceoryx2 removes a service with its last user; its file: {file}), then start again"
)]
pub struct ForeignService {
    pub service: String,
    pub uid: u32,
    pub user: String,
    pub me: u32,
    pub file: String,
}

/// Refuses the service `name` if its static config is another user's: it was made first
/// by someone else (a client that created it with settings of its own).
pub fn refuse_foreign_service(root: &IpcRoot, name: &str) -> Result<(), ForeignService> {
    let me = euid();
    match service_file(root, name) {
        Some((path, uid)) if uid != me => Err(ForeignService {
            service: name.into(),
            uid,
            user: user_name(uid),
            me,
            file: path.display().to_string(),
        }),
        _ => Ok(()),
    }
}
