//! Shared-memory prefixes drawn at random and kept in their root.
//! iceoryx2 names every file in `/dev/shm`, a folder every local user may write in, from
//! its prefix and names fixed by iceoryx2 (the global node registry above all). A prefix
//! hashed from the root's path could be computed by anyone, who could then create those
//! names first and block every start. A random prefix kept inside the root, which only its
//! owner and group may enter, cannot be known by anyone else.

use std::io::Write;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::Path;

/// The file in a root that holds its prefix.
pub const PREFIX_FILE: &str = "prefix";

/// `tag`, 16 hex digits, `_`: the prefix `text` holds, if it is one.
pub(crate) fn valid(text: &str, tag: &str) -> Option<String> {
    let t = text.trim();
    let hex = t.strip_prefix(tag)?.strip_suffix('_')?;
    (hex.len() == 16 && hex.chars().all(|c| c.is_ascii_hexdigit())).then(|| t.to_string())
}

/// The prefix kept in `dir`, if its file is a plain file of the directory's owner (an
/// operator may write in a group root; a prefix of theirs does not count).
pub(crate) fn kept(dir: &Path, tag: &str) -> Option<String> {
    let owner = std::fs::symlink_metadata(dir).ok()?.uid();
    let file = dir.join(PREFIX_FILE);
    let meta = std::fs::symlink_metadata(&file).ok()?;
    if !meta.is_file() || meta.uid() != owner {
        return None;
    }
    valid(&std::fs::read_to_string(file).ok()?, tag)
}

/// For the root's owner: the prefix kept in `dir`, drawn and written first (mode `mode`)
/// if there is none. A file there that is not a prefix of the owner's is replaced, and
/// said so.
pub(crate) fn kept_or_drawn(dir: &Path, tag: &str, mode: u32) -> std::io::Result<String> {
    if let Some(prefix) = kept(dir, tag) {
        return Ok(prefix);
    }
    let file = dir.join(PREFIX_FILE);
    if std::fs::symlink_metadata(&file).is_err() {
        // None yet: linked whole, and a prefix another process (steadyd or the plant)
        // linked first wins.
        let partial = write_partial(dir, tag, mode)?;
        let linked = std::fs::hard_link(&partial.0, &file);
        let _ = std::fs::remove_file(&partial.0);
        return match linked {
            Ok(()) => Ok(partial.1),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                kept(dir, tag).map_or_else(|| kept_or_drawn_replacing(dir, tag, mode), Ok)
            }
            Err(e) => Err(e),
        };
    }
    kept_or_drawn_replacing(dir, tag, mode)
}

/// A file that is not the owner's prefix is there: replaced in one step (rename), under
/// the directory's lock so that steadyd and the plant, starting together, agree.
fn kept_or_drawn_replacing(dir: &Path, tag: &str, mode: u32) -> std::io::Result<String> {
    let _lock = DirLock::take(dir);
    if let Some(prefix) = kept(dir, tag) {
        return Ok(prefix);
    }
    let file = dir.join(PREFIX_FILE);
    eprintln!(
        "steady: {} is not a prefix of this root's owner: replaced by a new one",
        file.display()
    );
    let (partial, drawn) = write_partial(dir, tag, mode)?;
    let renamed = std::fs::rename(&partial, &file);
    if renamed.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    renamed.map(|()| drawn)
}

/// A new prefix written whole to a file of this process's: (its path, the prefix).
fn write_partial(
    dir: &Path,
    tag: &str,
    mode: u32,
) -> std::io::Result<(std::path::PathBuf, String)> {
    let mut bytes = [0u8; 8];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))?;
    let drawn = format!(
        "{tag}{}_",
        bytes.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    // Named by this process and the draw, so that no two drawers share it.
    let partial = dir.join(format!(".{PREFIX_FILE}.{}.{drawn}", std::process::id()));
    let mut out = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&partial)?;
    out.write_all(drawn.as_bytes())?;
    out.sync_data()?;
    Ok((partial, drawn))
}

/// flock on the directory, for at most 2 s: a group member who holds it for ever (the
/// group may open the root) delays the start by that, never blocks it. Held while the
/// descriptor lives (closing it unlocks).
struct DirLock {
    _held: Option<std::fs::File>,
}

impl DirLock {
    fn take(dir: &Path) -> Self {
        use std::os::fd::AsRawFd;
        let Ok(file) = std::fs::File::open(dir) else {
            return Self { _held: None };
        };
        let since = std::time::Instant::now();
        while since.elapsed() < std::time::Duration::from_secs(2) {
            // SAFETY: flock on a descriptor this function owns.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0 {
                return Self { _held: Some(file) };
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        eprintln!(
            "steady: {} stayed locked by another process for 2 s: going on without the lock",
            dir.display()
        );
        Self { _held: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefix_is_drawn_once_kept_and_only_the_owners_counts() {
        let dir = std::env::temp_dir().join(format!("steady-prefix-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(kept(&dir, "stdy"), None);
        let drawn = kept_or_drawn(&dir, "stdy", 0o640).unwrap();
        assert!(valid(&drawn, "stdy").is_some(), "{drawn}");
        assert_eq!(kept_or_drawn(&dir, "stdy", 0o640).unwrap(), drawn);
        assert_eq!(kept(&dir, "stdy").as_deref(), Some(drawn.as_str()));
        // Another tag's reader does not take it; a broken file is replaced.
        assert_eq!(kept(&dir, "stdr"), None);
        std::fs::write(dir.join(PREFIX_FILE), "stdy12_").unwrap();
        let redrawn = kept_or_drawn(&dir, "stdy", 0o640).unwrap();
        assert_ne!(redrawn, drawn);
        assert!(valid("stdy0123456789abcdeg_", "stdy").is_none());
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } == 0 {
            std::os::unix::fs::lchown(dir.join(PREFIX_FILE), Some(65534), None).unwrap();
            assert_eq!(kept(&dir, "stdy"), None, "a file of another user's");
            assert_ne!(kept_or_drawn(&dir, "stdy", 0o640).unwrap(), redrawn);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// steadyd and the plant start together on a root whose prefix file is broken (or an
    /// operator's): both replace it, and both must end with the one that is kept.
    #[test]
    fn drawers_racing_over_a_broken_file_agree_on_one_prefix() {
        let dir = std::env::temp_dir().join(format!("steady-prefix-race-{}", std::process::id()));
        for round in 0..20 {
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            if round % 2 == 0 {
                std::fs::write(dir.join(PREFIX_FILE), "not a prefix").unwrap();
            }
            let drawers: Vec<_> = (0..6)
                .map(|_| {
                    let dir = dir.clone();
                    std::thread::spawn(move || kept_or_drawn(&dir, "stdy", 0o640).unwrap())
                })
                .collect();
            let got: Vec<String> = drawers.into_iter().map(|d| d.join().unwrap()).collect();
            let kept_now = kept(&dir, "stdy").unwrap();
            assert!(
                got.iter().all(|p| *p == kept_now),
                "round {round}: {got:?}, kept {kept_now}"
            );
            // No partial file is left behind.
            let names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
            assert_eq!(names.len(), 1, "round {round}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
