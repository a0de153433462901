//! A client that sends requests and drops them unread must not end
//! the daemon's services. The service thread holds a command until its cycle answers; a
//! client with `max_active_requests_per_client` of them held and one more sent made
//! `server.receive()` fail (iceoryx2 `ExceedsMaxBorrows`), and the thread returned on it:
//! status, telemetry and every later command went unanswered while the loop drove on.

use std::time::Duration;
use steady_ipc::iceoryx2::prelude::PortFactory;
use steady_ipc::services;
use steady_ipc::*;
use steady_tests::Rig;

#[test]
fn a_client_dropping_held_requests_leaves_the_command_service_answering() {
    let rig = Rig::start(
        "misuse-held",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let plant = rig.plant.as_ref().unwrap();
    // A stopped lockstep plant stops the cycles: the daemon holds every command it takes.
    plant.signal(libc::SIGSTOP);
    let node = services::node("misuse-client").unwrap();
    let factory = services::daemon_command(&node, &rig.names).unwrap();
    let client = factory.client_builder().create().unwrap();
    let limit = factory.static_config().max_active_requests_per_client();
    for round in 0..3 {
        let sent: Vec<_> = (0..=limit)
            .filter_map(|_| client.send_copy(DaemonRequest::encode(&Command::Hold)).ok())
            .collect();
        assert!(!sent.is_empty(), "round {round}: no request could be sent");
        std::thread::sleep(Duration::from_millis(20));
        drop(sent);
    }
    drop(client);
    plant.signal(libc::SIGCONT);
    // Another client is answered: the service thread lives.
    let s = rig.wait_until(Duration::from_secs(10), |s| s.cycle > 0);
    assert_eq!(s.result, result_code::OK, "{}", s.reason.text());
    let hold = rig.clients.request(&Command::Hold).expect("hold answered");
    assert_eq!(hold.result, result_code::OK, "{}", hold.reason.text());
    let stats = rig.clients.stats(false, None).expect("stats answered");
    assert!(stats.wake_latency.count > 0);
    // The same client services all along: not a restart that hid a service that died.
    let mut rig = rig;
    let (code, err) = stop_daemon(&mut rig);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("client services (pid"), "{err}");
    assert!(
        err.contains("errors so far"),
        "the dropped requests were not counted: {err}"
    );
}

/// Every file under the IPC root and every shared memory object of its prefix.
fn root_files() -> Vec<std::path::PathBuf> {
    let root = steady_ipc::access::ipc_root();
    let mut files = Vec::new();
    let mut stack = vec![root.path.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            let path = entry.path();
            match std::fs::symlink_metadata(&path) {
                Ok(m) if m.is_dir() => stack.push(path),
                Ok(m) if m.is_file() => files.push(path),
                _ => {}
            }
        }
    }
    let prefix = root.file_prefix();
    for entry in std::fs::read_dir("/dev/shm")
        .into_iter()
        .flatten()
        .flatten()
    {
        if entry.file_name().to_string_lossy().starts_with(&prefix) {
            files.push(entry.path());
        }
    }
    files
}

