//! Core pinning as the processes use it: a non-RT thread kept off the RT core, and an RT
//! thread pinned to a core its parent's mask excluded.

use steady_rt::{keep_off_core, pin_to_core};

fn current_cpu() -> i32 {
    // SAFETY: sched_getcpu has no preconditions.
    unsafe { libc::sched_getcpu() }
}

#[test]
fn a_thread_kept_off_a_core_can_still_pin_a_child_to_it() {
    // steady runs on two cores at least (the plant and the RT thread each pin one): a
    // machine with fewer cannot run it, nor this test.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert!(cores >= 2, "{cores} core: steady needs two");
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
}

#[test]
fn a_core_that_does_not_exist_is_refused() {
    // A core that does not exist is a refusal, never a crash (it comes from a user's flag).
    assert!(!pin_to_core(1000));
    assert!(!pin_to_core(100_000));
    assert!(!pin_to_core(usize::MAX));
}
