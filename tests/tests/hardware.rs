//! `steady-plant hw` on the Quanser board emulator (tests/hil-emulator): the real loading
//! path (libloading, symbol resolution, error codes), the emulator's non-identity channel
//! mapping and directions, raw 24-bit counters that wrap as soon as a joint moves below
//! zero, output saturation and the board's watchdog (and a card without one), end to end
//! with steadyd.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::services;
use steady_ipc::*;
use steady_tests::{binary, command, unique_prefix};

const G: f64 = 9.81;

/// One plant on an armed board watchdog at a time: two of them, a daemon and the other
/// tests on two cores can starve one past its 50 ms and end it.
static ARMED: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn armed() -> std::sync::MutexGuard<'static, ()> {
    ARMED.lock().unwrap_or_else(|e| e.into_inner())
}

/// The emulator, built here: `cargo test` builds a cdylib's test harness, not the library.
fn emulator() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            let plant = binary("steady-plant");
            let release = plant.parent().is_some_and(|d| d.ends_with("release"));
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let status = Command::new(cargo)
                .args(["build", "--quiet", "-p", "steady-hil-emulator"])
                .args(release.then_some("--release"))
                .status()
                .unwrap();
            assert!(
                status.success(),
                "cargo build -p steady-hil-emulator failed"
            );
            let lib = plant.with_file_name("libsteady_hil_emulator.so");
            assert!(lib.exists(), "{} missing after the build", lib.display());
            lib
        })
        .clone()
}

fn wiring() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("hil-emulator/q8-usb-emulator.toml")
}

