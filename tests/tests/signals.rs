//! SIGTERM and SIGINT end steadyd, exit 0, whatever the stale timeout and whether or not a
//! plant answers, with the stale limit at its largest and no plant too. The bound here only says "it ended at all";
//! the stop's length is the cycle's to bound (control/tests/stop.rs) and is measured by
//! `measure_stop_times` (ignored; docs/daemon.md has its figures).

use std::path::PathBuf;
use std::time::{Duration, Instant};
use steady_ipc::*;
use steady_tests::{Proc, Rig, unique_prefix};

/// "It ended at all".
const ENDED: Duration = Duration::from_secs(5);

/// The largest stale timeout the config takes.
fn config() -> PathBuf {
    let path = std::env::temp_dir().join(format!("steady-signals-{}.toml", std::process::id()));
    std::fs::write(&path, "[timing]\nstale_timeout_ms = 1000\n").unwrap();
    path
}

/// Sends `signal`, waits for the exit; the exit code, stderr and the time it took.
fn stop(mut daemon: Proc, signal: i32) -> (Option<i32>, String, Duration) {
    let since = Instant::now();
    daemon.signal(signal);
    loop {
        if let Some(status) = daemon.child.try_wait().unwrap() {
            let took = since.elapsed();
            let mut err = String::new();
            if let Some(mut e) = daemon.child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (status.code(), err, took);
        }
        assert!(
            since.elapsed() < ENDED,
            "steadyd did not end within {ENDED:?}"
        );
        std::thread::sleep(Duration::from_micros(500));
    }
}

fn no_plant(clock: &str, signal: i32) -> Duration {
    let prefix = unique_prefix("signal-no-plant");
    let config = config();
    let daemon = Proc::spawn(
        "steadyd",
        "steadyd",
        &[
            "--prefix",
            &prefix,
            "--config",
            config.to_str().unwrap(),
            "--clock",
            clock,
        ],
    );
    let clients =
        client::Clients::new(&ServiceNames::new(&prefix).unwrap(), Duration::from_secs(2)).unwrap();
    let since = Instant::now();
    while !clients.request(&Command::Status).is_ok_and(|s| s.cycle > 0) {
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "steadyd did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let (code, err, took) = stop(daemon, signal);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("final command zero torque"), "{err}");
    took
}

/// A plant holding the arm; `silent`: stopped (SIGSTOP) before the signal.
fn with_plant(clock: &str, signal: i32, silent: bool) -> Duration {
    let config = config();
    let mut rig = Rig::start(
        "signal-plant",
        &["--clock", clock],
        &["--config", config.to_str().unwrap(), "--clock", clock],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let plant = rig.plant.take().unwrap();
    if silent {
        plant.signal(libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(20));
    }
    let (code, err, took) = stop(rig.daemon.take().unwrap(), signal);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("final command zero torque"), "{err}");
    plant.signal(libc::SIGCONT);
    took
}

#[test]
fn sigterm_and_sigint_end_steadyd_with_no_plant() {
    for clock in ["free", "lockstep"] {
        no_plant(clock, libc::SIGTERM);
        no_plant(clock, libc::SIGINT);
    }
}

#[test]
fn sigterm_and_sigint_end_steadyd_with_a_live_plant() {
    with_plant("free", libc::SIGTERM, false);
    with_plant("lockstep", libc::SIGINT, false);
}

#[test]
fn sigterm_and_sigint_end_steadyd_with_a_silent_plant() {
    with_plant("free", libc::SIGINT, true);
    with_plant("lockstep", libc::SIGTERM, true);
}

/// Signal to exit, 10 runs of each case: `cargo test --release -p steady-tests --test
/// cross_process signals::measure_stop_times -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_stop_times() {
    let runs = 10;
    let cases: [(&str, &dyn Fn() -> Duration); 6] = [
        ("no plant, free", &|| no_plant("free", libc::SIGTERM)),
        ("no plant, lockstep", &|| {
            no_plant("lockstep", libc::SIGTERM)
        }),
        ("live plant, free", &|| {
            with_plant("free", libc::SIGTERM, false)
        }),
        ("live plant, lockstep", &|| {
            with_plant("lockstep", libc::SIGTERM, false)
        }),
        ("silent plant, free", &|| {
            with_plant("free", libc::SIGTERM, true)
        }),
        ("silent plant, lockstep", &|| {
            with_plant("lockstep", libc::SIGTERM, true)
        }),
    ];
    for (name, case) in cases {
        let mut ms: Vec<f64> = (0..runs).map(|_| case().as_secs_f64() * 1e3).collect();
        ms.sort_by(f64::total_cmp);
        println!(
            "{name}: signal to exit p50 {:.1} ms, max {:.1} ms over {runs} runs",
            ms[runs / 2],
            ms[runs - 1]
        );
    }
}
