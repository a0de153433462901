//! Real-time set-up: core pinning, SCHED_FIFO and locked memory. Each says plainly when
//! the OS refuses.

/// Pins the calling thread to `core`; false if the core does not exist or pinning failed.
/// Works from a thread whose affinity excludes `core` (the OS checks the core itself).
pub fn pin_to_core(core: usize) -> bool {
    // core_affinity indexes a fixed-size cpu_set_t: a larger id would abort the process.
    core < libc::CPU_SETSIZE as usize
        && core_affinity::set_for_current(core_affinity::CoreId { id: core })
}

/// Asks for SCHED_FIFO at `priority` for the calling thread. Err is the OS's reason.
pub fn set_fifo_priority(priority: i32) -> Result<(), std::io::Error> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sets the scheduling policy of the calling thread only.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::from_raw_os_error(rc))
    }
}

/// Locks current and future pages in memory so the loop never page-faults.
pub fn lock_memory() -> Result<(), std::io::Error> {
    // SAFETY: mlockall has no memory-safety preconditions.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Sets the calling thread's nice value (Linux: per thread). A value below 0 needs
/// CAP_SYS_NICE or an RLIMIT_NICE that allows it; false if the OS refused.
pub fn set_thread_nice(nice: i32) -> bool {
    // SAFETY: gettid and setpriority(2) on this thread's own id; no memory is passed.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        libc::setpriority(libc::PRIO_PROCESS, tid, nice) == 0
    }
}

/// Keeps the calling thread off `core`: its affinity becomes every other online core, so a
/// non-RT thread never competes with the RT thread pinned there. False if there is no
/// other core or the OS refused.
pub fn keep_off_core(core: usize) -> bool {
    let others: Vec<usize> = core_affinity::get_core_ids()
        .unwrap_or_default()
        .into_iter()
        .map(|c| c.id)
        .filter(|&c| c != core && c < libc::CPU_SETSIZE as usize)
        .collect();
    if others.is_empty() {
        return false;
    }
    // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET write inside it; the syscall
    // reads it and sets the calling thread's affinity only.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        for cpu in others {
            libc::CPU_SET(cpu, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
    }
}

/// Whether the machine has `core` (checked at start-up, before pinning). Not the calling
/// thread's mask: a parent's restricted affinity must not hide a core from its children.
pub fn core_exists(core: usize) -> bool {
    // SAFETY: sysconf has no preconditions.
    let configured = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_CONF) };
    configured > 0 && core < configured as usize
}

/// The one rule for a SCHED_FIFO priority in every binary and config: 1 to 99.
pub const PRIORITY_RANGE: std::ops::RangeInclusive<i32> = 1..=99;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{setting} = {priority} is out of range: SCHED_FIFO priorities are 1 to 99")]
pub struct PriorityError {
    pub setting: &'static str,
    pub priority: i32,
}

/// `priority` if it is a SCHED_FIFO priority; `setting` names it in the refusal.
pub fn check_priority(setting: &'static str, priority: i32) -> Result<i32, PriorityError> {
    if PRIORITY_RANGE.contains(&priority) {
        Ok(priority)
    } else {
        Err(PriorityError { setting, priority })
    }
}

/// A real-time right the OS refused (SCHED_FIFO, mlockall) under the strict profile,
/// where the loop must not run without it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{right} refused ({reason}) and the timing profile is strict: not running without it (grant CAP_SYS_NICE and CAP_IPC_LOCK, or rtprio and memlock limits: docs/deployment.md; or use the general profile)"
)]
pub struct RightRefused {
    pub right: String,
    pub reason: String,
}

/// What a refused right means: under the strict profile an error; otherwise one line on
/// stderr (`binary: right refused (reason); fallback`) and false, which the caller shows
/// in its status flags. True when granted.
pub fn demand_right(
    profile: crate::TimingProfile,
    binary: &str,
    right: &str,
    fallback: &str,
    result: Result<(), std::io::Error>,
) -> Result<bool, RightRefused> {
    match (result, profile) {
        (Ok(()), _) => Ok(true),
        (Err(reason), crate::TimingProfile::Strict) => Err(RightRefused {
            right: right.into(),
            reason: reason.to_string(),
        }),
        (Err(reason), crate::TimingProfile::General) => {
            eprintln!("{binary}: {right} refused ({reason}); {fallback}");
            Ok(false)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TimingProfile;

    #[test]
    fn priorities_outside_1_to_99_are_refused_with_the_setting() {
        assert_eq!(check_priority("priority", 80), Ok(80));
        for bad in [0, 100, 200, -1] {
            let e = check_priority("priority", bad).unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("priority = {bad} is out of range: SCHED_FIFO priorities are 1 to 99")
            );
        }
    }

    #[test]
    fn a_refused_right_is_fatal_when_strict_and_a_flag_when_general() {
        let refused = || Err(std::io::Error::from_raw_os_error(libc::EPERM));
        let strict = demand_right(TimingProfile::Strict, "t", "SCHED_FIFO 80", "x", refused());
        assert!(strict.unwrap_err().to_string().starts_with(
            "SCHED_FIFO 80 refused (Operation not permitted (os error 1)) and the timing profile is strict"
        ));
        assert_eq!(
            demand_right(TimingProfile::General, "t", "mlockall", "x", refused()),
            Ok(false)
        );
        assert_eq!(
            demand_right(TimingProfile::Strict, "t", "mlockall", "x", Ok(())),
            Ok(true)
        );
    }
}