fn hw_plant(prefix: &str, library: &std::path::Path, payload_kg: f64, board: &str) -> Command {
    let mut c = command("steady-plant");
    c.args(["hw", "--board", board, "--home", "--prefix", prefix])
        .arg("--calibration")
        .arg(wiring())
        .env("STEADY_HIL_LIBRARY", library)
        .env("STEADY_HIL_EMULATOR_PAYLOAD_KG", payload_kg.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn wait_exit(child: &mut Child, limit: Duration) -> (Option<i32>, String) {
    let since = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
            return (status.code(), err);
        }
        assert!(
            since.elapsed() < limit,
            "the plant did not exit within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn steadyd_learns_a_payload_through_the_emulated_board() {
    let _armed = armed();
    let prefix = unique_prefix("hw");
    let names = ServiceNames::new(&prefix).unwrap();
    let dir = std::env::temp_dir().join(format!("steady-hw-{prefix}"));
    std::fs::create_dir_all(&dir).unwrap();
    // Production's steadyd.toml: the defaults hold on this host.
    let config = dir.join("steadyd.toml");
    std::fs::write(&config, "").unwrap();
    let mut plant = Killed(
        hw_plant(&prefix, &emulator(), 0.125, "quanser:q8_usb:0")
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(300));
    let _daemon = Killed(
        command("steadyd")
            .args(["--prefix", &prefix, "--clock", "free", "--config"])
            .arg(&config)
            .arg("--blackbox-dir")
            .arg(dir.join("blackbox"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let c = Clients::new(&names, Duration::from_secs(2)).unwrap();
    let since = Instant::now();
    let mut status = None;
    while since.elapsed() < Duration::from_secs(60) {
        if let Ok(s) = c.request(&steady_ipc::Command::Status)
            && s.result == RESULT_OK
            && (!steady_tests::no_fault_of_steady(&c, &s) || s.cycle > 15_000)
        {
            status = Some(s);
            break;
        }
        assert!(
            plant.0.try_wait().unwrap().is_none(),
            "the hardware plant exited"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let s = status.expect("15 s of control within 60 s");
    if s.fault_bits != 0 {
        // The host stopped a loop past the stale timeout (said above): nothing to judge.
        return;
    }
    // How late the plant's loop woke over the run: the board's watchdog allows 50 ms.
    if let Ok(stats) = c.plant_stats(false, None) {
        println!(
            "hw plant loop: {} cycles, {} overruns, wake latency p99 {} us, max {} us",
            stats.cycles,
            stats.overruns,
            stats.wake_latency.p99 / 1000,
            stats.wake_latency.max / 1000
        );
    }
    let mg = 0.125 * G;
    let uy = s.learned_force_n[1];
    assert!((uy - mg).abs() < 0.02 * mg, "u_y = {uy} N, m g = {mg} N");
    // Held where it started (the home pose's end effector), within a millimetre.
    let error = (0..3)
        .map(|i| (s.x_m[i] - s.set_point_m[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(error < 1e-3, "hold error {error} m");

    // The plant says it is hardware and refuses simulation events.
    let p = c.plant(plant_request::STATUS, [0.0; 6]).unwrap();
    assert_eq!(p.result, RESULT_OK);
    assert_eq!(p.backend, plant_backend::HARDWARE);
    assert_eq!(p.clock, plant_clock::FREE);
    let r = c
        .plant(
            plant_request::ATTACH_PAYLOAD,
            [0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .unwrap();
    assert_eq!(r.result, RESULT_REJECTED);
    assert!(
        r.reason.text().contains("real hardware"),
        "{}",
        r.reason.text()
    );

    // SIGSTOP past the board's 50 ms watchdog: the board has zeroed its outputs, and the
    // plant, when it runs again, stops with one line rather than drive a board that
    // ignores it.
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(plant.0.id() as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(200));
    unsafe { libc::kill(plant.0.id() as i32, libc::SIGCONT) };
    let (code, err) = wait_exit(&mut plant.0, Duration::from_secs(5));
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("watchdog expired"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// The hardware plant publishes the arm's calibration from its wiring file: a reader that
/// subscribes after it started gets it; the samples carry its fingerprint and the board's
/// counts since home as they are (0 at the home pose, where --home zeroed them), which it
/// reads as the home pose; with no daemon the plant's watchdog trips and the samples say
/// so, and that they come from hardware on the free clock.
#[test]
fn the_hardware_plant_publishes_the_wirings_calibration_and_stamps_its_samples() {
    let _armed = armed();
    let prefix = unique_prefix("hw-info");
    let names = ServiceNames::new(&prefix).unwrap();
    let mut plant = Killed(
        hw_plant(&prefix, &emulator(), 0.0, "quanser:q8_usb:0")
            .spawn()
            .unwrap(),
    );
    let c = Clients::new(&names, Duration::from_secs(2)).unwrap();
    let since = Instant::now();
    while !c
        .plant(plant_request::STATUS, [0.0; 6])
        .is_ok_and(|p| p.result == RESULT_OK)
    {
        if plant.0.try_wait().unwrap().is_some() {
            let (code, err) = wait_exit(&mut plant.0, Duration::from_secs(1));
            panic!("the plant exited ({code:?}): {err}");
        }
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "no answer in 10 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // Past the plant's 40 ms watchdog, with nobody commanding it.
    std::thread::sleep(Duration::from_millis(100));
    let node = services::rt_node("hw-info-reader").unwrap();
    let info_sub = services::plant_info_subscriber(&node, &names).unwrap();
    let samples = services::subscriber(&services::encoder(&node, &names).unwrap(), 4).unwrap();
    let info = loop {
        if let Some(info) = services::latest_plant_info(&info_sub).unwrap() {
            break info;
        }
        assert!(since.elapsed() < Duration::from_secs(10), "no PlantInfo");
        std::thread::sleep(Duration::from_millis(5));
    };
    let wiring = steady_plant::hw::calibration::HwCalibration::load(&wiring()).unwrap();
    let calibration = info.calibration().unwrap();
    assert_eq!(calibration, wiring.calibration().unwrap());
    assert_eq!(
        (info.backend, info.clock, info.period_ns),
        (plant_backend::HARDWARE, plant_clock::FREE, 1_000_000)
    );
    let mut checked = 0;
    while checked < 20 {
        if let Some(s) = samples.receive().unwrap() {
            let s = *s.payload();
            assert_eq!(s.calibration_id, info.calibration_id);
            assert_eq!(s.counts, [0; 3], "the arm rests at home, unpowered");
            assert_eq!(
                s.status,
                encoder_status::WATCHDOG_TRIPPED,
                "hardware, free clock, no command for 100 ms"
            );
            checked += 1;
        }
        assert!(since.elapsed() < Duration::from_secs(10), "too few samples");
        std::thread::sleep(Duration::from_millis(1));
    }
    let q = calibration.angle_from_counts(&[0; 3]);
    let res = calibration.encoder_resolution_rad();
    let home = wiring.joint.map(|j| j.home_rad);
    for i in 0..3 {
        assert!(
            (q[i] - home[i]).abs() <= res[i],
            "joint {}: {}",
            i + 1,
            q[i]
        );
    }
}

/// A card without watchdog support ran on the plant's own watchdog
/// after a log line. It is refused in one line unless the operator says
/// `--without-board-watchdog`; a hardware watchdog past 100 ms is refused too.
#[test]
fn a_board_without_a_watchdog_is_refused_unless_the_operator_says_so() {
    let prefix = unique_prefix("hw-nowd-refused");
    let refused = |extra: &[&str], env: Option<&str>| {
        let mut c = hw_plant(&prefix, &emulator(), 0.0, "quanser:q8_usb:0");
        c.args(extra);
        if let Some(v) = env {
            c.env("STEADY_HIL_EMULATOR_WATCHDOG", v);
        }
        let mut child = c.spawn().unwrap();
        let (code, err) = wait_exit(&mut child, Duration::from_secs(10));
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        err
    };
    let err = refused(&[], Some("none"));
    assert!(
        err.contains("quanser:q8_usb:0 has no board watchdog")
            && err.contains("pass --without-board-watchdog"),
        "{err}"
    );
    let err = refused(&["--watchdog-ms", "500"], None);
    assert!(
        err.contains("--watchdog-ms 500 is too long for the hardware: at most 100 ms"),
        "{err}"
    );
}

#[test]
fn a_board_without_a_watchdog_runs_on_the_plants_watchdog_when_told_and_says_so() {
    let prefix = unique_prefix("hw-nowd");
    let names = ServiceNames::new(&prefix).unwrap();
    let mut plant = Killed(
        hw_plant(&prefix, &emulator(), 0.0, "quanser:q8_usb:0")
            .arg("--without-board-watchdog")
            .env("STEADY_HIL_EMULATOR_WATCHDOG", "none")
            .spawn()
            .unwrap(),
    );
    let c = Clients::new(&names, Duration::from_secs(2)).unwrap();
    let answers = |c: &Clients| {
        c.plant(plant_request::STATUS, [0.0; 6])
            .is_ok_and(|p| p.result == RESULT_OK && p.backend == plant_backend::HARDWARE)
    };
    let since = Instant::now();
    while !answers(&c) {
        assert!(plant.0.try_wait().unwrap().is_none(), "the plant exited");
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "no answer in 10 s"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // A stall that an armed board watchdog would end (see above) does not end this one.
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(plant.0.id() as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(200));
    unsafe { libc::kill(plant.0.id() as i32, libc::SIGCONT) };
    std::thread::sleep(Duration::from_millis(100));
    assert!(plant.0.try_wait().unwrap().is_none(), "the plant exited");
    assert!(answers(&c));
    unsafe { libc::kill(plant.0.id() as i32, libc::SIGTERM) };
    let (code, err) = wait_exit(&mut plant.0, Duration::from_secs(5));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("quanser:q8_usb:0 has no board watchdog (hil_watchdog_set_analog_expiration_state: This function is not supported by this card. (error -591))")
            && err.contains("only the plant's own (40 ms) zeroes the outputs"),
        "{err}"
    );
}

#[test]
fn a_missing_library_or_board_is_one_clear_line() {
    let prefix = unique_prefix("hw-bad");
    let run = |library: &std::path::Path, board: &str| {
        let mut child = hw_plant(&prefix, library, 0.0, board).spawn().unwrap();
        let (code, err) = wait_exit(&mut child, Duration::from_secs(10));
        assert_eq!(code, Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        err
    };
    let err = run(
        std::path::Path::new("/nonexistent/libhil.so"),
        "quanser:q8_usb:0",
    );
    assert!(
        err.contains("cannot load the Quanser HIL library")
            && err.contains("/nonexistent/libhil.so"),
        "{err}"
    );
    // A real library that is not the HIL one: the first missing function is named.
    let err = run(std::path::Path::new("libm.so.6"), "quanser:q8_usb:0");
    assert!(err.contains("has no hil_open"), "{err}");
    let err = run(&emulator(), "quanser:q9_usb:0");
    assert!(
        err.contains("hil_open failed") && err.contains("not recognized") && err.contains("-179"),
        "{err}"
    );
    let err = run(&emulator(), "quanser:q8_usb:3");
    assert!(
        err.contains("could not be found") && err.contains("-108"),
        "{err}"
    );
    let err = run(&emulator(), "usb:whatever");
    assert!(err.contains("expected quanser:<type>:<id>"), "{err}");
    // Comedi through the real comedilib (.ci/run installs libcomedi0): a board that is
    // not there is one line naming it.
    comedilib();
    let err = run(&emulator(), "comedi:/dev/comedi-steady-test");
    assert!(
        err.contains("comedi_open failed: /dev/comedi-steady-test: No such file or directory"),
        "{err}"
    );
}

/// The real comedilib; these tests need it, and .ci/run installs it.
fn comedilib() -> steady_plant::hw::comedi::Comedilib {
    steady_plant::hw::comedi::Comedilib::load().unwrap_or_else(|e| {
        panic!("{e}: install Debian's libcomedi0 (.ci/run does) to run the Comedi tests")
    })
}

/// Volts to output codes go through comedilib's own comedi_from_phys: checked here on the
/// Sensoray 626's outputs (14 bits, +-10 V) against comedilib's documented formula,
/// floor((v - min) / (max - min) * maxdata + 0.5), clamped to 0..=maxdata.
#[test]
fn comedilib_converts_volts_to_codes() {
    use steady_plant::hw::comedi::ComediRange;
    let lib = comedilib();
    let range = ComediRange {
        min: -10.0,
        max: 10.0,
        unit: 0,
    };
    let maxdata = 0x3fff;
    for (volts, code) in [
        (-10.0, 0),
        (0.0, 8192),
        (2.5, 10239),
        (10.0, 16383),
        (12.0, 16383),
        (-11.0, 0),
    ] {
        assert_eq!(
            lib.code_from_volts(volts, &range, maxdata),
            code,
            "{volts} V"
        );
    }
}
