//! Where iceoryx2 keeps steady's files and who may open them.
//!
//! iceoryx2 0.10 gives every resource it creates the mode 0600 (owner only). Left alone,
//! only one user could reach a daemon, and its root directory would be a fixed name in the
//! world-writable temporary directory. Here:
//! - the root is a directory of its own (`STEADY_IPC_ROOT`, else `/run/steady` when a
//!   deployed service made it, else `$XDG_RUNTIME_DIR/steady`, else `/tmp/steady-UID`),
//!   whose owner and mode are checked before any node is made;
//! - iceoryx2's file prefix names the root, so shared memory in `/dev/shm` is told apart
//!   per root and per user;
//! - when the root's group is an operator group (mode 2770), every steady process hands
//!   the files it made to that group (`share_with_group`), so members of the group, and
//!   nobody else, can open them.

use std::ffi::CString;
use std::os::unix::fs::{DirBuilderExt, FileTypeExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod keeper;
pub use keeper::Keeper;

/// The variable that names the root directory for every steady binary and client.
pub const IPC_ROOT_ENV: &str = "STEADY_IPC_ROOT";
/// The root a deployed service's systemd unit makes (`RuntimeDirectory=steady`).
pub const DEPLOYED_ROOT: &str = "/run/steady";
/// Where iceoryx2's POSIX shared memory lives on Linux: one flat, world-writable folder.
pub(crate) const SHM_DIR: &str = "/dev/shm";

/// Why the IPC root cannot be used, in a sentence that says how to fix it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AccessError {
    #[error(
        "IPC root {path} is owned by uid {owner}, not by this user (uid {me}): another user made it first; remove it or set {IPC_ROOT_ENV}"
    )]
    ForeignOwner { path: String, owner: u32, me: u32 },
    #[error(
        "IPC root {path} has mode {mode:04o}: others may read or write it; it must be 0700, or 2770 with an operator group (chmod 0700 {path})"
    )]
    OpenToOthers { path: String, mode: u32 },
    #[error(
        "IPC root {path} is a symbolic link or not a directory: refused (remove it or set {IPC_ROOT_ENV})"
    )]
    NotADirectory { path: String },
    #[error(
        "you are not in group {group}: the steady service at {path} admits its operators only (ask for: usermod -aG {group} $USER, then log in again)"
    )]
    NotInGroup { group: String, path: String },
    #[error(
        "the steady service at {path} is {user}'s alone (mode 0700): no other user may reach it; a deployed service admits an operator group (docs/deployment.md)"
    )]
    OwnerOnly { user: String, path: String },
    #[error("IPC root {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("no steady service has started under {path} yet: is steadyd running?")]
    NotStarted { path: String },
}

/// The resolved root and the iceoryx2 prefix that goes with it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IpcRoot {
    pub path: PathBuf,
    /// iceoryx2's `global.prefix`: every file and shared memory object starts with it.
    pub file_prefix: String,
}

pub(crate) fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The root every steady process uses, resolved once (see the module's rule).
pub fn ipc_root() -> &'static IpcRoot {
    static ROOT: OnceLock<IpcRoot> = OnceLock::new();
    ROOT.get_or_init(|| resolve(std::env::var_os(IPC_ROOT_ENV).map(PathBuf::from)))
}

fn resolve(explicit: Option<PathBuf>) -> IpcRoot {
    let path = explicit.unwrap_or_else(|| {
        if Path::new(DEPLOYED_ROOT).is_dir() {
            PathBuf::from(DEPLOYED_ROOT)
        } else if let Some(run) = std::env::var_os("XDG_RUNTIME_DIR") {
            Path::new(&run).join("steady")
        } else {
            PathBuf::from(format!("/tmp/steady-{}", euid()))
        }
    });
    IpcRoot {
        file_prefix: file_prefix_for(&path),
        path,
    }
}

/// `stdy_` and 8 hex digits of a hash of the root: shared memory under two roots (two
/// users, two deployments) never collides in `/dev/shm`.
pub fn file_prefix_for(path: &Path) -> String {
    // FNV-1a: stable across builds and languages (docs/ipc.md gives it for other clients).
    let mut hash: u32 = 0x811c_9dc5;
    for byte in path.as_os_str().as_encoded_bytes() {
        hash ^= u32::from(*byte);
        hash = hash.wrapping_mul(0x0100_0193);
    }
    format!("stdy{hash:08x}_")
}

