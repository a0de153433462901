//! Where iceoryx2 keeps steady's files and who may open them.
//!
//! iceoryx2 0.10 gives every resource it creates the mode 0600 (owner only). Left alone,
//! only one user could reach a daemon, and its root directory would be a fixed name in the
//! world-writable temporary directory. Here:
//! - the root is a directory of its own (`STEADY_IPC_ROOT`, else `/run/steady` when a
//!   deployed service made it, else `$XDG_RUNTIME_DIR/steady`, else `/tmp/steady-UID`),
//!   whose owner and mode are checked before any node is made;
//! - iceoryx2's file prefix is drawn at random by the root's service and kept in the root
//!   (`prefix.rs`), so shared memory in `/dev/shm` is told apart per root and per user, and
//!   nobody outside the root can know its names in advance;
//! - when the root's group is an operator group (mode 2770), every steady process hands
//!   the files it made to that group (`share_with_group`), so members of the group, and
//!   nobody else, can open them;
//! - a second root may carry a read-only view of the telemetry for a wider group
//!   (steadyd's `view_root`): steadyd relays into it and reads nothing from it, and its
//!   marker file (`VIEW_MARKER`) tells a client that commands are not served there.

use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod fd_walk;
mod foreign;
mod keeper;
mod prefix;
mod rt;
mod share;
mod users;
pub use foreign::{ForeignService, refuse_foreign_service, service_creator};
pub use keeper::Keeper;
pub use prefix::PREFIX_FILE;
pub use rt::{RT_DIR, rt_prefix_of, rt_root};
pub(crate) use share::{Place, share_entry};
pub use share::{
    note_port, note_root, remove_noted_connections, share_everywhere, share_with_group,
};
pub use users::{group_id, group_name, in_group, user_in_group, user_name};

/// The variable that names the root directory for every steady binary and client.
pub const IPC_ROOT_ENV: &str = "STEADY_IPC_ROOT";
/// The root a deployed service's systemd unit makes (`RuntimeDirectory=steady`).
pub const DEPLOYED_ROOT: &str = "/run/steady";
/// The file steadyd puts in a view root: its text names the operator root it views.
pub const VIEW_MARKER: &str = "steady-view";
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
        "you are not in group {group}: the steady service at {path} admits that group's members only (ask for: usermod -aG {group} $USER, then log in again)"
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
    #[error(
        "{path} is a read-only view of steady's telemetry (of {operator_root}): commands, status and stats are served to operators at {operator_root}; here, `steadyctl record` and other telemetry readers work"
    )]
    ViewOnly { path: String, operator_root: String },
    #[error(
        "IPC root {path} cannot be chosen: this process already uses {resolved} (choose the root before any client or service is made)"
    )]
    AlreadyResolved { path: String, resolved: String },
    #[error(
        "view_root = {path} is the operator root itself: the telemetry view must be a directory of its own (docs/deployment.md, \"A read-only telemetry view\")"
    )]
    ViewIsOperatorRoot { path: String },
}

/// The IPC root's shared-memory prefix starts so (the loop's root's, `stdr`).
const PREFIX_TAG: &str = "stdy";

/// The resolved root and the iceoryx2 prefix that goes with it.
#[derive(Debug, Clone)]
pub struct IpcRoot {
    pub path: PathBuf,
    /// The prefix once read from the root (or given): see `file_prefix`.
    prefix: OnceLock<String>,
}

impl PartialEq for IpcRoot {
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path
    }
}
impl Eq for IpcRoot {}

impl IpcRoot {
    /// The root at `path`.
    pub fn at(path: PathBuf) -> Self {
        resolve(Some(path))
    }

    /// A root whose prefix is known (the loop's root, a node's).
    pub fn with_prefix(path: PathBuf, prefix: String) -> Self {
        Self {
            path,
            prefix: OnceLock::from(prefix),
        }
    }

    /// iceoryx2's `global.prefix`, which every file and shared memory object of the root
    /// starts with: the one drawn at random and kept in `<root>/prefix`, so that no
    /// one can create the names first. The root's owner draws it if it is missing, whether it serves or is a client
    /// started first (same user, same trust). Anyone else, before the root has one, gets
    /// the hash of the path (`file_prefix_for`), under which nothing is served, and reads
    /// the root again the next time it asks; a group root refuses such clients anyway
    /// until its service has started.
    pub fn file_prefix(&self) -> String {
        if let Some(prefix) = self.prefix.get() {
            return prefix.clone();
        }
        let owned =
            std::fs::symlink_metadata(&self.path).is_ok_and(|m| m.is_dir() && m.uid() == euid());
        let found = if owned {
            prefix::kept_or_drawn(&self.path, PREFIX_TAG, 0o640)
                .map_err(|e| {
                    eprintln!(
                        "steady: cannot keep a shared-memory prefix in {}: {e}; nothing is served here until one is",
                        self.path.display()
                    );
                })
                .ok()
        } else {
            prefix::kept(&self.path, PREFIX_TAG)
        };
        match found {
            Some(prefix) => self.prefix.get_or_init(|| prefix).clone(),
            None => file_prefix_for(&self.path),
        }
    }

    /// The operator root this root is a view of, if it is a telemetry view. Only a marker
    /// the root's owner (steadyd's user) made counts: an operator may write in an operator
    /// root, and a marker of theirs would turn every client's commands away.
    pub fn view_of(&self) -> Option<String> {
        let root_owner = std::fs::symlink_metadata(&self.path).ok()?.uid();
        let marker = self.path.join(VIEW_MARKER);
        let meta = std::fs::symlink_metadata(&marker).ok()?;
        if !meta.is_file() || meta.uid() != root_owner {
            return None;
        }
        let text = std::fs::read_to_string(marker).ok()?;
        Some(text.lines().next().unwrap_or_default().to_string())
    }

