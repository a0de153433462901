//! Allocation accounting on the RT thread after warm-up (iceoryx2 connects lazily in
//! the first cycles).

use crate::alloc_count::{thread_allocations, thread_pool_allocations, thread_system_calls};

#[derive(Default)]
pub struct AllocAccount {
    /// Allocations inside IPC calls since warm-up.
    pub ipc: u64,
    /// (allocations, system calls, pool blocks, cycle) at warm-up.
    from: Option<(u64, u64, u64, u64)>,
}

impl AllocAccount {
    const WARM_UP_CYCLES: u64 = 1000;

    pub fn tick(&mut self, cycle: u64) {
        if self.from.is_none() && cycle >= Self::WARM_UP_CYCLES {
            self.from = Some((
                thread_allocations(),
                thread_system_calls(),
                thread_pool_allocations(),
                cycle,
            ));
            self.ipc = 0;
        }
    }

    /// Runs an IPC call, its allocations counted apart from the project's.
    #[inline]
    pub fn ipc<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let a0 = thread_allocations();
        let r = f();
        self.ipc += thread_allocations() - a0;
        r
    }

    /// (system allocator calls, pool blocks) since warm-up.
    pub fn since_warm_up(&self) -> (u64, u64) {
        self.from.map_or((0, 0), |(_, s, p, _)| {
            (thread_system_calls() - s, thread_pool_allocations() - p)
        })
    }

    /// (project allocations, cycles measured) since warm-up, at `cycle`.
    pub fn project(&self, cycle: u64) -> (u64, u64) {
        self.from.map_or((0, 0), |(start, _, _, from_cycle)| {
            (thread_allocations() - start - self.ipc, cycle - from_cycle)
        })
    }
}
