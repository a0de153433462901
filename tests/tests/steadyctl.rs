//! steadyctl against real processes: pHRI, pushes, payload learning, tools, the demo.

use std::time::Duration;
use steady_ipc::*;
use steady_tests::{Rig, command};

fn ctl(rig: &Rig, args: &[&str]) -> (bool, String, String) {
    let out = command("steadyctl")
        .args(args)
        .args(["--prefix", &rig.names.prefix])
        .env("STEADY_HOME", home())
        // Under cargo, steadyctl would first build its sibling binaries; the test has.
        .env_remove("CARGO")
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(rig: &Rig, args: &[&str]) -> String {
    let (ok, out, err) = ctl(rig, args);
    assert!(ok, "steadyctl {args:?}: {err}");
    out
}

/// Saved tools go to a folder of this test run, not the user's.
fn home() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("steady-home-{}", std::process::id()))
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// A converged hold with 25 g, in lockstep paced at 1 kHz (deterministic and robust).
fn converged_rig(test: &str) -> Rig {
    let rig = Rig::start(test, &["--payload", "0.025"], &["--clock", "lockstep"]);
    rig.wait_until(Duration::from_secs(30), |s| s.cycle > 8000);
    rig
}

#[test]
fn phri_off_rejects_a_push_and_phri_on_follows_it() {
    let rig = converged_rig("ctl-phri");
    let set_point = rig.status().set_point_m;
    // Waits count the lockstep loop's cycles (1 ms of the plant's time each), not the
    // wall clock: a loaded host runs the pair slower than real time.
    let after_cycles = |n: u64| {
        let from = rig.status().cycle;
        rig.wait_until(Duration::from_secs(60), |s| s.cycle >= from + n);
    };
    ok(&rig, &["push", "0.3,0,0", "--for", "0.5"]);
    after_cycles(300);
    let during = rig.status();
    assert!(
        dist(&during.x_m, &set_point) > 2e-3,
        "the push moved the tool: {:?}",
        during.x_m
    );
    after_cycles(3000);
    let after = rig.status();
    assert!(
        dist(&after.x_m, &set_point) < 0.5e-3,
        "back within 0.5 mm: {} m",
        dist(&after.x_m, &set_point)
    );
    // steadyd takes pHRI only from a settled hold: the spring's force under its threshold
    // for half a second, which the push's return reaches about 2.8 s after it ends.
    let settled = rig.wait_until(Duration::from_secs(60), |s| {
        s.flags & status_flags::HOLD_SETTLED != 0
    });
    assert!(
        settled.cycle < after.cycle + 5000,
        "settled {} cycles after the return",
        settled.cycle - after.cycle
    );

    ok(&rig, &["phri", "on"]);
    ok(&rig, &["push", "0.3,0,0", "--for", "0.5"]);
    after_cycles(1000);
    let moved = rig.status();
    assert!(
        moved.x_m[0] - set_point[0] > 5e-3,
        "pHRI on follows the hand: {:?}",
        moved.x_m
    );

    // `hold` under the hand is refused, exit 1, pHRI stays on; so is
    // a change of the learned force.
    let (held_ok, _, why) = ctl(&rig, &["hold"]);
    assert!(!held_ok, "hold during pHRI was accepted");
    assert!(
        why.contains("pHRI is on: switch it off before holding"),
        "{why}"
    );
    let (loaded_ok, _, why) = ctl(&rig, &["learn", "reset"]);
    assert!(!loaded_ok, "learn reset during pHRI was accepted");
    assert!(why.contains("changing the learned force"), "{why}");
    assert_ne!(rig.status().flags & status_flags::PHRI_ENABLED, 0);

    // Off latches the pose at the switch: no jump in the next 100 ms.
    let before = rig.status().x_m;
    ok(&rig, &["phri", "off"]);
    let mut peak = 0.0_f64;
    for _ in 0..10 {
        peak = peak.max(dist(&rig.status().x_m, &before));
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(peak < 0.5e-3, "jump of {peak} m after pHRI off");
    let held = rig.status();
    assert!(
        dist(&held.set_point_m, &before) < 0.5e-3,
        "x* = {:?}",
        held.set_point_m
    );
}

#[test]
fn payload_attach_is_learned_and_tools_round_trip() {
    let rig = Rig::start("ctl-payload", &[], &["--clock", "lockstep", "--no-pacing"]);
    rig.wait_until(Duration::from_secs(30), |s| s.cycle > 3000);
    let out = ok(&rig, &["payload", "attach", "0.1", "--json"]);
    assert!(out.contains("\"payload_kg\":0.1"), "{out}");
    // 12 s of control time after the attach: Git at Table I converges in about 5 s.
    let attached_at = rig.status().cycle;
    let s = rig.wait_until(Duration::from_secs(60), |s| s.cycle > attached_at + 12_000);
    assert!(
        (s.payload_estimate_kg - 0.1).abs() < 0.02 * 0.1,
        "estimate {} kg",
        s.payload_estimate_kg
    );
    let json: serde_json_lite::Value = serde_json_lite::parse(&ok(&rig, &["status", "--json"]));
    assert!((json.number("payload_estimate_g") - 100.0).abs() < 2.0);

    // Learning off, so that u changes only by our commands while we look at it.
    ok(&rig, &["learn", "off"]);
    let saved = rig.status().learned_force_n[1];
    ok(&rig, &["learn", "save", "scope-a"]);
    ok(&rig, &["learn", "reset"]);
    assert!(rig.status().learned_force_n[1].abs() < 0.05);
    ok(&rig, &["learn", "load", "scope-a"]);
    let loaded = rig.status().learned_force_n[1];
    assert_eq!(loaded, saved, "loaded u_y {loaded}, saved {saved}");
    assert!(home().join("tools/scope-a.toml").exists());
    std::fs::remove_dir_all(home()).ok();
}

#[test]
fn invalid_commands_are_refused_and_the_daemon_keeps_running() {
    let rig = Rig::start("ctl-invalid", &[], &["--clock", "lockstep", "--no-pacing"]);
    let before = rig.status();
    for (args, needle) in [
        (vec!["setpoint", "0,0,0.5"], "out of reach"),
        (vec!["set", "km=-3"], "stiffness_n_per_m = -3"),
        (vec!["set", "t_it=0.0015"], "t_it"),
        (
            vec!["track", "concave-square", "--radius", "0.2"],
            "radius_m = 0.2",
        ),
        (vec!["payload", "attach", "5"], "at most 2 kg"),
        (vec!["push", "50,0,0"], "at most 10 N"),
        (vec!["phri", "off"], "pHRI is already off"),
        // A NaN from a user is an error, never "unchanged", and nothing else applies.
        (
            vec!["set", "km=nan"],
            "stiffness_n_per_m = NaN is not a finite number",
        ),
        (
            vec!["set", "km=nan", "dm=13"],
            "stiffness_n_per_m = NaN is not a finite number",
        ),
    ] {
        let (ok, _, err) = ctl(&rig, &args);
        assert!(!ok, "{args:?} accepted");
        assert!(err.contains(needle), "{args:?}: '{err}' lacks '{needle}'");
    }
    // It runs on into its hold, unfaulted, with nothing the refused commands named changed.
    // (How far the start-up has got by now depends on the machine's speed: no-pacing.)
    let c = rig.status().cycle;
    let after = rig.wait_until(Duration::from_secs(20), |s| {
        s.fault_bits != 0 || (s.cycle > c + 500 && s.mode == Mode::Holding as u32)
    });
    assert_eq!(after.fault_bits, 0, "{}", after.fault_reason.text());
    assert_eq!(after.set_point_m, before.set_point_m);
    assert_eq!(after.stiffness_n_per_m, before.stiffness_n_per_m);
    assert_eq!(after.damping_n_s_per_m, before.damping_n_s_per_m);
    assert_eq!(after.t_it_s, before.t_it_s);
    assert_eq!(after.flags & status_flags::PHRI_ENABLED, 0);
}

#[test]
fn the_demo_runs_to_completion() {
    let _cores = steady_tests::exclusive("cores");
    let dir = std::env::temp_dir().join(format!("steady-demo-{}", std::process::id()));
    let out = steady_tests::run_ok(
        command("steadyctl")
            .args([
                "demo",
                "--json",
                "--prefix",
                &format!("d{}", std::process::id()),
                "--out",
            ])
            .arg(&dir),
    );
    let summary = serde_json_lite::parse(&String::from_utf8_lossy(&out.stdout));
    let learned = summary.number("learned_g.after_50g");
    assert!((learned - 50.0).abs() < 1.0, "learned {learned} g");
    // The 50 g hold through encoder counts and the velocity observer, live: the low-pass
    // it replaced gave 10-17 mN m here.
    for j in 0..3 {
        let sd = summary.number(&format!("hold_torque_sd_mnm.{j}"));
        assert!((0.0..4.0).contains(&sd), "joint {}: sd {sd} mN m", j + 1);
    }
    // Production's timing: the general profile's 40 ms, no override of the demo's own.
    assert_eq!(summary.number("daemon_stale_timeout_ms"), 40.0);
    // Its duration (about 25 s here) is a figure for docs/client.md, not a test.
    for f in [
        "summary.json",
        "recording.mcap",
        "csv/pose.csv",
        "csv/learning.csv",
        "positions.png",
        "learning.png",
        "torques.png",
        "timing.png",
        // The paper's Fig. 11 from the live run: position and torque, holds shaded.
        "application.png",
        "timing.hlog",
        "steadyd.toml",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    // The whole session, every cycle from the daemon's first.
    assert_eq!(summary.number("recording.first_cycle"), 1.0);
    assert!(summary.number("recording.cycles") > 15_000.0);
    std::fs::remove_dir_all(&dir).ok();
}

/// JSON output read by dotted path.
mod serde_json_lite {
    pub struct Value(serde_json::Value);

    pub fn parse(text: &str) -> Value {
        Value(serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}")))
    }

    impl Value {
        /// A number by dotted path from the top, e.g. "learned_g.after_50g".
        pub fn number(&self, path: &str) -> f64 {
            let v = path
                .split('.')
                .fold(&self.0, |v, key| match key.parse::<usize>() {
                    Ok(i) => &v[i],
                    Err(_) => &v[key],
                });
            v.as_f64()
                .unwrap_or_else(|| panic!("{path} is not a number in {}", self.0))
        }

        pub fn text(&self, path: &str) -> String {
            let v = path.split('.').fold(&self.0, |v, key| &v[key]);
            v.as_str()
                .unwrap_or_else(|| panic!("{path} is not a string in {}", self.0))
                .to_string()
        }
    }
}

#[test]
fn stats_report_histograms_write_hdr_logs_and_reset() {
    let dir = home().join("hdr");
    let _ = std::fs::remove_dir_all(&dir);
    let folder = dir.to_str().unwrap();
    let rig = Rig::start(
        "ctl-stats",
        &["--hdr-dir", folder],
        &["--clock", "lockstep", "--hdr-dir", folder],
    );
    rig.wait_until(Duration::from_secs(20), |s| s.cycle > 1500);
    let hlog = dir.join("timing.hlog");
    let out = ok(&rig, &["stats", "--json", "--hdr", "timing.hlog"]);
    let v = serde_json_lite::parse(&out);
    assert_eq!(v.text("hdr_file"), hlog.display().to_string(), "{out}");
    let cycles = v.number("cycles") - v.number("dropped_records");
    let stale = v.number("stale_cycles");
    let count = |figure: &str| v.number(&format!("{figure}.count"));
    // Nanoseconds, and the figures they name: a period's median is the 1 ms period, a
    // wake's and a compute's are well under it (a unit or a field mixed up is off by
    // 1 000, not by a stall).
    let p50 = |figure: &str| v.number(&format!("{figure}.p50_ns"));
    assert!((5e5..2e6).contains(&p50("period")), "{out}");
    for figure in ["wake_latency", "compute", "step"] {
        assert!((1.0..5e5).contains(&p50(figure)), "{figure}: {out}");
    }
    // One record per cycle (paced lockstep times every wake); compute, step and sensor to
    // actuator only where a new sample came.
    assert_eq!(count("wake_latency"), cycles, "{out}");
    // The first cycle has no period before it (the histograms were not reset).
    assert_eq!(count("period"), cycles - 1.0, "{out}");
    assert_eq!(count("compute"), cycles - stale, "{out}");
    assert_eq!(count("step"), cycles - stale, "{out}");
    let sensor_to_actuators = count("sensor_to_actuator");
    assert!(
        sensor_to_actuators >= cycles - stale - 1.0 && sensor_to_actuators <= cycles,
        "{out}"
    );
    let log = std::fs::read_to_string(&hlog).unwrap();
    for tag in [
        "Tag=wake_latency",
        "Tag=compute",
        "Tag=step",
        "Tag=sensor_to_actuator",
        "Tag=period",
    ] {
        assert!(log.contains(tag), "{tag} missing in the interval log");
    }
    ok(&rig, &["stats", "--reset"]);
    let after = serde_json_lite::parse(&ok(&rig, &["stats", "--json"]));
    assert!(
        after.number("wake_latency.count") < 200.0,
        "reset did not clear the histograms"
    );
    // A path is refused before anything is sent; an existing file is
    // never truncated; a link planted in the folder is never followed.
    let (ok_path, _, err) = ctl(&rig, &["stats", "--hdr", "/etc/x.hlog"]);
    assert!(
        !ok_path && err.contains("give a file name, not a path"),
        "{err}"
    );
    let (ok_again, _, err) = ctl(&rig, &["stats", "--hdr", "timing.hlog"]);
    assert!(!ok_again && err.contains("already exists"), "{err}");
    assert_eq!(std::fs::read_to_string(&hlog).unwrap(), log);
    let victim = home().join("victim.txt");
    std::fs::write(&victim, "keep").unwrap();
    std::os::unix::fs::symlink(&victim, dir.join("link.hlog")).unwrap();
    let (ok_link, _, err) = ctl(&rig, &["stats", "--hdr", "link.hlog"]);
    assert!(!ok_link && err.contains("link.hlog"), "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
    // The plant's loop answers the same request on its own service (lockstep: no wake).
    let out = ok(&rig, &["stats", "--plant", "--json", "--hdr", "plant.hlog"]);
    let v = serde_json_lite::parse(&out);
    assert!(v.number("cycles") > 100.0, "{out}");
    assert!(
        std::fs::read_to_string(dir.join("plant.hlog"))
            .unwrap()
            .contains("Tag=step")
    );
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_file(&victim).ok();
}

/// `steadyctl status | head -0`: a reader that closed its end. Printing to it panicked
/// ("failed printing to stdout: Broken pipe", exit 101); a one-shot command now ends as
/// Unix tools do, by SIGPIPE, saying nothing.
#[test]
fn a_closed_stdout_ends_a_one_shot_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let rig = Rig::start("closed-stdout", &[], &["--clock", "lockstep"]);
    let mut child = command("steadyctl")
        .args(["--prefix", &rig.names.prefix, "status"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(!said.contains("panicked"), "{said}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {said}",
        out.status
    );
}
