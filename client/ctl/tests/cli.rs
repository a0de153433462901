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
