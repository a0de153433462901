//! The RT thread's allocator: small blocks come from the fixed pools and never reach the
//! system allocator; what the pools cannot serve is counted, not hidden.

use steady_daemon::alloc_count::{
    CountingAllocator, thread_pool_allocations, thread_system_calls, use_rt_pool,
};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// One pooled thread at a time, as in steadyd (the pools are process-wide).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn a_pooled_thread_serves_iceoryx2_sized_blocks_without_the_system_allocator() {
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    std::thread::spawn(|| {
        use_rt_pool();
        let (sys0, pool0) = (thread_system_calls(), thread_pool_allocations());
        for i in 0..10_000u64 {
            // iceoryx2's per-publish block: 48 bytes, allocated and freed in one call.
            let b = Box::new([i; 6]);
            std::hint::black_box(&b);
        }
        // A growing Vec moves between classes by realloc.
        let mut v: Vec<u8> = Vec::with_capacity(16);
        v.extend(std::iter::repeat_n(7u8, 3000));
        assert!(v.iter().all(|&x| x == 7), "realloc lost the contents");
        drop(v);
        assert_eq!(
            thread_system_calls() - sys0,
            0,
            "the system allocator was called"
        );
        assert!(thread_pool_allocations() - pool0 >= 10_000);
        // Past the largest class: served by the system, and counted.
        let big = vec![0u8; 64 * 1024];
        std::hint::black_box(&big);
        drop(big);
        assert_eq!(
            thread_system_calls() - sys0,
            2,
            "one allocation and one free"
        );
    })
    .join()
    .unwrap();
}

#[test]
fn pooled_blocks_freed_on_another_thread_return_to_the_pool() {
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let blocks: Vec<Box<[u64; 6]>> = std::thread::spawn(|| {
        use_rt_pool();
        (0..40u64).map(|i| Box::new([i; 6])).collect::<Vec<_>>()
    })
    .join()
    .unwrap();
    assert!(blocks.iter().enumerate().all(|(i, b)| b[5] == i as u64));
    drop(blocks);
    // All 64 small blocks are free again: a pooled thread takes 64 without the system.
    std::thread::spawn(|| {
        use_rt_pool();
        let sys0 = thread_system_calls();
        let held: Vec<Box<[u64; 6]>> = (0..60u64).map(|i| Box::new([i; 6])).collect();
        // The Vec's own buffer (60 x 8 B) comes from the medium class.
        assert_eq!(thread_system_calls() - sys0, 0);
        drop(held);
    })
    .join()
    .unwrap();
}
