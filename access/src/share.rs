//! Handing this process's iceoryx2 files to the root's operator group, and removing the
//! connections a client made that the daemon's user cannot remove.

use super::fd_walk::{Dir, Entry};
use super::{Admission, check_root_for_client};
use super::{IpcRoot, SHM_DIR, euid};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::Path;

/// Hands this process's files under the root and its shared memory objects to the root's
/// operator group: group read and write (directories also enter and setgid), nothing for
/// others. Files of other users are left alone (their own process shares them). Returns
/// how many were changed. Cheap when nothing is new: one stat per file.
pub fn share_with_group(root: &IpcRoot, gid: u32) -> usize {
    let me = euid();
    let mut changed = 0;
    // Walked by descriptors (`fd_walk`): nothing renamed or linked meanwhile leads it out.
    if let Ok(top) = Dir::open(&root.path) {
        changed += share_tree(&top, 0, me, gid);
    }
    if let Ok(shm) = Dir::open_system(Path::new(SHM_DIR)) {
        let prefix = root.file_prefix();
        for name in shm.names() {
            if !name.to_string_lossy().starts_with(&prefix) {
                continue;
            }
            if let Ok(entry) = shm.entry(&name)
                && share_entry(&name, &entry, me, gid, Place::SharedMemory)
            {
                changed += 1;
            }
        }
    }
    changed
}

/// iceoryx2's tree is a few levels deep; a deeper one is not steady's, and a bound keeps
/// the descriptors a walk holds open (one a level) few, however many folders an operator
/// makes.
const MAX_DEPTH: usize = 8;

/// Shares `dir`'s entries and, depth first, its subdirectories' (the top's `rt` never).
fn share_tree(dir: &Dir, depth: usize, me: u32, gid: u32) -> usize {
    let mut changed = 0;
    for name in dir.names() {
        if depth == 0 && name == super::RT_DIR {
            continue;
        }
        let Ok(entry) = dir.entry(&name) else {
            continue;
        };
        if share_entry(&name, &entry, me, gid, Place::Root) {
            changed += 1;
        }
        if entry.is_dir()
            && depth < MAX_DEPTH
            && let Ok(sub) = entry.as_dir()
        {
            changed += share_tree(&sub, depth + 1, me, gid);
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
    let prefix = root.file_prefix();
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(&prefix) {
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
        .map(|root| root.file_prefix())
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
fn finished(name: &std::ffi::OsStr, entry: &Entry, place: Place) -> bool {
    let owner = entry.stat.st_mode & 0o700;
    if entry.is_dir() {
        return true;
    }
    match place {
        Place::SharedMemory => owner == 0o600,
        Place::Root if entry.is_socket() => owner == 0o600,
        Place::Root => {
            let name = name.to_string_lossy();
            owner == 0o400
                || (owner == 0o600
                    && (name.ends_with(".node_monitor")
                        || name.ends_with(".node_monitor_owner_lock")))
        }
    }
}

/// Gives one of this user's finished files to the group: the group gets the owner's read
/// and write (directories also enter, and setgid), others nothing. Checked and changed
/// through the entry's own descriptor.
pub(crate) fn share_entry(
    name: &std::ffi::OsStr,
    entry: &Entry,
    me: u32,
    gid: u32,
    place: Place,
) -> bool {
    if entry.is_link() || entry.stat.st_uid != me || !finished(name, entry, place) {
        return false;
    }
    #[cfg(test)]
    tests::before_change(name);
    let mode = entry.stat.st_mode & 0o7777;
    let wanted = if entry.is_dir() {
        (mode & 0o700) | ((mode & 0o700) >> 3) | 0o2000
    } else {
        (mode & 0o700) | ((mode & 0o600) >> 3)
    };
    let mut changed = false;
    if entry.stat.st_gid != gid && entry.set_group(gid) {
        changed = true;
    }
    if mode != wanted && entry.set_mode(wanted) {
        changed = true;
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;

    type Hook = Box<dyn Fn(&std::ffi::OsStr)>;

    thread_local! {
        /// Runs between the walk's look at an entry and its change of it: the attacker's
        /// moment.
        static HOOK: RefCell<Option<Hook>> = const { RefCell::new(None) };
    }

    pub(super) fn before_change(name: &std::ffi::OsStr) {
        HOOK.with(|h| {
            if let Some(f) = h.borrow().as_ref() {
                f(name)
            }
        });
    }

    fn mode(path: &Path) -> u32 {
        std::fs::symlink_metadata(path).unwrap().mode() & 0o7777
    }

    /// An operator swaps a directory of the root for a link to a
    /// folder outside, and a file for a link to a file outside, between the walk's check
    /// and its change. Before: the walk changed the outside folder's and file's modes
    /// (and walked into the folder). Now what was checked is what is changed.
    #[test]
    fn entries_swapped_for_links_mid_walk_lead_the_walk_nowhere() {
        let base = std::env::temp_dir().join(format!("steady-share-swap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let (root, outside) = (base.join("root"), base.join("outside"));
        for dir in [root.join("sub"), outside.clone()] {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        }
        for file in [root.join("sub/f"), root.join("g"), outside.join("secret")] {
            std::fs::write(&file, b"x").unwrap();
            std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o400)).unwrap();
        }
        let (r, o) = (root.clone(), outside.clone());
        HOOK.with(|h| {
            *h.borrow_mut() = Some(Box::new(move |name| {
                if name == "sub" && !r.join("sub.old").exists() {
                    std::fs::rename(r.join("sub"), r.join("sub.old")).unwrap();
                    std::os::unix::fs::symlink(&o, r.join("sub")).unwrap();
                }
                if name == "g" && !r.join("g.old").exists() {
                    std::fs::rename(r.join("g"), r.join("g.old")).unwrap();
                    std::os::unix::fs::symlink(o.join("secret"), r.join("g")).unwrap();
                }
            }))
        });
        // SAFETY: getegid has no preconditions.
        let gid = unsafe { libc::getegid() };
        let shared = share_with_group(&IpcRoot::at(root.clone()), gid);
        HOOK.with(|h| *h.borrow_mut() = None);
        assert_eq!(mode(&outside), 0o700, "the outside folder was changed");
        assert_eq!(
            mode(&outside.join("secret")),
            0o400,
            "the outside file was changed"
        );
        // What was checked was shared: the swapped-out originals.
        assert_eq!(mode(&root.join("g.old")), 0o440);
        assert_eq!(mode(&root.join("sub.old")), 0o2770);
        assert_eq!(mode(&root.join("sub.old/f")), 0o440);
        assert!(shared >= 3, "{shared}");
        let _ = std::fs::remove_dir_all(&base);
    }
}
