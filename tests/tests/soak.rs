//! The soak's short version: 40 s of random commands, payloads and pushes with two
//! injected plant crashes. The 30-minute run is a script (scripts/soak.sh) and its record
//! is in docs/reliability.md.

use serde_json::Value;
use std::process::Stdio;
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::{Command, Mode, ServiceNames};
use steady_tests::command;

#[test]
fn a_short_soak_passes_every_check_with_two_injected_crashes() {
    let _cores = steady_tests::exclusive("cores");
    let dir = std::env::temp_dir().join(format!("steady-soak-{}", std::process::id()));
    let out = command("steadyctl")
        .args([
            "soak",
            "--json",
            "--seconds",
            "40",
            "--kill-plant-every",
            "15",
        ])
        .args(["--prefix", &steady_tests::unique_prefix("soak")])
        .arg("--out")
        .arg(&dir)
        // Under cargo, steadyctl would first build its sibling binaries; the test has.
        .env_remove("CARGO")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {stdout} {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(out.status.success(), "{v:#}");
    assert_eq!(v["passed"], true, "{v:#}");
    assert_eq!(v["injected_faults"], 2, "{v:#}");
    assert_eq!(v["unexpected_faults"].as_array().unwrap().len(), 0);
    assert!(v["actions"].as_u64().unwrap() >= 15, "{v:#}");
    assert!(v["telemetry_messages"].as_u64().unwrap() > 3000, "{v:#}");
    assert_eq!(v["rt_project_allocations_after_warm_up"], 0);
    // The plant restarts reconnect the RT thread's ports: still never the system allocator.
    assert_eq!(v["rt_system_allocator_calls_after_warm_up"], 0, "{v:#}");
    // A fault the host caused (a loop held off its core past the stale timeout) is said,
    // recovered from and left its black box too; it is not steady's failure.
    let host_stalls = v["host_stalls"].as_array().unwrap().len();
    if host_stalls > 0 {
        eprintln!("the host stalled the soak's loops: {}", v["host_stalls"]);
    }
    // Each injected crash left its black box.
    let boxes = std::fs::read_dir(dir.join("blackbox")).unwrap().count();
    assert_eq!(boxes, 2 + host_stalls, "black boxes: {boxes}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_signal_ends_the_soak_and_stops_its_daemon_and_plant() {
    let _cores = steady_tests::exclusive("cores");
    let prefix = steady_tests::unique_prefix("soak-int");
    let dir = std::env::temp_dir().join(format!("steady-soak-int-{}", std::process::id()));
    let mut soak = command("steadyctl")
        .args(["soak", "--seconds", "600", "--prefix", &prefix])
        .arg("--out")
        .arg(&dir)
        .env_remove("CARGO")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The soak runs its own pair under {prefix}-soak-{pid}.
    let names = ServiceNames::new(&format!("{prefix}-soak-{}", soak.id())).unwrap();
    let clients = Clients::new(&names, Duration::from_millis(500)).unwrap();
    let since = Instant::now();
    while !clients
        .request(&Command::Status)
        .is_ok_and(|s| s.mode == Mode::Holding as u32)
    {
        assert!(
            since.elapsed() < Duration::from_secs(30),
            "the soak's daemon never held"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(soak.id() as i32, libc::SIGINT) };
    let since = Instant::now();
    let status = loop {
        if let Some(status) = soak.try_wait().unwrap() {
            break status;
        }
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "the soak ignored SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut soak.stderr.take().unwrap(), &mut err).unwrap();
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("stopped by a signal"), "{err}");
    assert!(
        clients.request(&Command::Status).is_err(),
        "the soak's daemon still answers"
    );
    std::fs::remove_dir_all(&dir).ok();
}
