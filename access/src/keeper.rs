//! The thread that shares the files a serving process makes after start with the operator
//! group. iceoryx2 makes a connection's shared memory when a peer arrives, then sets it to
//! 0600: inotify reports both (IN_CREATE, then IN_ATTRIB), and each is answered by sharing
//! that one file. A full pass once a second catches anything else (a node's files).
//! Nothing is done while nothing changes: no scan of /dev/shm every few milliseconds.

use super::fd_walk::Dir;
use super::{IpcRoot, Place, SHM_DIR, euid, share_entry, share_with_group};
use std::ffi::CString;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::ffi::OsStrExt;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long the thread waits for an event before it looks at the stop flag.
const POLL_MS: i32 = 100;
/// The full pass's interval.
const FULL_PASS: Duration = Duration::from_secs(1);

/// Stopped (and joined) when dropped.
pub struct Keeper {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Keeper {
    /// Keeps `root`'s files shared. None when the root admits its owner only (nothing to
    /// share) or no thread could start.
    pub fn start(root: &IpcRoot, admission: super::Admission) -> Option<Self> {
        let super::Admission::Group(gid) = admission else {
            return None;
        };
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let root = root.clone();
        let thread = std::thread::Builder::new()
            .name("ipc-share".into())
            .spawn(move || keep(&root, gid, &flag))
            .ok()?;
        Some(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Keeper {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// An inotify descriptor watching `/dev/shm` for new files and mode changes; None if the
/// OS refuses (the full pass alone then keeps the files shared).
fn watch_shared_memory() -> Option<OwnedFd> {
    // SAFETY: inotify_init1 has no preconditions; the descriptor is owned from here on.
    let fd = unsafe { libc::inotify_init1(libc::IN_CLOEXEC | libc::IN_NONBLOCK) };
    if fd < 0 {
        return None;
    }
    // SAFETY: fd is a descriptor this function just opened.
    let fd = unsafe { OwnedFd::from_raw_fd(fd) };
    let dir = CString::new(SHM_DIR).ok()?;
    // SAFETY: dir is NUL-terminated and outlives the call.
    let watch = unsafe {
        libc::inotify_add_watch(
            fd.as_raw_fd(),
            dir.as_ptr(),
            libc::IN_CREATE | libc::IN_ATTRIB,
        )
    };
    (watch >= 0).then_some(fd)
}

fn keep(root: &IpcRoot, gid: u32, stop: &AtomicBool) {
    let me = euid();
    let inotify = watch_shared_memory();
    let mut events = [0u8; 4096];
    let mut last_pass = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        match &inotify {
            Some(fd) => {
                let mut poll = libc::pollfd {
                    fd: fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                };
                // SAFETY: one valid pollfd.
                let ready = unsafe { libc::poll(&mut poll, 1, POLL_MS) };
                if ready > 0 {
                    // SAFETY: the buffer's length is passed; the descriptor is non-blocking.
                    let n = unsafe {
                        libc::read(fd.as_raw_fd(), events.as_mut_ptr().cast(), events.len())
                    };
                    if n > 0 {
                        share_named(&events[..n as usize], &root.file_prefix(), me, gid);
                    }
                }
            }
            None => std::thread::sleep(Duration::from_millis(POLL_MS as u64)),
        }
        if last_pass.elapsed() >= FULL_PASS {
            share_with_group(root, gid);
            last_pass = Instant::now();
        }
    }
}

/// Shares each file an inotify event names, if it carries the root's prefix.
fn share_named(buffer: &[u8], prefix: &str, me: u32, gid: u32) {
    const HEADER: usize = std::mem::size_of::<libc::inotify_event>();
    let mut at = 0;
    while at + HEADER <= buffer.len() {
        // SAFETY: HEADER bytes are in the buffer; read_unaligned copes with any alignment.
        let event: libc::inotify_event =
            unsafe { std::ptr::read_unaligned(buffer[at..].as_ptr().cast()) };
        let name_start = at + HEADER;
        let name_end = (name_start + event.len as usize).min(buffer.len());
        let name = &buffer[name_start..name_end];
        let name = &name[..name.iter().position(|b| *b == 0).unwrap_or(name.len())];
        if name.starts_with(prefix.as_bytes())
            && let Ok(shm) = Dir::open_system(Path::new(SHM_DIR))
        {
            let name = std::ffi::OsStr::from_bytes(name);
            if let Ok(entry) = shm.entry(name) {
                share_entry(name, &entry, me, gid, Place::SharedMemory);
            }
        }
        at = name_end;
    }
}
