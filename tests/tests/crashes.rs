//! Crashes and restarts with real processes: a killed plant, a new plant, a killed daemon,
//! a new daemon, a second daemon, and the black box a fault leaves behind.

use std::time::{Duration, Instant};
use steady_ipc::*;
use steady_tests::{Proc, Rig, unique_prefix};

fn plant(prefix: &str, extra: &[&str]) -> Proc {
    let mut args = vec!["sim", "--prefix", prefix, "--clock", "lockstep"];
    args.extend_from_slice(extra);
    Proc::spawn("steady-plant", "steady-plant", &args)
}

#[test]
fn a_second_daemon_under_the_same_prefix_refuses_to_start() {
    let rig = Rig::start("second", &["--clock", "lockstep"], &["--clock", "lockstep"]);
    let second = Proc::spawn(
        "steadyd (second)",
        "steadyd",
        &["--prefix", &rig.names.prefix, "--clock", "lockstep"],
    );
    let (code, err) = second.wait(Duration::from_secs(10));
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "another steadyd is already running under prefix '{}'",
            rig.names.prefix
        )),
        "{err}"
    );
    // The first one never noticed.
    let c0 = rig.status().cycle;
    let s = rig.wait_until(Duration::from_secs(5), |s| s.cycle > c0 + 200);
    assert_eq!(s.fault_bits, 0);
}

/// A second plant under a running prefix would take
/// the daemon's commands too. It exits 1 with one line before it opens anything, and the
/// running pair never notices.
#[test]
fn a_second_plant_under_the_same_prefix_refuses_to_start() {
    let rig = Rig::start(
        "second-plant",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    let before = rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let second = plant(&rig.names.prefix, &[]);
    let (code, err) = second.wait(Duration::from_secs(10));
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!(
            "another plant is already running under prefix '{}'",
            rig.names.prefix
        )),
        "{err}"
    );
    let s = rig.wait_until(Duration::from_secs(5), |s| s.cycle > before.cycle + 500);
    assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
    assert_eq!(s.plant_restarts, before.plant_restarts);
    assert_eq!(s.mode, Mode::Holding as u32);
}

