//! One calibration: the plant publishes its own, steadyd adopts it (or, pinned to another,
//! refuses it and never drives the arm), and a daemon configuration that still defines
//! one is refused with the reason.

use std::time::Duration;
use steady_ipc::*;
use steady_model::Calibration;
use steady_tests::{Proc, Rig, unique_prefix};

fn config(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::env::temp_dir().join(format!("steadyd-{name}-{}.toml", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn steadyd_reads_counts_with_the_calibration_its_plant_published() {
    let rig = Rig::start(
        "calibration-adopted",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    let s = rig.wait_until(Duration::from_secs(10), |s| {
        Mode::from_u32(s.mode) == Some(Mode::Holding)
    });
    assert_eq!(s.calibration_id, Calibration::default().fingerprint());
    assert_ne!(
        s.flags & status_flags::PLANT_SIMULATED,
        0,
        "the plant says it simulates"
    );
    assert_eq!(s.fault_bits, 0);
}

#[test]
fn a_daemon_pinned_to_another_calibration_never_drives_the_arm() {
    let path = config("pinned", "[plant]\ncalibration_id = \"0x1\"\n");
    let mut rig = Rig::start(
        "calibration-pinned",
        &["--clock", "free"],
        &["--config", path.to_str().unwrap()],
    );
    std::thread::sleep(Duration::from_millis(1500));
    let s = rig.status();
    assert_eq!(
        Mode::from_u32(s.mode),
        Some(Mode::Waiting),
        "{}",
        s.fault_reason.text()
    );
    assert_eq!(s.calibration_id, 0, "nothing adopted");
    assert_eq!(s.last_sample_cycle, 0, "no sample was read");
    let reason = s.fault_reason.text();
    assert!(
        reason.contains(&format!("{:#018x}", Calibration::default().fingerprint())),
        "{reason}"
    );
    let daemon = rig.daemon.take().unwrap();
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(5));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("refused the plant's calibration 0xcce3d42ae4df1e70: [plant] calibration_id pins 0x0000000000000001"),
        "{err}"
    );
    std::fs::remove_file(path).ok();
}

#[test]
fn a_configuration_that_defines_a_calibration_is_refused_with_the_reason() {
    let path = config("old", "[calibration]\ndac_bits = 16\n");
    let prefix = unique_prefix("calibration-old");
    let daemon = Proc::spawn(
        "steadyd",
        "steadyd",
        &["--prefix", &prefix, "--config", path.to_str().unwrap()],
    );
    let (code, err) = daemon.wait(Duration::from_secs(5));
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("[calibration] is no longer read: the calibration is the plant's own"),
        "{err}"
    );
    std::fs::remove_file(path).ok();
}

/// A lockstep plant sends its first sample once and waits for the answer. Started after
/// steadyd, that sample reaches the RT thread before the plant's PlantInfo reaches the
/// service thread: the sample must wait for its calibration, not be dropped (which
/// stalled the pair in Waiting for good).
#[test]
fn a_lockstep_plant_started_after_the_daemon_is_answered_once_its_calibration_comes() {
    let prefix = unique_prefix("calibration-late-plant");
    let blackbox = std::env::temp_dir().join(format!("steady-blackbox-{prefix}"));
    let _daemon = Proc::spawn(
        "steadyd",
        "steadyd",
        &[
            "--prefix",
            &prefix,
            "--clock",
            "lockstep",
            "--blackbox-dir",
            blackbox.to_str().unwrap(),
        ],
    );
    std::thread::sleep(Duration::from_millis(500));
    let _plant = Proc::spawn(
        "steady-plant",
        "steady-plant",
        &["sim", "--prefix", &prefix, "--clock", "lockstep"],
    );
    let names = ServiceNames::new(&prefix).unwrap();
    let clients = steady_ipc::client::Clients::new(&names, Duration::from_secs(2)).unwrap();
    let since = std::time::Instant::now();
    loop {
        let s = clients.request(&Command::Status).unwrap();
        if s.last_sample_cycle > 100 {
            assert_eq!(s.calibration_id, Calibration::default().fingerprint());
            assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
            break;
        }
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "stuck in {:?}: {}",
            Mode::from_u32(s.mode),
            s.fault_reason.text()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}
