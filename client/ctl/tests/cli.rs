//! steadyctl without a daemon, and with bad arguments: one line, non-zero, bounded time.

use std::process::Command;
use std::time::{Duration, Instant};

fn steadyctl(args: &[&str]) -> (bool, String, Duration) {
    let t = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_steadyctl"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t.elapsed(),
    )
}

#[test]
fn no_daemon_is_one_line_within_the_timeout() {
    let prefix = format!("nobody-{}", std::process::id());
    let (ok, err, took) = steadyctl(&["status", "--prefix", &prefix, "--timeout-ms", "300"]);
    assert!(!ok);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("no answer from steadyd within 300 ms"),
        "{err}"
    );
    assert!(took < Duration::from_secs(5), "took {took:?}");
}

#[test]
fn bad_arguments_are_one_line() {
    for (args, needle) in [
        (
            vec!["setpoint", "0.01,0.04"],
            "three comma-separated numbers",
        ),
        (vec!["phri", "maybe"], "maybe"),
        (vec!["set", "kp=3"], "unknown gain 'kp'"),
        (vec!["set", "km=abc"], "'abc' is not a number"),
        (
            vec!["learn", "save", "../etc"],
            "tool name '../etc' is not valid",
        ),
        (vec!["payload", "attach"], "use 'attach KG' or 'detach'"),
        (vec!["status", "--prefix", "a/b"], "'a/b'"),
        (
            vec!["bench", "--seconds", "0"],
            "--seconds 0 is out of range",
        ),
        (
            vec!["bench", "--seconds", "nan"],
            "--seconds NaN is out of range",
        ),
        (
            vec!["bench", "--daemon-core", "64"],
            "--daemon-core 64 does not exist",
        ),
        (vec!["bench", "--priority", "100"], "100 is not in 1..=99"),
        (vec!["bench", "--load", "disk"], "disk"),
    ] {
        let (ok, err, _) = steadyctl(&args);
        assert!(!ok, "{args:?} accepted");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: '{err}' lacks '{needle}'");
    }
}

/// steadyctl runs the steadyd and steady-plant next to it and builds nothing: a copy alone in
/// a folder says which are missing and how to build them, at once.
#[test]
fn a_launch_without_the_binaries_beside_it_is_one_line() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("steadyctl-alone-{}", std::process::id()))
        .join("debug");
    std::fs::create_dir_all(&dir).unwrap();
    let lonely = dir.join("steadyctl");
    let _ = std::fs::remove_file(&lonely);
    // A hard link, not a copy: a file just written can still be open for writing in a
    // child another test forks meanwhile, and exec then fails with "text file busy".
    std::fs::hard_link(env!("CARGO_BIN_EXE_steadyctl"), &lonely).unwrap();
    let prefix = format!("alone-{}", std::process::id());
    let demo_out = dir.join("demo");
    let demo_out = demo_out.to_str().unwrap();
    for args in [
        vec!["up", "--prefix", &prefix],
        vec!["demo", "--prefix", &prefix, "--out", demo_out],
        vec![
            "soak",
            "--prefix",
            &prefix,
            "--seconds",
            "1",
            "--out",
            demo_out,
        ],
        vec![
            "bench",
            "--prefix",
            &prefix,
            "--seconds",
            "1",
            "--daemon-core",
            "0",
        ],
    ] {
        let t = Instant::now();
        let out = Command::new(&lonely).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains("steadyd and steady-plant not found next to steadyctl")
                && err.contains("`cargo build -p steady-daemon -p steady-plant`"),
            "{args:?}: {err}"
        );
        assert!(t.elapsed() < Duration::from_secs(5), "{args:?}");
    }
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}
