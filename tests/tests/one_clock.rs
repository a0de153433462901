//! The free-running loop on one clock, as `steadyctl up` runs it: the plant's sample starts
//! each daemon cycle (event, the default) or a timer phase-locked to it (phase). These check
//! correctness, with bounds generous enough for a loaded two-core CI machine; the timing
//! figures themselves are `steadyctl bench`'s (docs/performance.md).

use std::time::Duration;
use steady_ipc::*;
use steady_tests::Rig;

static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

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
    let before = rig.status();
    std::thread::sleep(Duration::from_secs(3));
    let after = rig.status();
    let daemon = rig.clients.stats(false, None).unwrap();
    let plant = rig.clients.plant_stats(false, None).unwrap();
    assert_eq!(after.fault_bits, 0, "{}", after.fault_reason.text());
    assert_eq!(Mode::from_u32(after.mode), Some(Mode::Holding));

    // One cycle per plant sample: the two loops count the same periods, give or take
    // the two stats requests' own spacing.
    let (cycles, ticks) = (daemon.cycles as f64, plant.cycles as f64);
    assert!(
        (2500.0..3500.0).contains(&cycles),
        "{cycles} daemon cycles in 3 s"
    );
    assert!(
        (cycles - ticks).abs() < 100.0,
        "daemon {cycles} vs plant {ticks} cycles"
    );
    // Generous: a stalled CI host may miss a few percent; a loop on its own clock, with the
    // phase drifting, missed 10-14 % here.
    let stale = daemon.stale_cycles as f64 / cycles;
    assert!(stale < 0.05, "{:.2} % stale cycles", 100.0 * stale);
    assert!(
        after.stale_samples - before.stale_samples < 150,
        "{} stale samples",
        after.stale_samples - before.stale_samples
    );
    // Every command the plant timed answers the sample it just published: the latency is
    // under one period at the median whatever the host (a free clock pair showed 0.7-1 ms).
    let s2a = plant.sensor_to_actuator;
    assert!(
        s2a.count as f64 > 0.9 * ticks,
        "{} of {ticks} ticks timed",
        s2a.count
    );
    assert!(
        s2a.p50 > 0 && s2a.p50 < 500_000,
        "sensor to actuator p50 {} ns",
        s2a.p50
    );
    // The daemon sees the same figure, reported back in the samples.
    assert!(daemon.sensor_to_actuator.count as f64 > 0.9 * ticks);
    // Nothing on the RT thread reached the system allocator.
    assert_eq!(daemon.rt_system_allocations, 0);
    assert!(daemon.rt_pool_allocations > 0, "the pool served nothing");
}

#[test]
fn event_driven_free_mode_answers_every_sample_within_its_period() {
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let rig = holding_free_rig("event");
    holds_on_the_plants_clock(&rig);
}

#[test]
fn phase_locked_free_mode_answers_every_sample_within_its_period() {
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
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
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = holding_free_rig("deadplant");
    let plant = rig.plant.take().unwrap();
    plant.signal(libc::SIGKILL);
    let _ = plant.wait(Duration::from_secs(5));
    let s = rig.wait_until(Duration::from_secs(2), |s| {
        s.fault_bits & fault_bits::STALE_SAMPLES != 0
    });
    // The reason names the silence and the timeout (40 ms, the general profile); a dead plant is caught within 50 ms.
    let reason = s.fault_reason.text();
    let silent_ms: f64 = reason
        .strip_prefix("no encoder sample for ")
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("reason: {reason}"));
    assert!(reason.ends_with("(stale_timeout_ms = 40)"), "{reason}");
    assert!((40.0..50.0).contains(&silent_ms), "{reason}");
    // The cycles kept their period while the plant was silent: ~40 of them.
    let cycles = s.fault_cycle - s.last_sample_cycle;
    assert!(
        (30..=60).contains(&cycles),
        "fault {cycles} cycles after the last sample"
    );
}

#[test]
fn steadyd_states_its_timing_profile_and_refuses_a_bad_one() {
    // Every test that starts a daemon runs alone: two daemons on core 1 at SCHED_FIFO
    // starve each other's cycles (the phase-locked test saw 13 % stale beside this one).
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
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
        let out = std::process::Command::new(steady_tests::binary("steadyd"))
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
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rig = holding_free_rig("notifier");
    // Wake-ups on both loops' events with nothing behind them, as fast as it can.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let spammer = {
        let (names, stop) = (rig.names.clone(), std::sync::Arc::clone(&stop));
        std::thread::spawn(move || {
            let node = services::node("foreign-notifier").unwrap();
            let encoder = wakeup::Waker::new(&node, &names.encoder).unwrap();
            let dac = wakeup::Waker::new(&node, &names.dac).unwrap();
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                encoder.wake().unwrap();
                dac.wake().unwrap();
                std::thread::sleep(Duration::from_micros(50));
            }
        })
    };
    let before = rig.status();
    std::thread::sleep(Duration::from_secs(1));
    let during = rig.status();
    assert_eq!(during.fault_bits, 0, "{}", during.fault_reason.text());
    let cycles = during.cycle - before.cycle;
    assert!((800..1300).contains(&cycles), "{cycles} cycles in 1 s");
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
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let rig = Rig::start("mixed", &["--clock", "lockstep"], &["--clock", "free"]);
    let s = rig.wait_until(Duration::from_secs(5), |s| s.mode == Mode::Fault as u32);
    assert!(s.fault_bits & fault_bits::PLANT_PERIOD != 0);
    assert_eq!(
        s.fault_reason.text(),
        "the plant runs lockstep and steadyd free: start both with the same --clock"
    );
    // The cause stays: a reset is refused with it, the fault left as it was.
    let r = rig.clients.request(&Request::ResetFault).unwrap();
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
    let _s = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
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
