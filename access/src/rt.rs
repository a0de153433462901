//! The loop's own root: the services between steadyd's RT thread and the plant (encoder
//! samples, DAC commands, their wake-ups, the plant's calibration) live in a directory of
//! the IPC root that only the service user may enter (mode 0700, never shared with the
//! operator group), under a shared-memory prefix drawn at random and kept in that
//! directory. No client, operator or stranger can open, write, truncate or squat the
//! memory the arm is driven through; clients reach the loop
//! only through the services of the IPC root, which the daemon's and the plant's other
//! threads serve.

use super::{AccessError, Admission, IpcRoot, ipc_root, prefix, prepare_dir};
use std::sync::OnceLock;

/// The loop's directory, inside the IPC root.
pub const RT_DIR: &str = "rt";
/// Its shared-memory prefix starts so (the IPC root's, `stdy`).
const TAG: &str = "stdr";

static RT_ROOT: OnceLock<Result<IpcRoot, AccessError>> = OnceLock::new();

/// The loop's root under the process's IPC root, made and checked on first use.
pub fn rt_root() -> Result<&'static IpcRoot, AccessError> {
    RT_ROOT
        .get_or_init(|| prepare(ipc_root()))
        .as_ref()
        .map_err(Clone::clone)
}

fn prepare(root: &IpcRoot) -> Result<IpcRoot, AccessError> {
    let path = root.path.join(RT_DIR);
    let shown = path.display().to_string();
    match prepare_dir(&path)? {
        Admission::OwnerOnly => {}
        Admission::Group(_) => {
            return Err(AccessError::Io {
                path: shown,
                reason:
                    "admits a group: the loop's directory must be its owner's alone (mode 0700)"
                        .into(),
            });
        }
    }
    let drawn = prefix::kept_or_drawn(&path, TAG, 0o600).map_err(|e| AccessError::Io {
        path: shown,
        reason: format!("no shared-memory prefix: {e}"),
    })?;
    Ok(IpcRoot::with_prefix(path, drawn))
}

/// The loop's shared-memory prefix under the IPC root `root`, if one was drawn: for a
/// tool that removes a root's files (a test's at its end).
pub fn rt_prefix_of(root: &std::path::Path) -> Option<String> {
    prefix::kept(&root.join(RT_DIR), TAG)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loops_root_is_its_owners_alone_with_one_random_prefix() {
        let dir = std::env::temp_dir().join(format!("steady-rt-root-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let root = IpcRoot::at(dir.clone());
        let rt = prepare(&root).unwrap();
        assert_eq!(rt.path, dir.join(RT_DIR));
        use std::os::unix::fs::MetadataExt;
        assert_eq!(std::fs::metadata(&rt.path).unwrap().mode() & 0o777, 0o700);
        assert!(
            prefix::valid(&rt.file_prefix(), TAG).is_some(),
            "{}",
            rt.file_prefix()
        );
        assert_ne!(
            rt.file_prefix(),
            super::super::file_prefix_for(&rt.path),
            "not derived from the path"
        );
        // The second process reads the same prefix.
        assert_eq!(prepare(&root).unwrap().file_prefix(), rt.file_prefix());
        // Another deployment draws another.
        let other = std::env::temp_dir().join(format!("steady-rt-root2-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&other);
        std::fs::create_dir_all(&other).unwrap();
        assert_ne!(
            prepare(&IpcRoot::at(other.clone())).unwrap().file_prefix(),
            rt.file_prefix()
        );
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&rt.path, std::fs::Permissions::from_mode(0o2770)).unwrap();
        assert!(
            prepare(&root).is_err(),
            "a loop root open to a group is refused"
        );
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(&other);
    }
}
