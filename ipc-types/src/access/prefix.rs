//! Shared-memory prefixes drawn at random and kept in their root (issue 28, hazard 7).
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
/// if there is none. A file there that is not a prefix of the owner's is removed first,
/// and said so.
pub(crate) fn kept_or_drawn(dir: &Path, tag: &str, mode: u32) -> std::io::Result<String> {
    if let Some(prefix) = kept(dir, tag) {
        return Ok(prefix);
    }
    let file = dir.join(PREFIX_FILE);
    if std::fs::symlink_metadata(&file).is_ok() {
        // Linked whole by a process that drew it since our look (steadyd and the plant
        // start together): theirs, not a stranger's.
        if let Some(prefix) = kept(dir, tag) {
            return Ok(prefix);
        }
        eprintln!(
            "steady: {} is not a prefix of this root's owner: removed, a new one drawn",
            file.display()
        );
        std::fs::remove_file(&file)?;
    }
    let mut bytes = [0u8; 8];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))?;
    let drawn = format!(
        "{tag}{}_",
        bytes.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let partial = dir.join(format!(".{PREFIX_FILE}.{}", std::process::id()));
    let _ = std::fs::remove_file(&partial);
    let mut out = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .custom_flags(libc::O_NOFOLLOW)
        .open(&partial)?;
    out.write_all(drawn.as_bytes())?;
    out.sync_data()?;
    // Whole or not at all; a prefix another process (steadyd or the plant) linked first wins.
    let linked = std::fs::hard_link(&partial, &file);
    let _ = std::fs::remove_file(&partial);
    match linked {
        Ok(()) => Ok(drawn),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => kept(dir, tag)
            .ok_or_else(|| std::io::Error::other(format!("{} holds no prefix", file.display()))),
        Err(e) => Err(e),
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
}
