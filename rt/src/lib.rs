//! Real-time plumbing shared by every loop of steady (steadyd's RT thread, steady-plant's
//! loop and the bench's bare loop), so that the OS baseline is the daemon's own pacer
//! with nothing in it: the clock, the absolute-deadline pacer with its overrun policy and
//! phase lock, and the set-up (pinning, mlockall, SCHED_FIFO, PM QoS).

pub mod clock;
pub mod pacer;
pub mod pm_qos;
pub mod profile;
pub mod setup;
pub mod sigbus;

pub use clock::{now_ns, realtime_offset_ns, sleep_until_ns};
pub use pacer::{Pacer, PacerError, Tick};
pub use pm_qos::{PmQosError, PmQosGuard, hold_cpu_dma_latency};
pub use profile::TimingProfile;
pub use setup::{
    PRIORITY_RANGE, PriorityError, RightRefused, check_priority, core_exists, demand_right,
    keep_off_core, lock_memory, pin_to_core, set_fifo_priority, set_thread_nice,
};