#[test]
fn a_killed_daemon_zeroes_the_plant_and_a_new_daemon_waits_for_a_reset_to_drive() {
    let mut rig = Rig::start(
        "killdaemon",
        &["--clock", "lockstep", "--watchdog-ms", "20"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(10), |s| s.cycle > 300);
    let trips = |rig: &Rig| {
        rig.clients
            .plant(plant_request::STATUS, [0.0; 6])
            .unwrap()
            .watchdog_trips
    };
    let before = trips(&rig);
    let daemon = rig.daemon.take().unwrap();
    daemon.signal(libc::SIGKILL);
    let _ = daemon.wait(Duration::from_secs(5));
    let killed = Instant::now();
    while trips(&rig) == before {
        assert!(
            killed.elapsed() < Duration::from_millis(500),
            "the plant's 40 ms watchdog did not trip"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // The dead daemon's ports and its instance lock must not stop a new one.
    rig.daemon = Some(Proc::spawn(
        "steadyd",
        "steadyd",
        &["--prefix", &rig.names.prefix, "--clock", "lockstep"],
    ));
    // The arm fell and may be in someone's hands; the new daemon does
    // not power it until an operator's reset (before: it held again on its own).
    let s = rig.wait_until(Duration::from_secs(20), |s| s.cycle > 0);
    assert_eq!(s.mode, Mode::Fault as u32, "{}", s.fault_reason.text());
    assert_eq!(s.fault_bits, fault_bits::DAEMON_RESTARTED);
    assert!(
        s.fault_reason.text().starts_with("steadyd restarted"),
        "{}",
        s.fault_reason.text()
    );
    // It fell while no daemon drove it: a hand brings it back to the start pose, a guide
    // of at most 0.2 m at a time, and holds it there while the operator resets.
    for _ in 0..5 {
        let x = rig
            .clients
            .plant(plant_request::STATUS, [0.0; 6])
            .unwrap()
            .x_m;
        let far_m = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        let step = (0.19 / far_m).min(1.0);
        let to = x.map(|v| v * (1.0 - step));
        let hand = rig
            .clients
            .plant(plant_request::GUIDE, [to[0], to[1], to[2], 6.0, 100.0, 0.0])
            .unwrap();
        assert_eq!(hand.result, RESULT_OK, "{}", hand.reason.text());
        // Until the tool is still in the hand: a reset takes over from a hand that holds.
        std::thread::sleep(Duration::from_millis(2500));
        if step == 1.0 {
            break;
        }
    }
    let since = Instant::now();
    let reset = loop {
        let reset = rig.clients.request(&Command::ResetFault).unwrap();
        if reset.result == result_code::OK || since.elapsed() > Duration::from_secs(3) {
            break reset;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(reset.result, result_code::OK, "{}", reset.reason.text());
    let s = rig.wait_until(Duration::from_secs(20), |s| {
        s.mode == Mode::Holding as u32 && s.cycle > 2500
    });
    assert_eq!(s.fault_bits, 0);
}

#[test]
fn a_killed_plant_faults_the_daemon_which_resumes_on_a_new_plant_without_a_jump() {
    let dir = std::env::temp_dir().join(format!("steady-blackbox-{}", std::process::id()));
    let prefix = unique_prefix("killplant-resume");
    let names = ServiceNames::new(&prefix).unwrap();
    let mut rig = Rig::start_with_prefix(
        &prefix,
        &["--clock", "lockstep"],
        &[
            "--clock",
            "lockstep",
            "--telemetry-every",
            "1",
            "--blackbox-dir",
            dir.to_str().unwrap(),
        ],
    );
    // A client opens the daemon's telemetry once the daemon has made it: a client never
    // makes it, so no client can shape what the daemon publishes into.
    let node = services::node("test-telemetry").unwrap();
    let telemetry =
        services::subscriber(&services::telemetry(&node, &names).unwrap(), 4096).unwrap();
    rig.wait_until(Duration::from_secs(10), |s| {
        s.mode == Mode::Holding as u32 && s.cycle > 2500
    });
    let old = rig.plant.take().unwrap();
    old.signal(libc::SIGKILL);
    let _ = old.wait(Duration::from_secs(5));
    let faulted = rig.wait_until(Duration::from_secs(2), |s| s.mode == Mode::Fault as u32);
    assert!(faulted.fault_bits & fault_bits::STALE_SAMPLES != 0);
    assert!(
        faulted
            .fault_reason
            .text()
            .contains("no encoder sample for"),
        "{}",
        faulted.fault_reason.text()
    );

    // The black box: 2 s of cycles up to the end of the ramp, written once the ramp is over.
    let file = dir.join(format!("blackbox-cycle{}.csv", faulted.fault_cycle));
    let since = Instant::now();
    while !file.exists() {
        assert!(
            since.elapsed() < Duration::from_secs(5),
            "no {}",
            file.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Written whole before its name appears (a file read half written held 0 rows under load).
    let blackbox = steady_tests::Csv::read(&file);
    let cycles: Vec<u64> = blackbox.column("cycle");
    assert!(
        cycles.len() > 1500,
        "only {} cycles in the black box",
        cycles.len()
    );
    assert!(
        cycles.windows(2).all(|w| w[1] == w[0] + 1),
        "cycles not consecutive"
    );
    assert!(cycles[0] < faulted.fault_cycle, "nothing before the fault");
    // It ends in the fault, with the stale cycles that led to it marked.
    let modes: Vec<u32> = blackbox.column("mode");
    assert_eq!(modes.last(), Some(&(Mode::Fault as u32)));
    assert!(cycles.contains(&faulted.fault_cycle), "no fault cycle");

    // A new plant: its sequence starts again, the daemon sees it, stays faulted until reset.
    rig.plant = Some(plant(&prefix, &[]));
    let seen = rig.wait_until(Duration::from_secs(10), |s| s.plant_restarts >= 1);
    assert_eq!(seen.mode, Mode::Fault as u32, "a fault latches until reset");
    while telemetry.receive().unwrap().is_some() {}
    let reset = rig.clients.request(&Command::ResetFault).unwrap();
    assert_eq!(reset.result, RESULT_OK, "{}", reset.reason.text());

    // Two seconds after the reset: torque steps within the rate limit (0.1 N m per cycle
    // plus a DAC code), and the arm held where it was re-anchored.
    let mut after: Vec<Telemetry> = Vec::new();
    let since = Instant::now();
    while after.len() < 2000 && since.elapsed() < Duration::from_secs(20) {
        while let Some(t) = telemetry.receive().unwrap() {
            if t.payload().mode != Mode::Fault as u32 {
                after.push(*t.payload());
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        after.len() >= 1500,
        "only {} cycles after the reset",
        after.len()
    );
    let mut worst_step = 0.0f64;
    for w in after.windows(2) {
        if w[1].control_step == w[0].control_step + 1 {
            for j in 0..3 {
                worst_step = worst_step.max((w[1].tau_nm[j] - w[0].tau_nm[j]).abs());
            }
        }
    }
    assert!(
        worst_step <= 0.1 + 1e-3,
        "torque jumped {worst_step} N m in one cycle"
    );
    let anchor = after[0].x_m;
    let end = after.last().unwrap().x_m;
    let drift = (0..3)
        .map(|i| (end[i] - anchor[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        drift < 5e-3,
        "the arm moved {:.1} mm after the reset",
        drift * 1e3
    );
    let s = rig.status();
    assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
    std::fs::remove_dir_all(&dir).ok();
}
