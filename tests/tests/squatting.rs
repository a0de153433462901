//! Any local user could block steadyd's start by creating, in the
//! world-writable /dev/shm, the files iceoryx2 would create, since their prefix was a hash
//! of the IPC root's path that anyone can compute. Here a user in no group of the project
//! creates every name a first run of the service used, under that hash, before the second
//! run: it starts and holds, since the prefix is drawn at random and kept in the root,
//! which the stranger cannot read. Real users (access.rs's), so it needs root.

use crate::access::{
    OPERATOR, STRANGER, as_user, group_root, is_root, remove_shared_memory, start_service,
};
use std::path::Path;
use steady_ipc::access::{IpcRoot, file_prefix_for};
use steady_tests::unique_prefix;

/// The names in /dev/shm that start with `prefix`, without it.
fn suffixes(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_string_lossy()
                .strip_prefix(prefix)
                .map(str::to_string)
        })
        .collect()
}

#[test]
#[ignore = "makes real users: needs root (scripts/test runs it as root)"]
fn a_stranger_who_creates_the_predictable_names_first_does_not_block_a_start() {
    assert!(is_root(), "needs root: it makes real users");
    let (dir, bin, root) = group_root("squat");
    let prefix = unique_prefix("squat");
    let used = {
        let _running = start_service(&dir, &bin, &root, &prefix, &[]);
        let kept = IpcRoot::at(root.clone()).file_prefix();
        suffixes(&kept)
    };
    assert!(used.len() > 10, "{used:?}");
    remove_shared_memory(&root);

    // What anyone can compute, and what the stranger makes of it.
    let guessed = file_prefix_for(&root);
    let names: Vec<String> = used
        .iter()
        .map(|s| format!("/dev/shm/{guessed}{s}"))
        .collect();
    let squat = as_user(
        STRANGER,
        &root,
        Path::new("/bin/sh"),
        &[
            "-c",
            "umask 077; for n in \"$@\"; do printf x > \"$n\" || exit 1; done",
            "squat",
        ],
    )
    .args(&names)
    .output()
    .unwrap();
    assert!(squat.status.success(), "{squat:?}");
    // The stranger cannot read the prefix the service keeps.
    let read = as_user(
        STRANGER,
        &root,
        Path::new("/bin/cat"),
        &[root.join(steady_ipc::access::PREFIX_FILE).to_str().unwrap()],
    )
    .output()
    .unwrap();
    assert!(
        !read.status.success()
            && String::from_utf8_lossy(&read.stderr).contains("Permission denied"),
        "{read:?}"
    );

    // The second start holds (start_service waits for an operator's status to say so).
    let running = start_service(&dir, &bin, &root, &prefix, &[]);
    let kept = IpcRoot::at(root.clone()).file_prefix();
    assert_ne!(kept, guessed, "the prefix is the path's hash");
    let status = as_user(
        OPERATOR,
        &root,
        &bin.join("steadyctl"),
        &["status", "--json", "--prefix", &prefix],
    )
    .output()
    .unwrap();
    let status: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(status["mode"], "holding", "{status}");
    drop(running);
    for name in &names {
        let _ = std::fs::remove_file(name);
    }
    remove_shared_memory(&root);
    let _ = std::fs::remove_dir_all(&dir);
}
