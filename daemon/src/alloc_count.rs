//! steadyd's global allocator. Every allocation adds one to a per-thread counter, so the
//! RT thread can prove it allocates nothing per cycle of its own and tell its own
//! allocations from those inside iceoryx2 calls. iceoryx2 0.10 allocates one 48-byte
//! block per publish (a loaned sample's shared state, freed by `send`) and more when a
//! port connects; no API path avoids it. A thread that calls [`use_rt_pool`] has every
//! block up to 4 KiB served from fixed, pre-touched pools here instead, so that it never
//! calls the system allocator (malloc's locks, brk, mmap) once it runs; what the pools
//! cannot serve falls back to the system and is counted, so a test can require zero.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicU64, Ordering};

pub struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static SYSTEM_CALLS: Cell<u64> = const { Cell::new(0) };
    static POOL_ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
    static USE_POOL: Cell<bool> = const { Cell::new(false) };
}

/// One size class: `N` blocks of `SIZE` bytes, a bit each in `used` (N <= 64). Lock-free:
/// a block is taken by setting its bit and given back by clearing it, from any thread.
#[repr(C, align(64))]
struct Class<const SIZE: usize, const N: usize> {
    blocks: UnsafeCell<[[u8; SIZE]; N]>,
    used: AtomicU64,
}

// SAFETY: a block's bytes are only touched by the one owner that won its bit.
unsafe impl<const SIZE: usize, const N: usize> Sync for Class<SIZE, N> {}

impl<const SIZE: usize, const N: usize> Class<SIZE, N> {
    const fn new() -> Self {
        Self {
            blocks: UnsafeCell::new([[0; SIZE]; N]),
            used: AtomicU64::new(0),
        }
    }

    fn base(&self) -> usize {
        self.blocks.get() as usize
    }

    fn contains(&self, ptr: *mut u8) -> bool {
        let p = ptr as usize;
        p >= self.base() && p < self.base() + SIZE * N
    }

    fn fits(layout: &Layout) -> bool {
        layout.size() <= SIZE && layout.align() <= 64
    }

    fn take(&self) -> Option<*mut u8> {
        let all = if N == 64 { u64::MAX } else { (1u64 << N) - 1 };
        let mut used = self.used.load(Ordering::Relaxed);
        loop {
            let free = !used & all;
            if free == 0 {
                return None;
            }
            let bit = free.trailing_zeros() as usize;
            match self.used.compare_exchange_weak(
                used,
                used | (1 << bit),
                Ordering::Acquire,
                Ordering::Relaxed,
            ) {
                Ok(_) => return Some((self.base() + bit * SIZE) as *mut u8),
                Err(now) => used = now,
            }
        }
    }

    fn give_back(&self, ptr: *mut u8) {
        let bit = (ptr as usize - self.base()) / SIZE;
        self.used.fetch_and(!(1 << bit), Ordering::Release);
    }
}

// Sizes seen on the RT thread: 48 B per publish, 16-24 B per WaitSet wake, up to a few
// hundred bytes and a few KiB when a port connects. Blocks are 64-byte aligned.
static SMALL: Class<64, 64> = Class::new();
static MEDIUM: Class<512, 64> = Class::new();
static LARGE: Class<4096, 32> = Class::new();

fn pool_take(layout: &Layout) -> Option<*mut u8> {
    if Class::<64, 64>::fits(layout)
        && let Some(p) = SMALL.take()
    {
        return Some(p);
    }
    if Class::<512, 64>::fits(layout)
        && let Some(p) = MEDIUM.take()
    {
        return Some(p);
    }
    if Class::<4096, 32>::fits(layout) {
        return LARGE.take();
    }
    None
}

/// The pool's block size for `ptr`, if the pools own it.
fn pool_block(ptr: *mut u8) -> Option<usize> {
    if SMALL.contains(ptr) {
        Some(64)
    } else if MEDIUM.contains(ptr) {
        Some(512)
    } else if LARGE.contains(ptr) {
        Some(4096)
    } else {
        None
    }
}

fn pool_give_back(ptr: *mut u8) {
    if SMALL.contains(ptr) {
        SMALL.give_back(ptr);
    } else if MEDIUM.contains(ptr) {
        MEDIUM.give_back(ptr);
    } else {
        LARGE.give_back(ptr);
    }
}

fn bump(counter: &'static std::thread::LocalKey<Cell<u64>>) {
    let _ = counter.try_with(|c| c.set(c.get() + 1));
}

fn pooled() -> bool {
    USE_POOL.try_with(Cell::get).unwrap_or(false)
}

// SAFETY: pool blocks are disjoint, aligned to 64 and at least the layout's size; all
// other requests go to the system allocator with their own layout. The thread-locals are
// const-initialised Cells that never allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump(&ALLOCATIONS);
        if pooled() {
            if let Some(p) = pool_take(&layout) {
                bump(&POOL_ALLOCATIONS);
                return p;
            }
            bump(&SYSTEM_CALLS);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { self.alloc(layout) };
        if !p.is_null() {
            // SAFETY: a block of at least layout.size() bytes that we just took.
            unsafe { std::ptr::write_bytes(p, 0, layout.size()) };
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if pool_block(ptr).is_some() {
            pool_give_back(ptr);
            return;
        }
        if pooled() {
            bump(&SYSTEM_CALLS);
        }
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let in_pool = pool_block(ptr);
        if !pooled() && in_pool.is_none() {
            bump(&ALLOCATIONS);
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        if let Some(block) = in_pool
            && new_size <= block
        {
            return ptr;
        }
        // Move: a new block (pool or system, counted by alloc), copy, free the old one.
        let Ok(new_layout) = Layout::from_size_align(new_size, layout.align()) else {
            return std::ptr::null_mut();
        };
        let new = unsafe { self.alloc(new_layout) };
        if !new.is_null() {
            // SAFETY: both blocks hold at least min(old, new) bytes and do not overlap.
            unsafe { std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size)) };
            unsafe { self.dealloc(ptr, layout) };
        }
        new
    }
}

/// From now on the calling thread's blocks come from the pools: called once, by the one
/// RT thread, before any block is taken (the pools are process-wide). The pools' pages
/// are touched first, so that no block faults a page in later even
/// where mlockall was refused.
pub fn use_rt_pool() {
    fn touch<const SIZE: usize, const N: usize>(class: &Class<SIZE, N>) {
        if class.used.load(Ordering::Acquire) != 0 {
            return; // in use already: its pages are there
        }
        for offset in (0..SIZE * N).step_by(4096) {
            // SAFETY: inside the class's array, no block handed out yet (checked above,
            // and only this thread takes blocks).
            unsafe { std::ptr::write_volatile((class.base() + offset) as *mut u8, 0) };
        }
    }
    touch(&SMALL);
    touch(&MEDIUM);
    touch(&LARGE);
    let _ = USE_POOL.try_with(|c| c.set(true));
}

/// Allocations made so far by the calling thread.
#[inline]
pub fn thread_allocations() -> u64 {
    ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}

/// Calls into the system allocator (allocate, free, grow) made by the calling thread
/// while it used the pools.
#[inline]
pub fn thread_system_calls() -> u64 {
    SYSTEM_CALLS.try_with(Cell::get).unwrap_or(0)
}

/// Blocks the pools served the calling thread.
#[inline]
pub fn thread_pool_allocations() -> u64 {
    POOL_ALLOCATIONS.try_with(Cell::get).unwrap_or(0)
}
