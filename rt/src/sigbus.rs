//! Surviving a shared-memory file cut short under a mapping. A client may truncate its own
//! files (and any file the operator group may write) while steadyd or the plant has them
//! mapped; a read or write past the new end raises SIGBUS, whose default kills the whole
//! process, the loop that holds the arm included. The handler puts
//! an anonymous zero page over the page that faulted and lets the access go on: that
//! connection then reads zeros (no message of steady's has protocol version 0, so each is
//! refused and counted), writes go nowhere, and nothing else changes. Any other SIGBUS
//! (an alignment fault, a page that cannot be replaced) is the default: the process dies.
//!
//! The memory the arm is driven through lives in the loop's own root, which no client can
//! open (`steady_ipc::access::rt_root`); this handler covers what clients can touch.

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

static PAGE_BYTES: AtomicUsize = AtomicUsize::new(0);
static REPLACED: AtomicU64 = AtomicU64::new(0);

/// Installs the handler for the whole process (before its threads start).
pub fn survive_truncated_mappings() -> std::io::Result<()> {
    // SAFETY: sysconf has no preconditions.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
    if page <= 0 {
        return Err(std::io::Error::last_os_error());
    }
    PAGE_BYTES.store(page as usize, Ordering::Relaxed);
    // SAFETY: a zeroed sigaction with a handler of the SA_SIGINFO signature, installed for
    // SIGBUS only.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_sigbus as *const () as usize;
        action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
        libc::sigemptyset(&mut action.sa_mask);
        if libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut()) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// Pages replaced since start: the service threads log a change of it.
pub fn truncated_pages_replaced() -> u64 {
    REPLACED.load(Ordering::Relaxed)
}

extern "C" fn on_sigbus(_signal: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    let page = PAGE_BYTES.load(Ordering::Relaxed);
    // SAFETY: the kernel hands a valid siginfo to an SA_SIGINFO handler.
    let (code, addr) = unsafe { ((*info).si_code, (*info).si_addr() as usize) };
    if code == libc::BUS_ADRERR && addr != 0 && page != 0 {
        let start = addr & !(page - 1);
        // mmap is a plain system call on Linux (no lock, no allocation): safe here in
        // practice, though POSIX does not list it as async-signal-safe.
        // SAFETY: replaces exactly the one page that faulted, which belongs to a mapping
        // whose file has no bytes behind it any more.
        let mapped = unsafe {
            libc::mmap(
                start as *mut libc::c_void,
                page,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_FIXED | libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            )
        };
        if mapped != libc::MAP_FAILED {
            REPLACED.fetch_add(1, Ordering::Relaxed);
            return;
        }
    }
    // Not ours to survive: the default action on the return's re-fault.
    // SAFETY: resetting a disposition is async-signal-safe.
    unsafe { libc::signal(libc::SIGBUS, libc::SIG_DFL) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use std::os::fd::AsRawFd;

    /// A mapped file cut to 0 bytes: the next read of it raises SIGBUS, which now reads a
    /// zero and counts one page, instead of killing the process.
    #[test]
    fn a_read_past_a_truncated_files_end_reads_zero_and_is_counted() {
        survive_truncated_mappings().unwrap();
        let path = std::env::temp_dir().join(format!("steady-sigbus-{}", std::process::id()));
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .unwrap();
        file.write_all(&[7u8; 8192]).unwrap();
        // SAFETY: a shared mapping of the 8 KiB just written.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                8192,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        } as *mut u8;
        assert_ne!(p as *mut libc::c_void, libc::MAP_FAILED);
        // SAFETY: within the mapping.
        assert_eq!(unsafe { std::ptr::read_volatile(p.add(100)) }, 7);
        file.set_len(0).unwrap();
        let before = truncated_pages_replaced();
        // SAFETY: within the mapping; its file is gone, which is what is tested.
        let read = unsafe { std::ptr::read_volatile(p.add(4096 + 100)) };
        assert_eq!(read, 0);
        unsafe { std::ptr::write_volatile(p.add(4096 + 8), 9) };
        assert_eq!(unsafe { std::ptr::read_volatile(p.add(4096 + 8)) }, 9);
        assert_eq!(truncated_pages_replaced(), before + 1);
        // SAFETY: the mapping made above.
        unsafe { libc::munmap(p as *mut libc::c_void, 8192) };
        let _ = std::fs::remove_file(&path);
    }
}
