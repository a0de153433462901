//! The free-running loop on one clock, as `steadyctl up` runs it: the plant's sample starts
//! each daemon cycle (event, the default) or a timer phase-locked to it (phase). These check
//! behaviour only (cycles match ticks, counts add up, nothing faults or allocates); the
//! timing figures (wake latency, stale fraction) are `steadyctl bench`'s and
//! docs/performance.md's, since a test must not fail because the host stalled.

use std::time::Duration;
use steady_ipc::*;
use steady_tests::Rig;

fn config(dir_name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("steady-{dir_name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("steadyd.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// steadyctl up's layout: the plant on core 0 at SCHED_FIFO 80, steadyd on core 1, both
/// free-running on production defaults; returned once it holds.
fn holding_free_rig(name: &str) -> Rig {
    let rig = Rig::start(
        name,
        &["--clock", "free", "--core", "0", "--priority", "80"],
        &["--clock", "free", "--core", "1"],
    );
    rig.wait_until(Duration::from_secs(15), |s| s.mode == Mode::Holding as u32);
    rig
}

/// Holds for 3 s after start-up and checks what the loop did in that window.
fn holds_on_the_plants_clock(rig: &Rig) {
    rig.wait_until(Duration::from_secs(15), |s| s.mode == Mode::Holding as u32);
    for r in [
        rig.clients.stats(true, None),
        rig.clients.plant_stats(true, None),
    ] {
        assert_eq!(r.unwrap().result, RESULT_OK);
    }
    std::thread::sleep(Duration::from_secs(3));
    let after = rig.status();
    let daemon = rig.clients.stats(false, None).unwrap();
    let plant = rig.clients.plant_stats(false, None).unwrap();
    if rig.no_fault_of_steady(&after) {
        assert_eq!(Mode::from_u32(after.mode), Some(Mode::Holding));
    }

    // One cycle per plant sample: the two loops count the same periods, give or take the
    // two stats requests' own spacing (a stalled host can stretch that). No more cycles
    // than periods: a cycle starts from a sample or a missed one, never from nothing.
    let (cycles, ticks) = (daemon.cycles as f64, plant.cycles as f64);
    assert!(
        cycles > 0.0 && cycles < 3300.0,
        "{cycles} daemon cycles in 3 s"
    );
    assert!(
        (cycles - ticks).abs() < 0.03 * ticks + 30.0,
        "daemon {cycles} vs plant {ticks} cycles"
    );
    // How many cycles go stale is the host's timing, measured by `steadyctl bench`
    // (docs/performance.md), not asserted here. What is asserted: the plant timed every
    // tick a command answered before the next, and only those, so each latency it timed
    // is under one period.
    let s2a = plant.sensor_to_actuator;
    let recorded = plant.cycles - plant.dropped_records;
    assert_eq!(
        s2a.count,
        recorded - plant.stale_cycles,
        "plant: {} ticks, {} unanswered",
        recorded,
        plant.stale_cycles
    );
    assert!(s2a.count > 0, "no tick was answered");
    assert!(
        s2a.p50 > 0 && s2a.p50 < 1_000_000,
        "sensor to actuator p50 {} ns",
        s2a.p50
    );
    // The daemon sees the same figure, reported back in the samples (each report once; a
    // stats request's spacing apart).
    let reported = daemon.sensor_to_actuator.count as f64;
    assert!(
        (reported - s2a.count as f64).abs() < 0.03 * ticks + 30.0,
        "daemon saw {reported} of {} reports",
        s2a.count
    );
    // Nothing on the RT thread reached the system allocator.
    assert_eq!(daemon.rt_system_allocations, 0);
    assert!(daemon.rt_pool_allocations > 0, "the pool served nothing");
}

#[test]
fn event_driven_free_mode_holds_on_the_plants_clock() {
    let rig = holding_free_rig("event");
    holds_on_the_plants_clock(&rig);
}

#[test]
fn phase_locked_free_mode_holds_on_the_plants_clock() {
    let cfg = config(
        "phase",
        "[timing]\nsync = \"phase\"\nphase_offset_us = 100\n",
    );
    let rig = Rig::start(
        "phase",
        &["--clock", "free", "--core", "0", "--priority", "80"],
        &[
            "--clock",
            "free",
            "--core",
            "1",
            "--config",
            cfg.to_str().unwrap(),
        ],
    );
    holds_on_the_plants_clock(&rig);
}

#[test]
fn a_dead_plant_is_a_stale_fault_after_the_timeout_and_not_before() {
    let mut rig = holding_free_rig("deadplant");
    let plant = rig.plant.take().unwrap();
    plant.signal(libc::SIGKILL);
    let _ = plant.wait(Duration::from_secs(5));
    let s = rig.wait_until(Duration::from_secs(2), |s| {
        s.fault_bits & fault_bits::STALE_SAMPLES != 0
    });
    // The reason names the silence and the timeout (40 ms, the general profile): never
    // before it, and soon after (10 ms here; the bound leaves a stalled host 100 ms).
    let reason = s.fault_reason.text();
    let silent_ms: f64 = reason
        .strip_prefix("no encoder sample for ")
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("reason: {reason}"));
    assert!(reason.ends_with("(stale_timeout_ms = 40)"), "{reason}");
    assert!((40.0..140.0).contains(&silent_ms), "{reason}");
    // The cycles kept running while the plant was silent: ~40 of them, fewer if the host
    // stalled the loop, never more than the periods.
    let cycles = s.fault_cycle - s.last_sample_cycle;
    assert!(
        (10..=(silent_ms as u64 + 10)).contains(&cycles),
        "fault {cycles} cycles after the last sample"
    );
}

#[test]
fn steadyd_states_its_timing_profile_and_refuses_a_bad_one() {
    // Every test that starts a daemon runs alone: two daemons on core 1 at SCHED_FIFO
    // starve each other's cycles (the phase-locked test saw 13 % stale beside this one).
    let cfg = config("profile", "[timing]\nprofile = \"strict\"\n");
    let mut rig = Rig::start(
        "profile",
        &["--clock", "free"],
        &["--clock", "free", "--config", cfg.to_str().unwrap()],
    );
    let daemon = rig.daemon.take().unwrap();
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(10));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("timing profile strict (stale fault after 5 ms without a sample)"),
        "{err}"
    );
    assert!(err.contains("cpu_dma_latency held at 0 us") || err.contains("PM QoS refused"));

    for (text, expected) in [
        (
            "[timing]\nprofile = \"rt\"\n",
            "timing profile 'rt' is not known",
        ),
        (
            "[timing]\nstale_timeout_ms = 0.5\n",
            "stale_timeout_ms = 0.5 is out of range",
        ),
        (
            "[timing]\nsync = \"timer\"\n",
            "sync = 'timer' is not known",
        ),
        ("max_stale_cycles = 5\n", "unknown field `max_stale_cycles`"),
    ] {
        let cfg = config("badprofile", text);
        let out = steady_tests::command("steadyd")
            .args([
                "--config",
                cfg.to_str().unwrap(),
                "--prefix",
                "never-started",
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{text}: {err}");
        assert!(err.contains(expected), "{text}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}

#[test]
fn a_foreign_notifier_neither_holds_up_the_cycles_nor_hides_a_dead_plant() {
    let mut rig = holding_free_rig("notifier");
    // Wake-ups on both loops' events with nothing behind them, as fast as it can.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let spammer = {
        let (names, stop) = (rig.names.clone(), std::sync::Arc::clone(&stop));
        std::thread::spawn(move || {
            let node = services::rt_node("foreign-notifier").unwrap();
            let encoder = wakeup::Waker::new(&node, &names.encoder).unwrap();
            let dac = wakeup::Waker::new(&node, &names.dac).unwrap();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                encoder.wake().unwrap();
                dac.wake().unwrap();
                std::thread::sleep(Duration::from_micros(50));
            }
        })
    };
    for r in [
        rig.clients.stats(true, None),
        rig.clients.plant_stats(true, None),
    ] {
        assert_eq!(r.unwrap().result, RESULT_OK);
    }
    std::thread::sleep(Duration::from_secs(1));
    let during = rig.status();
    let daemon = rig.clients.stats(false, None).unwrap();
    let plant = rig.clients.plant_stats(false, None).unwrap();
    rig.no_fault_of_steady(&during);
    // Still one cycle per sample: the wake-ups added none (a loop woken by them would run
    // thousands) and held none up; and the cycles took their samples, not timeouts (a
    // loop kept waiting by the wake-ups misses nearly all; a stalled host a few percent).
    let (cycles, ticks) = (daemon.cycles as f64, plant.cycles as f64);
    assert!(
        cycles > 0.0 && (cycles - ticks).abs() < 0.03 * ticks + 30.0,
        "daemon {cycles} vs plant {ticks} cycles"
    );
    assert!(
        (daemon.stale_cycles as f64) < 0.5 * cycles,
        "{} of {cycles} cycles without their sample",
        daemon.stale_cycles
    );
    // The plant dies: the wake-ups must not keep the daemon from noticing.
    let plant = rig.plant.take().unwrap();
    plant.signal(libc::SIGKILL);
    let _ = plant.wait(Duration::from_secs(5));
    let s = rig.wait_until(Duration::from_secs(2), |s| {
        s.fault_bits & fault_bits::STALE_SAMPLES != 0
    });
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    spammer.join().unwrap();
    assert!(s.fault_reason.text().starts_with("no encoder sample for"));
}

#[test]
fn a_lockstep_plant_under_a_free_daemon_is_refused_with_its_reason() {
    let rig = Rig::start("mixed", &["--clock", "lockstep"], &["--clock", "free"]);
    let s = rig.wait_until(Duration::from_secs(5), |s| s.mode == Mode::Fault as u32);
    assert!(s.fault_bits & fault_bits::PLANT_PERIOD != 0);
    assert_eq!(
        s.fault_reason.text(),
        "the plant runs lockstep and steadyd free: start both with the same --clock"
    );
    // The cause stays: a reset is refused with it, the fault left as it was.
    let r = rig.clients.request(&Command::ResetFault).unwrap();
    assert_eq!(r.result, steady_ipc::result_code::RESET_REFUSED);
    assert_eq!(
        r.reason.text(),
        "the plant runs lockstep and steadyd free: start both with the same --clock, then reset"
    );
    assert_eq!(Mode::from_u32(r.mode), Some(Mode::Fault));
    assert!(r.fault_bits & fault_bits::PLANT_PERIOD != 0);
}

#[test]
fn steadyd_without_any_plant_stops_on_sigterm() {
    let prefix = steady_tests::unique_prefix("noplant");
    let daemon = steady_tests::Proc::spawn(
        "steadyd",
        "steadyd",
        &["--prefix", &prefix, "--clock", "free"],
    );
    std::thread::sleep(Duration::from_millis(500));
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(5));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("final command zero torque"), "{err}");
}
