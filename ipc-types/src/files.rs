//! The folders a serving process writes into when asked (the histogram log, the black box):
//! configured, checked writable at start, and written only with new files, never through a
//! link and never over an existing file. A request names a file, never a path.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

/// Why a folder or a file name was refused, naming the setting or the name and the reason.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FilesError {
    #[error("{setting} = {path}: {reason}")]
    Folder {
        setting: &'static str,
        path: String,
        reason: String,
    },
    #[error(
        "file name '{name}' refused: {reason} (give a name of letters, digits, '.', '_' or '-'; the file goes in {folder})"
    )]
    Name {
        name: String,
        folder: String,
        reason: &'static str,
    },
    #[error("{path} already exists: refused (files are never overwritten; pick another name)")]
    Exists { path: String },
    #[error("cannot create {path}: {reason}")]
    Create { path: String, reason: String },
    #[error("{folder} {reason}: refused (remove old files there to write more)")]
    Full { folder: String, reason: String },
}

/// What files asked for by clients may take of a folder and of its disk: they must never
/// fill the disk the black box is written to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Quota {
    /// Entries the folder may hold before a new one is refused.
    pub max_files: usize,
    /// Free space the disk keeps: a new file is refused below it.
    pub reserve_bytes: u64,
}

impl Quota {
    /// The histogram logs of `stats --hdr`: a log is a few kB, so 256 of them are about
    /// a megabyte; 256 MiB stays free for the black boxes and the system.
    pub const HDR_LOGS: Quota = Quota {
        max_files: 256,
        reserve_bytes: 256 << 20,
    };
}

/// A folder checked writable, kept as an absolute path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputDir {
    path: PathBuf,
}

/// The longest file name a request may carry.
pub const MAX_NAME_LEN: usize = 96;

impl OutputDir {
    /// Makes `path` (0750) if missing, refuses a link or a non-folder, and proves it
    /// writable by making and removing a file: a wrong folder fails at start, not at the
    /// first fault.
    pub fn prepare(setting: &'static str, path: &Path) -> Result<Self, FilesError> {
        let shown = path.display().to_string();
        let folder = |reason: String| FilesError::Folder {
            setting,
            path: shown.clone(),
            reason,
        };
        let absolute = if path.is_absolute() {
            path.to_path_buf()
        } else {
            std::env::current_dir()
                .map_err(|e| folder(format!("no working directory: {e}")))?
                .join(path)
        };
        std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o750)
            .create(&absolute)
            .map_err(|e| folder(format!("cannot create it: {e}")))?;
        let meta = std::fs::symlink_metadata(&absolute).map_err(|e| folder(e.to_string()))?;
        if !meta.file_type().is_dir() {
            return Err(folder("is a link or not a folder".into()));
        }
        static PROBES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let probe = absolute.join(format!(".steady-probe-{}-{n}", std::process::id()));
        let _ = std::fs::remove_file(&probe);
        create_new(&probe).map_err(|e| folder(format!("not writable: {e}")))?;
        let _ = std::fs::remove_file(&probe);
        Ok(Self { path: absolute })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where `name` would go, after checking it is a plain file name.
    pub fn file(&self, name: &str) -> Result<PathBuf, FilesError> {
        let refuse = |reason| FilesError::Name {
            name: name.into(),
            folder: self.path.display().to_string(),
            reason,
        };
        if name.is_empty() || name.len() > MAX_NAME_LEN {
            return Err(refuse("must be 1 to 96 bytes"));
        }
        if name.starts_with('.') {
            return Err(refuse("may not start with '.'"));
        }
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
        {
            return Err(refuse("is not a plain file name"));
        }
        Ok(self.path.join(name))
    }

    /// Creates `name` new (O_EXCL, O_NOFOLLOW, 0640): an existing file or a link in its
    /// place is refused, never truncated or followed.
    pub fn create(&self, name: &str) -> Result<(PathBuf, File), FilesError> {
        let path = self.file(name)?;
        let shown = path.display().to_string();
        match create_new(&path) {
            Ok(file) => Ok((path, file)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                Err(FilesError::Exists { path: shown })
            }
            Err(e) => Err(FilesError::Create {
                path: shown,
                reason: e.to_string(),
            }),
        }
    }
}

