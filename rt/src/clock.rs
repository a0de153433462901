//! The one clock every loop uses: CLOCK_MONOTONIC, and sleeping until an absolute time on
//! it (never a relative sleep, which drifts).

/// CLOCK_MONOTONIC in nanoseconds.
#[inline]
pub fn now_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns` (never a relative sleep,
/// which would drift), retrying after signals.
#[inline]
pub fn sleep_until_ns(deadline_ns: i64) {
    let ts = libc::timespec {
        tv_sec: deadline_ns / 1_000_000_000,
        tv_nsec: deadline_ns % 1_000_000_000,
    };
    loop {
        // SAFETY: plain syscall with a valid timespec and no remainder pointer.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}
/// CLOCK_REALTIME minus CLOCK_MONOTONIC, ns: a monotonic stamp plus this is wall time
/// (for files and tools that want dates). 0 for a clock before 1970.
pub fn realtime_offset_ns() -> i64 {
    let realtime = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    realtime - now_ns()
}
