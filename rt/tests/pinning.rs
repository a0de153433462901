//! Core pinning as the processes use it: a non-RT thread kept off the RT core, and an RT
//! thread pinned to a core its parent's mask excluded.

use steady_rt::{keep_off_core, pin_to_core};

fn current_cpu() -> i32 {
    // SAFETY: sched_getcpu has no preconditions.
    unsafe { libc::sched_getcpu() }
}

#[test]
fn a_thread_kept_off_a_core_can_still_pin_a_child_to_it() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores < 2 {
        eprintln!("one core: nothing to keep off");
        return;
    }
    std::thread::spawn(|| {
        assert!(keep_off_core(1));
        for _ in 0..100 {
            assert_ne!(current_cpu(), 1, "ran on the core it keeps off");
            std::thread::yield_now();
        }
        std::thread::spawn(|| {
            assert!(pin_to_core(1), "the child could not pin to core 1");
            std::thread::yield_now();
            assert_eq!(current_cpu(), 1);
        })
        .join()
        .unwrap();
    })
    .join()
    .unwrap();
    // A core that does not exist is a refusal, never a crash (it comes from a user's flag).
    assert!(!pin_to_core(1000));
    assert!(!pin_to_core(100_000));
    assert!(!pin_to_core(usize::MAX));
}