impl OutputDir {
    /// As `create`, refused when the folder or its disk is past `quota`.
    pub fn create_within(&self, name: &str, quota: Quota) -> Result<(PathBuf, File), FilesError> {
        let full = |reason: String| FilesError::Full {
            folder: self.path.display().to_string(),
            reason,
        };
        let entries = std::fs::read_dir(&self.path)
            .map_err(|e| full(format!("cannot be read ({e})")))?
            .count();
        if entries >= quota.max_files {
            return Err(full(format!("holds {entries} files, the most it may")));
        }
        let free =
            free_bytes(&self.path).map_err(|e| full(format!("has no free-space figure ({e})")))?;
        if free < quota.reserve_bytes {
            return Err(full(format!(
                "is on a disk with {} MiB free, under the {} MiB kept for the black box",
                free >> 20,
                quota.reserve_bytes >> 20
            )));
        }
        self.create(name)
    }

    /// Writes `bytes` as the new file `name`, which appears whole or not at all: a reader
    /// that sees the name (a test, an operator's `tail`) never reads it half written. The
    /// bytes go to a hidden file first, which is then linked under `name` (refused, as
    /// `create`, if `name` exists) and removed.
    pub fn write_new(&self, name: &str, bytes: &[u8]) -> Result<PathBuf, FilesError> {
        let path = self.file(name)?;
        let shown = path.display().to_string();
        let failed = |e: std::io::Error| FilesError::Create {
            path: shown.clone(),
            reason: e.to_string(),
        };
        let hidden = self
            .path
            .join(format!(".{name}.{}.partial", std::process::id()));
        let _ = std::fs::remove_file(&hidden);
        let written = create_new(&hidden).and_then(|mut file| {
            std::io::Write::write_all(&mut file, bytes)?;
            file.sync_data()
        });
        let linked = written.and_then(|()| std::fs::hard_link(&hidden, &path));
        let _ = std::fs::remove_file(&hidden);
        match linked {
            Ok(()) => Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                Err(FilesError::Exists { path: shown })
            }
            Err(e) => Err(failed(e)),
        }
    }
}

/// The bytes an unprivileged user may still write on `path`'s file system.
fn free_bytes(path: &Path) -> std::io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes())?;
    // SAFETY: a NUL-terminated path and a zeroed statvfs for the call to fill.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(st.f_bavail as u64 * st.f_frsize as u64)
}

fn create_new(path: &Path) -> std::io::Result<File> {
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o640)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("steady-files-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_file_written_new_appears_whole_once_and_leaves_nothing_hidden() {
        let dir = scratch("write-new");
        let out = OutputDir::prepare("blackbox_dir", &dir).unwrap();
        let path = out.write_new("box.csv", b"a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        assert_eq!(
            out.write_new("box.csv", b"other"),
            Err(FilesError::Exists {
                path: path.display().to_string()
            })
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n", "kept");
        assert!(matches!(
            out.write_new("../box.csv", b""),
            Err(FilesError::Name { .. })
        ));
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["box.csv"], "only the file itself is left");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_file_is_created_once_and_never_over_an_existing_one_or_through_a_link() {
        let dir = scratch("create");
        let out = OutputDir::prepare("hdr_dir", &dir).unwrap();
        let (path, _) = out.create("timing.hlog").unwrap();
        assert_eq!(path, dir.join("timing.hlog"));
        assert!(matches!(
            out.create("timing.hlog"),
            Err(FilesError::Exists { .. })
        ));
        let victim = dir.join("victim");
        std::fs::write(&victim, "keep").unwrap();
        std::os::unix::fs::symlink(&victim, dir.join("link.hlog")).unwrap();
        assert!(out.create("link.hlog").is_err());
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_path_instead_of_a_name_is_refused_with_the_folder() {
        let dir = scratch("names");
        let out = OutputDir::prepare("hdr_dir", &dir).unwrap();
        for bad in ["/etc/passwd", "../x", "a/b", "", ".hidden", "a b"] {
            let refused = out.file(bad).unwrap_err();
            assert!(
                refused.to_string().contains(&dir.display().to_string()),
                "{refused}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_that_cannot_be_made_is_refused_at_prepare_with_its_setting() {
        let refused = OutputDir::prepare("blackbox_dir", Path::new("/proc/1/nope")).unwrap_err();
        let text = refused.to_string();
        assert!(text.starts_with("blackbox_dir = /proc/1/nope:"), "{text}");
    }
}
