//! steadyd refuses bad configuration with one line that names the problem.

use std::process::Command;

fn steadyd(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_steadyd"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_configuration_is_one_clear_line() {
    let dir = std::env::temp_dir().join(format!("steadyd-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "[gains]\nstiffness_n_per_m = -1.0\n",
            "stiffness_n_per_m = -1 must be greater than zero",
        ),
        ("[learning]\nt_it_s = 0.0015\n", "t_it_s = 0.0015"),
        ("set_point_m = [0.0, 0.0, 0.5]\n", "out of reach"),
        ("period_us = 10\n", "period_us = 10 is out of range"),
        ("gainz = 3\n", "unknown field"),
        (
            "[calibration]\ndirection = [1, 0, -1]\n",
            "[calibration] is no longer read: the calibration is the plant's own",
        ),
        (
            "[plant]\ncalibration_id = \"0xzz\"\n",
            "[plant] calibration_id = '0xzz' is not a 64-bit hexadecimal fingerprint",
        ),
        // The priority rule of every binary, and the folders checked at start
        // rather than at the first fault.
        (
            "priority = 200\n",
            "priority = 200 is out of range: SCHED_FIFO priorities are 1 to 99",
        ),
        (
            "blackbox_dir = \"/proc/1/nope\"\n",
            "blackbox_dir = /proc/1/nope: cannot create it",
        ),
        (
            "hdr_dir = \"/proc/1/nope\"\n",
            "hdr_dir = /proc/1/nope: cannot create it",
        ),
        // Git would learn up to 7 N, and the safety monitor faults at 6 N.
        (
            "startup_velocity = \"ramp\"\n",
            "startup_velocity = 'ramp' is not known: scaled (the paper's (12)) or interpolated",
        ),
        (
            "[learning]\nbound_n = 7.0\n",
            "[learning] bound_n = 7 N is above [safety] learned_force_max_n = 6 N",
        ),
        (
            "view_root = \"/proc/1/nope\"\n",
            "view_root: IPC root /proc/1/nope",
        ),
    ];
    for (i, (toml, needle)) in cases.iter().enumerate() {
        let path = dir.join(format!("c{i}.toml"));
        std::fs::write(&path, toml).unwrap();
        let (ok, err) = steadyd(&["--config", path.to_str().unwrap(), "--prefix", "cli-test"]);
        assert!(!ok, "{toml} accepted");
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
        assert!(err.contains(needle), "'{err}' does not name '{needle}'");
    }
    let (ok, err) = steadyd(&["--no-pacing", "--prefix", "cli-test"]);
    assert!(
        !ok && err.contains("--no-pacing needs --clock lockstep"),
        "{err}"
    );
    for core in ["4096", "100000"] {
        let (ok, err) = steadyd(&["--core", core, "--prefix", "cli-test"]);
        assert!(
            !ok && err.contains(&format!("core {core} does not exist")),
            "{err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    }
    let (ok, err) = steadyd(&["--prefix", "bad/prefix"]);
    assert!(!ok && err.contains("'bad/prefix'"), "{err}");
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/config/steadyd.toml");
    let config = steady_daemon::config::Config::load(std::path::Path::new(example)).unwrap();
    config
        .controller()
        .expect("the documented example is valid");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_limits_table_bounds_the_configured_gains_too() {
    let parse = |text: &str| -> steady_daemon::config::Config { toml::from_str(text).unwrap() };
    let e = parse("[gains]\nstiffness_n_per_m = 600.0\n")
        .controller()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "[gains] stiffness_n_per_m = 600 is above its limit limits.max_stiffness_n_per_m = 500"
    );
    // Raising the limit lets the same gain through.
    parse("[gains]\nstiffness_n_per_m = 600.0\n[limits]\nmax_stiffness_n_per_m = 700.0\n")
        .controller()
        .unwrap();
    let e = parse("[limits]\nmax_track_radius_m = -1.0\n")
        .controller()
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "[limits] limits.max_track_radius_m = -1 must be greater than zero"
    );
    let unknown = toml::from_str::<steady_daemon::config::Config>("[limits]\nmax_speed = 1.0\n");
    assert!(
        unknown
            .unwrap_err()
            .to_string()
            .contains("unknown field `max_speed`"),
        "unknown keys are refused"
    );
}

/// Steadyd starts with the ramp's own velocity (no run past the
/// set-point), in its defaults and in the documented example alike; "scaled" remains.
#[test]
fn steadyd_starts_with_the_interpolations_own_velocity_and_the_papers_form_stays_selectable() {
    use steady_control::StartupVelocity;
    let parse = |text: &str| -> steady_daemon::config::Config { toml::from_str(text).unwrap() };
    let velocity = |c: steady_daemon::config::Config| c.controller().unwrap().startup_velocity;
    assert_eq!(velocity(parse("")), StartupVelocity::Interpolated);
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/config/steadyd.toml");
    let documented = steady_daemon::config::Config::load(std::path::Path::new(example)).unwrap();
    assert_eq!(velocity(documented), StartupVelocity::Interpolated);
    assert_eq!(
        velocity(parse("startup_velocity = \"scaled\"\n")),
        StartupVelocity::Scaled
    );
}
