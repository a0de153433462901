//! Handing this process's iceoryx2 files to the root's operator group, and removing the
//! connections a client made that the daemon's user cannot remove.

use super::{Admission, check_root_for_client};
use super::{IpcRoot, SHM_DIR, euid};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::Path;

/// Hands this process's files under the root and its shared memory objects to the root's
/// operator group: group read and write (directories also enter and setgid), nothing for
/// others. Files of other users are left alone (their own process shares them). Returns
/// how many were changed. Cheap when nothing is new: one stat per file.
pub fn share_with_group(root: &IpcRoot, gid: u32) -> usize {
    let mut changed = 0;
    let me = euid();
    let mut stack = vec![root.path.clone()];
    // The loop's own directory is never shared (`rt_root`).
    let rt_dir = root.path.join(super::RT_DIR);
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path == rt_dir {
                continue;
            }
            let Ok(meta) = std::fs::symlink_metadata(&path) else {
                continue;
            };
            if meta.file_type().is_dir() {
                stack.push(path.clone());
            }
            if share_one(&path, &meta, me, gid, Place::Root) {
                changed += 1;
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(SHM_DIR) {
        for entry in entries.flatten() {
            if !entry
                .file_name()
                .to_string_lossy()
                .starts_with(&root.file_prefix)
            {
                continue;
            }
            let path = entry.path();
            if let Ok(meta) = std::fs::symlink_metadata(&path)
                && share_one(&path, &meta, me, gid, Place::SharedMemory)
            {
                changed += 1;
            }
        }
    }
    changed
}

/// Every root this process has made a node under: one for a client, two for a steadyd
/// that serves a telemetry view.
static ROOTS: std::sync::Mutex<Vec<IpcRoot>> = std::sync::Mutex::new(Vec::new());

/// Remembers a root this process uses, for `share_everywhere` and
/// `remove_noted_connections`.
pub fn note_root(root: &IpcRoot) {
    if let Ok(mut roots) = ROOTS.lock()
        && !roots.contains(root)
    {
        roots.push(root.clone());
    }
}

fn noted_roots() -> Vec<IpcRoot> {
    ROOTS.lock().map(|roots| roots.clone()).unwrap_or_default()
}

/// `share_with_group` under every noted root that admits a group. Returns how many files
/// were changed.
pub fn share_everywhere() -> usize {
    noted_roots()
        .iter()
        .map(|root| match check_root_for_client(root) {
            Ok(Admission::Group(gid)) => share_with_group(root, gid),
            Ok(Admission::OwnerOnly) => restrict_to_owner(root),
            Err(_) => 0,
        })
        .sum()
}

/// Under a root its owner alone may use (the loop's own, `rt_root`): this user's shared
/// memory objects of the root set to 0600. iceoryx2 makes its global management segment
/// 0666, for many users; here it must be nobody else's. Returns how many were changed.
pub fn restrict_to_owner(root: &IpcRoot) -> usize {
    let me = euid();
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return 0;
    };
    let mut changed = 0;
    for entry in entries.flatten() {
        if !entry
            .file_name()
            .to_string_lossy()
            .starts_with(&root.file_prefix)
        {
            continue;
        }
        let path = entry.path();
        let Ok(meta) = std::fs::symlink_metadata(&path) else {
            continue;
        };
        if meta.file_type().is_file()
            && meta.uid() == me
            && meta.mode() & 0o077 != 0
            && std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).is_ok()
        {
            changed += 1;
        }
    }
    changed
}

static NOTED_PORTS: std::sync::Mutex<Vec<u128>> = std::sync::Mutex::new(Vec::new());

/// Remembers a port this process made, for `remove_noted_connections` at its end.
pub fn note_port(port_id: u128) {
    if let Ok(mut ports) = NOTED_PORTS.lock() {
        ports.push(port_id);
    }
}

/// For a client of a daemon of another user, once its ports are gone (at its end): removes
/// this user's shared memory objects under the root's prefix that carry a noted port's id
/// (iceoryx2 names a connection by its two ports). In `/dev/shm` (sticky) only a file's
/// owner may remove it, so the daemon's user cannot, and they would outlive both ends. A
/// peer still mapping one keeps its mapping. Returns how many were removed.
pub fn remove_noted_connections() -> usize {
    let ports = NOTED_PORTS
        .lock()
        .map(|mut ports| std::mem::take(&mut *ports))
        .unwrap_or_default();
    if ports.is_empty() {
        return 0;
    }
    let ids: Vec<String> = ports.iter().map(|id| format!("_{id}")).collect();
    let prefixes: Vec<String> = noted_roots()
        .into_iter()
        .filter(|root| matches!(check_root_for_client(root), Ok(Admission::Group(_))))
        .map(|root| root.file_prefix)
        .collect();
    if prefixes.is_empty() {
        return 0;
    }
    let me = euid();
    let mut removed = 0;
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return 0;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !prefixes.iter().any(|p| name.starts_with(p.as_str()))
            || !ids.iter().any(|id| name.contains(id.as_str()))
        {
            continue;
        }
        let owned = std::fs::symlink_metadata(entry.path()).is_ok_and(|m| m.uid() == me);
        if owned && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// Where a file is: iceoryx2 marks "still being made" differently in each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Place {
    /// `/dev/shm`: shared memory is made 0000 or 0200 and set to 0600 once initialized.
    SharedMemory,
    /// The root's tree: static storage (service and node configs) is 0600 while written
    /// and 0400 once done; node monitors and event sockets are made 0600.
    Root,
}

/// Whether iceoryx2 has finished making the file (its final mode), so that changing the
/// mode cannot break its marker: a static config handed over at 0600 would look finished
/// to a reader before it is written, and shared memory at 0200 would lose the read bit
/// iceoryx2 then sets (the keeper read the mode before iceoryx2's last chmod).
fn finished(path: &Path, meta: &std::fs::Metadata, place: Place) -> bool {
    let owner = meta.mode() & 0o700;
    let file_type = meta.file_type();
    if file_type.is_dir() {
        return true;
    }
    match place {
        Place::SharedMemory => owner == 0o600,
        Place::Root if file_type.is_socket() => owner == 0o600,
        Place::Root => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default();
            owner == 0o400
                || (owner == 0o600
                    && (name.ends_with(".node_monitor")
                        || name.ends_with(".node_monitor_owner_lock")))
        }
    }
}

/// Gives one of this user's finished files to the group: the group gets the owner's read
/// and write (directories also enter, and setgid), others nothing.
pub(crate) fn share_one(
    path: &Path,
    meta: &std::fs::Metadata,
    me: u32,
    gid: u32,
    place: Place,
) -> bool {
    let file_type = meta.file_type();
    if file_type.is_symlink() || meta.uid() != me || !finished(path, meta, place) {
        return false;
    }
    let mode = meta.mode() & 0o7777;
    let wanted = if file_type.is_dir() {
        (mode & 0o700) | ((mode & 0o700) >> 3) | 0o2000
    } else {
        (mode & 0o700) | ((mode & 0o600) >> 3)
    };
    let mut changed = false;
    if meta.gid() != gid && std::os::unix::fs::lchown(path, None, Some(gid)).is_ok() {
        changed = true;
    }
    if mode != wanted
        && std::fs::set_permissions(path, std::fs::Permissions::from_mode(wanted)).is_ok()
    {
        changed = true;
    }
    changed
}
