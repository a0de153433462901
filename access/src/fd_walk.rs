//! Changing a file's group and mode by what was opened, never by a name looked up again
//!. The operator group may rename and replace entries in the root
//! (mode 2770): a walk that checks a path, then changes it by name, can be led out of the
//! root by a directory swapped for a symbolic link in between, or made to change the
//! file a link points to. Here every directory is opened relative to its parent's
//! descriptor without following links, every entry is opened O_PATH without following
//! links and checked through its descriptor (fstat), and changed through it
//! (`/proc/self/fd/N` names exactly the opened inode).

use std::ffi::CString;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::ffi::OsStrExt;
use std::path::Path;

/// A directory, opened without following a link.
pub(crate) struct Dir(OwnedFd);

/// An entry of a directory, opened O_PATH without following a link, and what it is.
pub(crate) struct Entry {
    fd: OwnedFd,
    pub stat: libc::stat,
}

fn cstr(bytes: &[u8]) -> std::io::Result<CString> {
    CString::new(bytes).map_err(|_| std::io::Error::from(std::io::ErrorKind::InvalidInput))
}

fn checked(fd: libc::c_int) -> std::io::Result<OwnedFd> {
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: a descriptor just returned by the kernel, owned by nobody else.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

const DIR_FLAGS: libc::c_int =
    libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC;

impl Dir {
    /// `path` itself must not be a link.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let c = cstr(path.as_os_str().as_bytes())?;
        // SAFETY: a NUL-terminated path.
        checked(unsafe { libc::open(c.as_ptr(), DIR_FLAGS) }).map(Self)
    }

    /// The names in it, read through its descriptor.
    pub fn names(&self) -> Vec<std::ffi::OsString> {
        std::fs::read_dir(self.proc_path())
            .map(|entries| entries.flatten().map(|e| e.file_name()).collect())
            .unwrap_or_default()
    }

    /// The entry `name`, as it is now; a link is opened as the link, never followed.
    pub fn entry(&self, name: &std::ffi::OsStr) -> std::io::Result<Entry> {
        let c = cstr(name.as_bytes())?;
        // SAFETY: a descriptor of ours and a NUL-terminated name.
        let fd = checked(unsafe {
            libc::openat(
                self.0.as_raw_fd(),
                c.as_ptr(),
                libc::O_PATH | libc::O_NOFOLLOW | libc::O_CLOEXEC,
            )
        })?;
        // SAFETY: a zeroed stat for fstat to fill, on a descriptor of ours.
        let mut stat: libc::stat = unsafe { std::mem::zeroed() };
        if unsafe { libc::fstat(fd.as_raw_fd(), &mut stat) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(Entry { fd, stat })
    }

    /// A system directory (`/dev/shm`, which may itself be a link to `/run/shm`): its
    /// entries are still opened without following links.
    pub fn open_system(path: &Path) -> std::io::Result<Self> {
        let c = cstr(path.as_os_str().as_bytes())?;
        // SAFETY: a NUL-terminated path.
        checked(unsafe { libc::open(c.as_ptr(), DIR_FLAGS & !libc::O_NOFOLLOW) }).map(Self)
    }

    fn proc_path(&self) -> String {
        format!("/proc/self/fd/{}", self.0.as_raw_fd())
    }
}

impl Entry {
    /// The directory this entry is, reopened through its own descriptor: exactly the
    /// inode that was checked, whatever its name now stands for.
    pub fn as_dir(&self) -> std::io::Result<Dir> {
        // SAFETY: an O_PATH descriptor of ours, used as the directory to open "." in.
        checked(unsafe { libc::openat(self.fd.as_raw_fd(), c".".as_ptr(), DIR_FLAGS) }).map(Dir)
    }

    pub fn is_link(&self) -> bool {
        self.stat.st_mode & libc::S_IFMT == libc::S_IFLNK
    }

    pub fn is_dir(&self) -> bool {
        self.stat.st_mode & libc::S_IFMT == libc::S_IFDIR
    }

    pub fn is_socket(&self) -> bool {
        self.stat.st_mode & libc::S_IFMT == libc::S_IFSOCK
    }

    /// Changes the group of exactly this inode.
    pub fn set_group(&self, gid: u32) -> bool {
        let empty = c"";
        // SAFETY: a descriptor of ours; AT_EMPTY_PATH acts on it.
        unsafe {
            libc::fchownat(
                self.fd.as_raw_fd(),
                empty.as_ptr(),
                u32::MAX,
                gid,
                libc::AT_EMPTY_PATH,
            ) == 0
        }
    }

    /// Changes the mode of exactly this inode (never a link's target: links are skipped
    /// before this is called).
    pub fn set_mode(&self, mode: u32) -> bool {
        let Ok(path) = cstr(format!("/proc/self/fd/{}", self.fd.as_raw_fd()).as_bytes()) else {
            return false;
        };
        // SAFETY: a NUL-terminated path naming our own descriptor.
        unsafe { libc::chmod(path.as_ptr(), mode) == 0 }
    }
}