    /// Refused when it is a telemetry view: for a client of the daemon's commands.
    pub fn refuse_view(&self) -> Result<(), AccessError> {
        match self.view_of() {
            Some(operator_root) => Err(AccessError::ViewOnly {
                path: self.path.display().to_string(),
                operator_root,
            }),
            None => Ok(()),
        }
    }
}

/// For steadyd's telemetry view: a root of its own (never the operator root), prepared as
/// any service root is.
pub fn prepare_view_root(view: &IpcRoot, operator: &IpcRoot) -> Result<Admission, AccessError> {
    let same = match (view.path.canonicalize(), operator.path.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => view.path == operator.path,
    };
    if same {
        return Err(AccessError::ViewIsOperatorRoot {
            path: view.path.display().to_string(),
        });
    }
    prepare_root_for_service(view)
}

pub(crate) fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

static ROOT: OnceLock<IpcRoot> = OnceLock::new();

/// The root every steady process uses, resolved once (see the module's rule).
pub fn ipc_root() -> &'static IpcRoot {
    ROOT.get_or_init(|| resolve(std::env::var_os(IPC_ROOT_ENV).map(PathBuf::from)))
}

/// Chooses this process's root before anything has used one, in place of the module's
/// rule: a program that embeds a client (a test harness with a root of its own per run).
/// Refused once the root is resolved, since ports already made live under that one.
pub fn set_ipc_root(path: PathBuf) -> Result<&'static IpcRoot, AccessError> {
    let chosen = resolve(Some(path));
    let root = ROOT.get_or_init(|| chosen.clone());
    if *root != chosen {
        return Err(AccessError::AlreadyResolved {
            path: chosen.path.display().to_string(),
            resolved: root.path.display().to_string(),
        });
    }
    Ok(root)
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
        path,
        prefix: OnceLock::new(),
    }
}

/// `stdy`, 8 hex digits of a hash of the root's path, `_`: the prefix of a root no service
/// has drawn one for. Anyone can compute it, so nothing is
/// served under it.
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
    let admission = prepare_dir(&root.path)?;
    let drawn =
        prefix::kept_or_drawn(&root.path, PREFIX_TAG, 0o640).map_err(|e| AccessError::Io {
            path: root.path.display().to_string(),
            reason: format!("no shared-memory prefix: {e}"),
        })?;
    let _ = root.prefix.set(drawn);
    Ok(admission)
}

/// `prepare_root_for_service` without the prefix: the directory made if missing, checked,
/// made sticky under a group.
pub(crate) fn prepare_dir(dir: &Path) -> Result<Admission, AccessError> {
    let path = dir.display().to_string();
    let io = |e: std::io::Error| AccessError::Io {
        path: path.clone(),
        reason: e.to_string(),
    };
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // steadyd and the plant start together: the other one may make it first, and
            // what it made is checked below like any other.
            match std::fs::DirBuilder::new().mode(0o700).create(dir) {
                Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => return Err(io(e)),
                _ => {}
            }
        }
        Err(e) => return Err(io(e)),
        Ok(_) => {}
    }
    let meta = std::fs::symlink_metadata(dir).map_err(io)?;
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
    let admission = admission_of(&path, meta.mode(), meta.gid())?;
    // The group may write in the root: sticky, so that no operator can rename or remove
    // the service's own entries there (the loop's directory, `rt`, above all).
    if matches!(admission, Admission::Group(_)) && meta.mode() & 0o1000 == 0 {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(
            dir,
            std::fs::Permissions::from_mode((meta.mode() & 0o7777) | 0o1000),
        )
        .map_err(io)?;
    }
    Ok(admission)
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

/// Whether a host (a host address, an endpoint's host) keeps a port to this machine.
pub fn is_loopback(host: &str) -> bool {
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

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
    fn a_root_is_chosen_only_before_one_is_used() {
        let used = ipc_root().path.clone();
        assert_eq!(set_ipc_root(used.clone()).unwrap().path, used);
        let other = used.join("other");
        let err = set_ipc_root(other.clone()).unwrap_err();
        assert_eq!(
            err,
            AccessError::AlreadyResolved {
                path: other.display().to_string(),
                resolved: used.display().to_string()
            }
        );
        assert!(err.to_string().contains("already uses"), "{err}");
        assert_eq!(ipc_root().path, used);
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

    /// An operator who writes the view marker into the operator root
    /// (its group may write there) must not turn every client's commands away.
    #[test]
    fn only_a_view_marker_of_the_roots_owner_makes_a_view() {
        if euid() != 0 {
            eprintln!(
                "access: needs root to give the marker another owner; skipped (CI runs it as root)"
            );
            return;
        }
        let dir = std::env::temp_dir().join(format!("steady-view-marker-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let marker = dir.join(VIEW_MARKER);
        std::fs::write(&marker, "/run/steady\n").unwrap();
        let root = IpcRoot::at(dir.clone());
        assert_eq!(root.view_of().as_deref(), Some("/run/steady"));
        // An operator's (uid 65534's) marker is not steadyd's.
        std::os::unix::fs::lchown(&marker, Some(65534), None).unwrap();
        assert_eq!(root.view_of(), None);
        assert_eq!(root.refuse_view(), Ok(()));
        std::fs::remove_dir_all(&dir).unwrap();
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
