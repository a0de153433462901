//! The service thread under client load: threads hammering `status`
//! while a set-point is sent and a fault is injected. Before: requests timed out, 42 % of
//! the stats records were dropped, the black box of a fault at cycle 12 800 held cycles
//! 8 619-10 617, and a set-point that "timed out" was applied. Counts, not timings.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::*;
use steady_tests::{Rig, unique_prefix};

const HAMMERS: usize = 4;

#[derive(Default)]
struct Counts {
    ok: AtomicU64,
    rate_limited: AtomicU64,
    /// Any other answer: there must be none.
    other: AtomicU64,
    /// No answer within the client's 2 s: there must be none.
    unanswered: AtomicU64,
}

fn hammer(names: ServiceNames, running: Arc<AtomicBool>, counts: Arc<Counts>) {
    let clients = Clients::new(&names, Duration::from_secs(2)).unwrap();
    while running.load(Ordering::Relaxed) {
        match clients.request(&Command::Status) {
            Ok(s) if s.result == result_code::OK => &counts.ok,
            Ok(s)
                if s.result == result_code::RATE_LIMITED
                    && s.reason.text().contains("requests/s") =>
            {
                &counts.rate_limited
            }
            Ok(_) => &counts.other,
            Err(_) => &counts.unanswered,
        }
        .fetch_add(1, Ordering::Relaxed);
    }
}

#[test]
fn status_load_leaves_replies_truthful_stats_whole_and_the_black_box_on_its_fault() {
    let prefix = unique_prefix("service-load");
    // Production timing: the free-running plant as steadyctl up starts it (the black box's
    // ramp needs a loop that runs on without the plant, which lockstep does not).
    let mut rig = Rig::start_with_prefix(
        &prefix,
        &["--clock", "free", "--priority", "80"],
        &["--clock", "free"],
    );
    let blackbox = std::env::temp_dir().join(format!("steady-blackbox-{prefix}"));
    let held = rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let before = rig.clients.stats(false, None).unwrap();

    let running = Arc::new(AtomicBool::new(true));
    let counts = Arc::new(Counts::default());
    let hammers: Vec<_> = (0..HAMMERS)
        .map(|_| {
            let (names, running, counts) =
                (rig.names.clone(), Arc::clone(&running), Arc::clone(&counts));
            std::thread::spawn(move || hammer(names, running, counts))
        })
        .collect();
    let c0 = held.cycle;
    rig.wait_until(Duration::from_secs(30), |s| s.cycle > c0 + 2000);

    // A set-point under load: its reply says what happened, and the state agrees.
    let target_m = [
        held.set_point_m[0] + 0.005,
        held.set_point_m[1],
        held.set_point_m[2],
    ];
    let reply = rig
        .clients
        .request(&Command::SetPoint {
            target_m: target_m.into(),
            over_s: Some(0.5),
        })
        .expect("the set-point is answered");
    assert_eq!(reply.result, result_code::OK, "{}", reply.reason.text());
    assert_eq!(
        reply.set_point_m, target_m,
        "the reply shows the new set-point"
    );
    std::thread::sleep(Duration::from_millis(200));
    let applied = rig.status();
    assert_eq!(applied.set_point_m, target_m);
    rig.wait_until(Duration::from_secs(30), |s| s.cycle > applied.cycle + 1000);

    // A fault under load: the plant dies, the stale fault latches. One the host caused
    // before it (a loop held off its core past the timeout) leaves nothing to judge.
    if !rig.no_fault_of_steady(&rig.status()) {
        running.store(false, Ordering::Relaxed);
        return;
    }
    let plant = rig.plant.take().unwrap();
    plant.signal(libc::SIGKILL);
    let _ = plant.wait(Duration::from_secs(5));
    let faulted = rig.wait_until(Duration::from_secs(5), |s| s.mode == Mode::Fault as u32);
    let file = blackbox.join(format!("blackbox-cycle{}.csv", faulted.fault_cycle));
    let since = Instant::now();
    while !file.exists() {
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "no {}",
            file.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    running.store(false, Ordering::Relaxed);
    for h in hammers {
        h.join().unwrap();
    }
    let after = rig.clients.stats(false, None).unwrap();

    let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
    eprintln!(
        "status under load: {} answered, {} rate limited, {} other, {} unanswered; stats records {} -> {} cycles, dropped {} -> {}",
        n(&counts.ok),
        n(&counts.rate_limited),
        n(&counts.other),
        n(&counts.unanswered),
        before.cycles,
        after.cycles,
        before.dropped_records,
        after.dropped_records
    );
    assert_eq!(n(&counts.unanswered), 0, "requests without an answer");
    assert_eq!(n(&counts.other), 0, "answers neither OK nor rate limited");
    assert!(n(&counts.ok) > 1000, "{} answered", n(&counts.ok));
    // Every cycle's timing record reached the statistics (the queue holds 10 s).
    assert!(after.cycles > before.cycles + 3000);
    assert_eq!(
        after.dropped_records, before.dropped_records,
        "stats records dropped"
    );

    // The black box holds the fault's cycle, 1 000 before it and the ramp after it.
    let cycles: Vec<u64> = steady_tests::Csv::read(&file).column("cycle");
    assert!(
        cycles.windows(2).all(|w| w[1] == w[0] + 1),
        "cycles not consecutive"
    );
    let f = faulted.fault_cycle;
    assert!(
        cycles.contains(&f),
        "no fault cycle {f} in {}..{}",
        cycles[0],
        cycles[cycles.len() - 1]
    );
    assert!(
        cycles[0] + 1000 <= f,
        "{} cycles before the fault",
        f - cycles[0]
    );
    assert!(*cycles.last().unwrap() >= f + 200, "the ramp is not in it");
    let _ = std::fs::remove_dir_all(&blackbox);
    drop(rig);
}