/// `steadyctl record` on `prefix`, once it has made its files, with every one of them
/// then cut to 0 bytes: the recorder, its file, and how many were cut.
fn record_then_cut_its_files(
    prefix: &str,
    tag: &str,
) -> (std::process::Child, std::path::PathBuf, usize) {
    let before = root_files();
    let out = std::env::temp_dir().join(format!("steady-{tag}-{}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&out);
    let record = steady_tests::command("steadyctl")
        .args(["record", "--prefix", prefix, "--for", "5"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let mut cut = 0;
    for file in root_files().into_iter().filter(|f| !before.contains(f)) {
        if let Ok(f) = std::fs::OpenOptions::new().write(true).open(&file) {
            f.set_len(0).unwrap();
            cut += 1;
        }
    }
    (record, out, cut)
}

/// SIGTERM to the rig's steadyd: its exit code and what it said.
fn stop_daemon(rig: &mut Rig) -> (Option<i32>, String) {
    let daemon = rig.daemon.take().expect("a daemon");
    daemon.signal(libc::SIGTERM);
    daemon.wait(Duration::from_secs(10))
}

/// A client's shared-memory files truncated to 0 bytes while
/// `steadyctl record` reads the cycles. Before: steadyd died of SIGBUS, the plant's
/// watchdog zeroed the torque and the arm fell. Now the loop drives the arm on (the plant
/// keeps applying its commands, its watchdog never trips, the tool stays where it was
/// held), and the client services, in a process of their own that steadyd restarts if the
/// corruption ends it, answer again within seconds.
#[test]
fn a_clients_truncated_shared_memory_does_not_stop_the_loop_that_holds_the_arm() {
    let mut rig = Rig::start(
        "misuse-truncate",
        &["--clock", "free"],
        &["--clock", "free"],
    );
    rig.wait_until(Duration::from_secs(20), |s| {
        s.mode == Mode::Holding as u32 && s.cycle > 4000
    });
    let plant = |rig: &Rig| rig.clients.plant(plant_request::STATUS, [0.0; 6]).unwrap();
    let held = plant(&rig);
    let prefix = rig.names.prefix.clone();
    let (mut record, out, cut) = record_then_cut_its_files(&prefix, "misuse");
    assert!(cut > 0, "record made no file");
    std::thread::sleep(Duration::from_millis(2000));
    let daemon = rig.daemon.as_mut().unwrap();
    let exited = daemon.child.try_wait().unwrap();
    assert!(exited.is_none(), "steadyd ended: {exited:?}");
    let after = plant(&rig);
    // 2 s at 1 kHz: the daemon's commands went on. A host that held a loop off its core
    // past the watchdog is the host's doing, measured by the loops themselves.
    let s = rig.status();
    if rig.no_fault_of_steady(&s) {
        assert!(
            after.commands > held.commands + 1000,
            "{} commands in 2 s",
            after.commands - held.commands
        );
        assert_eq!(
            after.watchdog_trips, held.watchdog_trips,
            "the torque was cut"
        );
    }
    let moved_m = (0..3)
        .map(|i| (after.x_m[i] - held.x_m[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    // Held, not fallen: an unpowered arm drops hundreds of mm in 2 s; Git's learning of
    // the arm's own gravity error still moves a fresh hold by a few.
    assert!(moved_m < 10e-3, "the tool moved {:.2} mm", moved_m * 1e3);
    let _ = record.kill();
    let _ = record.wait();
    let _ = std::fs::remove_file(&out);
    let s = rig.wait_until(Duration::from_secs(10), |s| s.cycle > 0);
    assert_eq!(s.mode, Mode::Holding as u32, "{}", s.fault_reason.text());
    let hold = rig.clients.request(&Command::Hold).expect("hold answered");
    assert_eq!(hold.result, result_code::OK, "{}", hold.reason.text());
    let stats = rig.clients.stats(false, None).expect("stats answered");
    assert!(stats.wake_latency.count > 0);
    // And steadyd ends as ever: the torque ramped to zero, exit 0.
    let (code, err) = stop_daemon(&mut rig);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("final command zero torque"), "{err}");
}

/// The files a session leaves behind, zero-length ones
/// among them, must not block the next start. Before: every later start hung.
#[test]
fn a_start_after_truncated_files_and_killed_processes_is_not_blocked() {
    let prefix = steady_tests::unique_prefix("misuse-restart");
    let mut rig = Rig::start_with_prefix(&prefix, &["--clock", "free"], &["--clock", "free"]);
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    let (mut record, out, cut) = record_then_cut_its_files(&prefix, "misuse-r");
    assert!(cut > 0, "record made no file");
    std::thread::sleep(Duration::from_millis(300));
    // Everything killed where it stands: its files stay.
    let _ = record.kill();
    let _ = record.wait();
    for p in [rig.daemon.take(), rig.plant.take()].into_iter().flatten() {
        p.signal(libc::SIGKILL);
        let _ = p.wait(Duration::from_secs(5));
    }
    drop(rig);
    let _ = std::fs::remove_file(&out);
    let again = Rig::start_with_prefix(&prefix, &["--clock", "free"], &["--clock", "free"]);
    let s = again.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
    let status = steady_tests::command("steadyctl")
        .args(["status", "--prefix", &prefix])
        .output()
        .unwrap();
    assert!(status.status.success(), "{status:?}");
}

/// The process that drives the arm maps no shared memory of the IPC root, where clients
/// make and may write files: only the loop's own root (its instance lock included; before,
/// the lock was a publisher in the IPC root, in memory the operators' group may write).
#[test]
fn the_process_that_drives_the_arm_maps_no_memory_a_client_can_reach() {
    let rig = Rig::start(
        "misuse-maps",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    // A client's own connection, so that there is client memory to map.
    let status = rig.status();
    assert_eq!(status.mode, Mode::Holding as u32);
    let pid = rig.daemon.as_ref().unwrap().child.id();
    let maps = std::fs::read_to_string(format!("/proc/{pid}/maps")).unwrap();
    let shared: Vec<&str> = maps
        .lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .filter(|path| path.starts_with("/dev/shm/"))
        .collect();
    let root = steady_ipc::access::ipc_root();
    let rt = steady_ipc::access::rt_prefix_of(&root.path).expect("the loop's prefix");
    assert!(
        shared.iter().any(|p| p.contains(&rt)),
        "steadyd maps none of the loop's memory: {shared:?}"
    );
    let prefix = root.file_prefix();
    let reachable: Vec<&&str> = shared.iter().filter(|p| p.contains(&prefix)).collect();
    assert!(
        reachable.is_empty(),
        "steadyd maps memory of the IPC root: {reachable:?}"
    );
}
