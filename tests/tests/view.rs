//! The read-only telemetry view: steadyd relays every cycle into a second IPC root; a reader there sees what
//! operators see, records it with `steadyctl record`, and can neither command nor publish.
//! Same user here; tests/tests/access.rs has the viewers' group with real users.

use serde_json::Value;
use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use steady_ipc::access::IpcRoot;
use steady_ipc::services::{self, CYCLES_BUFFER, PublisherError};
use steady_ipc::*;
use steady_tests::{Rig, command, unique_prefix};

fn folder(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("steady-view-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn steadyctl_in(root: &Path, args: &[&str]) -> std::process::Output {
    command("steadyctl")
        .args(args)
        .env("STEADY_IPC_ROOT", root)
        .output()
        .unwrap()
}

/// What arrived on `subscriber` so far, by cycle number.
fn collect(
    subscriber: &steady_ipc::iceoryx2::port::subscriber::Subscriber<services::Ipc, Telemetry, ()>,
    into: &mut BTreeMap<u64, Telemetry>,
) {
    while let Some(t) = subscriber.receive().unwrap() {
        into.insert(t.payload().cycle, *t.payload());
    }
}

#[test]
fn a_view_carries_every_cycle_and_refuses_commands_and_writers() {
    let dir = folder("relay");
    let view = dir.join("view");
    let view_arg = view.to_string_lossy().into_owned();
    let rig = Rig::start(
        "view",
        &["--clock", "free"],
        &["--clock", "free", "--view-root", &view_arg],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.mode == Mode::Holding as u32);
    // steadyd made the view root its own, closed to others, and marked it a view.
    let mode = std::fs::metadata(&view).unwrap().permissions().mode() & 0o7777;
    assert_eq!(mode, 0o700);
    let view_root = IpcRoot::at(view.clone());
    assert_eq!(
        view_root.view_of().as_deref(),
        Some(access::ipc_root().path.to_str().unwrap())
    );

    // The same cycles, bit for bit, in both roots.
    let operator_node = services::node("view-test-operator").unwrap();
    let operator = services::subscriber(
        &services::cycles(&operator_node, &rig.names).unwrap(),
        CYCLES_BUFFER,
    )
    .unwrap();
    let view_node = services::node_at("view-test-viewer", &view_root).unwrap();
    let viewer = services::subscriber(
        &services::cycles(&view_node, &rig.names).unwrap(),
        CYCLES_BUFFER,
    )
    .unwrap();
    let (mut seen_operator, mut seen_viewer) = (BTreeMap::new(), BTreeMap::new());
    let since = Instant::now();
    while seen_viewer.len() < 1000 {
        assert!(
            since.elapsed() < Duration::from_secs(20),
            "the view is silent"
        );
        collect(&operator, &mut seen_operator);
        collect(&viewer, &mut seen_viewer);
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(100));
    collect(&operator, &mut seen_operator);
    let (first, last) = (
        *seen_viewer.keys().next().unwrap(),
        *seen_viewer.keys().next_back().unwrap(),
    );
    assert_eq!(
        seen_viewer.len() as u64,
        last - first + 1,
        "the view missed cycles"
    );
    for (cycle, t) in &seen_viewer {
        if let Some(o) = seen_operator.get(cycle) {
            assert_eq!(o, t, "cycle {cycle} differs");
        }
    }
    assert!(
        seen_viewer
            .keys()
            .filter(|c| seen_operator.contains_key(c))
            .count()
            > 900
    );

    // No reader of the view can publish into it, not even the daemon's own user.
    let telemetry = services::telemetry(&view_node, &rig.names).unwrap();
    assert!(matches!(
        services::publisher(&telemetry),
        Err(PublisherError::Taken { max: 1, .. })
    ));
    let cycles = services::cycles(&view_node, &rig.names).unwrap();
    assert!(matches!(
        services::publisher(&cycles),
        Err(PublisherError::Taken { max: 1, .. })
    ));

    // `steadyctl record` works in the view; every command is one line naming the
    // operator root, at once.
    let file = dir.join("viewer.mcap");
    let p = ["--prefix", rig.names.prefix.as_str()];
    let out = steadyctl_in(
        &view,
        &[
            "record",
            file.to_str().unwrap(),
            "--for",
            "1",
            "--json",
            p[0],
            p[1],
        ],
    );
    assert!(
        out.status.success(),
        "record in the view: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    // Every cycle from the first to the last reached the viewer (how many a second is the
    // host's timing, not the view's behaviour).
    steady_tests::assert_contiguous_recording(&summary);
    for args in [
        vec!["status"],
        vec!["hold"],
        vec!["phri", "on"],
        vec!["stats"],
    ] {
        let since = Instant::now();
        let mut all = args.clone();
        all.extend(p);
        let out = steadyctl_in(&view, &all);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("read-only view")
                && err.contains(access::ipc_root().path.to_str().unwrap()),
            "{args:?}: {err}"
        );
        assert!(since.elapsed() < Duration::from_secs(1), "{args:?} waited");
    }
    let s = rig.status();
    assert_eq!(s.flags & status_flags::PHRI_ENABLED, 0);
    assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());

    // At its end steadyd removes the marker: the root is no longer a live view.
    drop((viewer, view_node, operator, operator_node));
    let Rig { daemon, .. } = rig;
    let daemon = daemon.unwrap();
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(10));
    assert_eq!(code, Some(0), "{err}");
    assert!(view_root.view_of().is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_view_root_that_is_the_operator_root_or_open_to_others_is_refused_at_start() {
    let dir = folder("refused");
    let prefix = unique_prefix("view-refused");
    let start = |operator: &Path, view: &Path| {
        command("steadyd")
            .args(["--prefix", &prefix, "--view-root"])
            .arg(view)
            .env("STEADY_IPC_ROOT", operator)
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let operator = dir.join("ipc");
    let out = start(&operator, &operator);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("is the operator root itself"),
        "{err}"
    );
    let open = dir.join("open");
    std::fs::create_dir(&open).unwrap();
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    let out = start(&operator, &open);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("view_root: IPC root") && err.contains("0777"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
