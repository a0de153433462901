//! The loop's own root: the services between steadyd's RT thread and the plant (encoder
//! samples, DAC commands, their wake-ups, the plant's calibration) live in a directory of
//! the IPC root that only the service user may enter (mode 0700, never shared with the
//! operator group), under a shared-memory prefix drawn at random and kept in that
//! directory. No client, operator or stranger can open, write, truncate or squat the
//! memory the arm is driven through (issue 28, hazards 3 and 7); clients reach the loop
//! only through the services of the IPC root, which the daemon's and the plant's other
//! threads serve.

use super::{AccessError, Admission, IpcRoot, ipc_root, prepare_root_for_service};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::sync::OnceLock;

/// The loop's directory, inside the IPC root.
pub const RT_DIR: &str = "rt";
/// The file in it that holds its shared-memory prefix.
const PREFIX_FILE: &str = "prefix";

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
    let mut rt = IpcRoot {
        path,
        file_prefix: String::new(),
    };
    match prepare_root_for_service(&rt)? {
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
    rt.file_prefix = prefix_in(&rt.path).map_err(|e| AccessError::Io {
        path: shown,
        reason: format!("no shared-memory prefix: {e}"),
    })?;
    Ok(rt)
}

/// The prefix kept in `dir`, drawn and written first if there is none: `stdr`, 16 random
/// hex digits, `_`. Whoever of steadyd and the plant comes first draws it; the other
/// reads it.
fn prefix_in(dir: &std::path::Path) -> std::io::Result<String> {
    let file = dir.join(PREFIX_FILE);
    if let Ok(text) = std::fs::read_to_string(&file)
        && let Some(prefix) = valid(&text)
    {
        return Ok(prefix);
    }
    let mut bytes = [0u8; 8];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))?;
    let drawn = format!(
        "stdr{}_",
        bytes.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let partial = dir.join(format!(".{PREFIX_FILE}.{}", std::process::id()));
    let _ = std::fs::remove_file(&partial);
    let mut out = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&partial)?;
    out.write_all(drawn.as_bytes())?;
    out.sync_data()?;
    // Whole or not at all; a prefix another process linked first wins.
    let linked = std::fs::hard_link(&partial, &file);
    let _ = std::fs::remove_file(&partial);
    match linked {
        Ok(()) => Ok(drawn),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let text = std::fs::read_to_string(&file)?;
            valid(&text)
                .ok_or_else(|| std::io::Error::other(format!("{} holds no prefix", file.display())))
        }
        Err(e) => Err(e),
    }
}

/// The loop's shared-memory prefix under the IPC root `root`, if one was drawn: for a
/// tool that removes a root's files (a test's at its end).
pub fn rt_prefix_of(root: &std::path::Path) -> Option<String> {
    valid(&std::fs::read_to_string(root.join(RT_DIR).join(PREFIX_FILE)).ok()?)
}

fn valid(text: &str) -> Option<String> {
    let t = text.trim();
    let hex = t.strip_prefix("stdr")?.strip_suffix('_')?;
    (hex.len() == 16 && hex.chars().all(|c| c.is_ascii_hexdigit())).then(|| t.to_string())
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
        assert!(valid(&rt.file_prefix).is_some(), "{}", rt.file_prefix);
        assert_ne!(
            rt.file_prefix,
            super::super::file_prefix_for(&rt.path),
            "not derived from the path"
        );
        // The second process reads the same prefix.
        assert_eq!(prepare(&root).unwrap().file_prefix, rt.file_prefix);
        // Another deployment draws another.
        let other = std::env::temp_dir().join(format!("steady-rt-root2-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&other);
        std::fs::create_dir_all(&other).unwrap();
        assert_ne!(
            prepare(&IpcRoot::at(other.clone())).unwrap().file_prefix,
            rt.file_prefix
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