static SERVING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// This process serves (steadyd, steady-plant, or a tool that stands in for one): it makes
/// the services it uses. Every other process only opens them.
pub fn declare_serving() {
    SERVING.store(true, std::sync::atomic::Ordering::Relaxed);
}

pub fn serving() -> bool {
    SERVING.load(std::sync::atomic::Ordering::Relaxed)
}

/// Who made the service `name` under the root: "uid N (user)" and its file, from the
/// static config iceoryx2 keeps in `services/` (its `service_name` line).
pub fn service_creator(name: &str) -> Option<String> {
    let (path, uid) = service_file(name)?;
    Some(format!(
        "uid {uid} ({}), {}",
        user_name(uid),
        path.display()
    ))
}

fn service_file(name: &str) -> Option<(PathBuf, u32)> {
    let wanted = format!("service_name = \"{name}\"");
    let dir = ipc_root().path.join("services");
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
pub fn refuse_foreign_service(name: &str) -> Result<(), ForeignService> {
    let me = euid();
    match service_file(name) {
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

/// A user's name, or its number.
pub fn user_name(uid: u32) -> String {
    let mut buffer = vec![0u8; 16 * 1024];
    let mut passwd: libc::passwd = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::passwd = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getpwuid_r(
            uid,
            &mut passwd,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    if rc == 0 && !result.is_null() {
        // SAFETY: getpwuid_r filled pw_name with a NUL-terminated string inside buffer.
        unsafe { std::ffi::CStr::from_ptr(passwd.pw_name) }
            .to_string_lossy()
            .into_owned()
    } else {
        uid.to_string()
    }
}

/// How the root admits processes: its owner alone, or its owner and an operator group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    OwnerOnly,
    Group(u32),
}

/// For the process that serves (steadyd, steady-plant): makes the root if it is missing
/// (0700, this user's), then refuses unless this user owns it, it is a real directory and
/// nobody outside its owner and group may enter it.
pub fn prepare_root_for_service(root: &IpcRoot) -> Result<Admission, AccessError> {
    let path = root.path.display().to_string();
    let io = |e: std::io::Error| AccessError::Io {
        path: path.clone(),
        reason: e.to_string(),
    };
    match std::fs::symlink_metadata(&root.path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::DirBuilder::new()
                .mode(0o700)
                .create(&root.path)
                .map_err(io)?;
        }
        Err(e) => return Err(io(e)),
        Ok(_) => {}
    }
    let meta = std::fs::symlink_metadata(&root.path).map_err(io)?;
    if !meta.file_type().is_dir() {
        return Err(AccessError::NotADirectory { path });
    }
    if meta.uid() != euid() {
        return Err(AccessError::ForeignOwner {
            path,
            owner: meta.uid(),
            me: euid(),
        });
    }
    admission_of(&path, meta.mode(), meta.gid())
}

fn admission_of(path: &str, mode: u32, gid: u32) -> Result<Admission, AccessError> {
    let mode = mode & 0o7777;
    if mode & 0o007 != 0 {
        return Err(AccessError::OpenToOthers {
            path: path.into(),
            mode,
        });
    }
    Ok(if mode & 0o070 == 0o070 {
        Admission::Group(gid)
    } else {
        Admission::OwnerOnly
    })
}

/// For a client: the root must exist (a service made it) and be enterable by this user;
/// a user outside its group is told which group admits operators.
pub fn check_root_for_client(root: &IpcRoot) -> Result<Admission, AccessError> {
    let path = root.path.display().to_string();
    let meta = match std::fs::symlink_metadata(&root.path) {
        Ok(meta) => meta,
        // No service has run under this root: iceoryx2 will say nothing is there.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Admission::OwnerOnly),
        Err(e) => {
            return Err(AccessError::Io {
                path,
                reason: e.to_string(),
            });
        }
    };
    if !meta.file_type().is_dir() {
        return Err(AccessError::NotADirectory { path });
    }
    let admission = admission_of(&path, meta.mode(), meta.gid())?;
    let me = euid();
    if me == 0 || meta.uid() == me {
        return Ok(admission);
    }
    match admission {
        Admission::Group(gid) if in_group(gid) => Ok(admission),
        Admission::Group(gid) => Err(AccessError::NotInGroup {
            group: group_name(gid),
            path,
        }),
        Admission::OwnerOnly => Err(AccessError::OwnerOnly {
            user: user_name(meta.uid()),
            path,
        }),
    }
}

/// Whether this process has `gid` as its effective or a supplementary group.
pub fn in_group(gid: u32) -> bool {
    // SAFETY: getegid has no preconditions.
    if unsafe { libc::getegid() } == gid {
        return true;
    }
    let mut groups = [0 as libc::gid_t; 256];
    // SAFETY: the buffer holds 256 entries and its length is passed.
    let n = unsafe { libc::getgroups(groups.len() as libc::c_int, groups.as_mut_ptr()) };
    n > 0 && groups[..n as usize].contains(&gid)
}

/// A group's name, or its number when the system has no name for it.
pub fn group_name(gid: u32) -> String {
    let mut buffer = vec![0u8; 16 * 1024];
    let mut group: libc::group = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::group = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getgrgid_r(
            gid,
            &mut group,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    if rc == 0 && !result.is_null() {
        // SAFETY: getgrgid_r filled gr_name with a NUL-terminated string inside buffer.
        unsafe { std::ffi::CStr::from_ptr(group.gr_name) }
            .to_string_lossy()
            .into_owned()
    } else {
        gid.to_string()
    }
}

/// A group's number from its name or number.
pub fn group_id(name: &str) -> Option<u32> {
    if let Ok(gid) = name.parse() {
        return Some(gid);
    }
    let c_name = CString::new(name).ok()?;
    let mut buffer = vec![0u8; 16 * 1024];
    let mut group: libc::group = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::group = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and the buffer's length is passed.
    let rc = unsafe {
        libc::getgrnam_r(
            c_name.as_ptr(),
            &mut group,
            buffer.as_mut_ptr().cast(),
            buffer.len(),
            &mut result,
        )
    };
    (rc == 0 && !result.is_null()).then_some(group.gr_gid)
}

/// Hands this process's files under the root and its shared memory objects to the root's
/// operator group: group read and write (directories also enter and setgid), nothing for
/// others. Files of other users are left alone (their own process shares them). Returns
/// how many were changed. Cheap when nothing is new: one stat per file.
pub fn share_with_group(root: &IpcRoot, gid: u32) -> usize {
    let mut changed = 0;
    let me = euid();
    let mut stack = vec![root.path.clone()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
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
    let root = ipc_root();
    let ports = NOTED_PORTS
        .lock()
        .map(|mut ports| std::mem::take(&mut *ports))
        .unwrap_or_default();
    if ports.is_empty() || !matches!(check_root_for_client(root), Ok(Admission::Group(_))) {
        return 0;
    }
    let ids: Vec<String> = ports.iter().map(|id| format!("_{id}")).collect();
    let me = euid();
    let mut removed = 0;
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return 0;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with(&root.file_prefix) || !ids.iter().any(|id| name.contains(id.as_str()))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prefix_tells_two_roots_apart_and_is_stable() {
        let a = file_prefix_for(Path::new("/run/steady"));
        let b = file_prefix_for(Path::new("/tmp/steady-1000"));
        assert_ne!(a, b);
        assert_eq!(a, file_prefix_for(Path::new("/run/steady")));
        // docs/ipc.md gives this value for clients in other languages.
        assert_eq!(a, "stdy1b693c56_");
        assert_eq!(a.len(), "stdy".len() + 8 + 1);
    }

    #[test]
    fn a_root_others_may_enter_is_refused_and_a_group_root_names_its_group() {
        assert!(matches!(
            admission_of("/x", 0o40777, 5),
            Err(AccessError::OpenToOthers { mode: 0o777, .. })
        ));
        assert!(matches!(
            admission_of("/x", 0o40701, 5),
            Err(AccessError::OpenToOthers { .. })
        ));
        assert_eq!(admission_of("/x", 0o40700, 5), Ok(Admission::OwnerOnly));
        assert_eq!(admission_of("/x", 0o42770, 5), Ok(Admission::Group(5)));
    }

    #[test]
    fn a_root_made_by_another_user_is_refused_with_its_owner() {
        let dir = std::env::temp_dir().join(format!("steady-access-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        let root = resolve(Some(dir.clone()));
        assert_eq!(prepare_root_for_service(&root), Ok(Admission::OwnerOnly));
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let refused = prepare_root_for_service(&root).unwrap_err();
        assert!(refused.to_string().contains("mode 0755"), "{refused}");
        std::fs::remove_dir_all(&dir).unwrap();
        let link = std::env::temp_dir().join(format!("steady-access-link-{}", std::process::id()));
        std::os::unix::fs::symlink("/", &link).unwrap();
        let refused = prepare_root_for_service(&resolve(Some(link.clone()))).unwrap_err();
        assert!(matches!(refused, AccessError::NotADirectory { .. }));
        std::fs::remove_file(&link).unwrap();
    }
}
