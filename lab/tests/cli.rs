//! End to end: spawn the steady-lab binary, parse what it prints.

use serde_json::Value;
use std::process::{Command, Output};

const G: f64 = 9.81;

fn lab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_steady-lab"))
        .args(args)
        .output()
        .expect("steady-lab runs")
}

/// `lab` with the arguments written as one line (none has a space).
fn lab_of(args: &str) -> Output {
    lab(&args.split_whitespace().collect::<Vec<_>>())
}

fn json_of(args: &str) -> Value {
    json(&args.split_whitespace().collect::<Vec<_>>())
}

fn json(args: &[&str]) -> Value {
    let out = lab(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn vec3(v: &Value, key: &str) -> [f64; 3] {
    let a = v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} missing in {v}"));
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn set_point_with_125_g_learns_m_g() {
    let v = json_of("run --scenario setpoint --payload 0.125 --json");
    let uy = vec3(&v, "learned_force_n")[1];
    assert!((uy - 0.125 * G).abs() < 0.01 * 0.125 * G, "u_y = {uy}");
    assert!((num(&v, "payload_estimate_kg") - 0.125).abs() < 0.00125);
    assert!(num(&v, "final_error_m") < 1e-4);
    for key in [
        "steady_offset_m",
        "rmse_m",
        "settle_time_s",
        "max_error_m",
        "steps",
        "wall_s",
    ] {
        assert!(!v[key].is_null(), "{key} is null in {v}");
    }
    assert_eq!(v["steps"].as_u64(), Some(15_000));
}

#[test]
fn pure_impedance_offset_is_m_g_over_km() {
    let v = json_of("run --scenario setpoint --payload 0.125 --learner none --json");
    let offset = vec3(&v, "steady_offset_m")[1];
    let want = -0.125 * G / 38.44;
    assert!(
        (offset - want).abs() < 0.02 * want.abs(),
        "offset {offset}, want {want}"
    );
    assert!(
        v["settle_time_s"].is_null(),
        "a sagging arm never settles: {v}"
    );
    // The experiment column of Table I is softer: the same payload sags 5x more.
    let v = json_of(
        "run --scenario setpoint --payload 0.025 --learner none --preset experiment --json",
    );
    let want = -0.025 * G / 7.29;
    let offset = vec3(&v, "steady_offset_m")[1];
    assert!(
        (offset - want).abs() < 0.02 * want.abs(),
        "experiment preset offset {offset}, want {want}"
    );
}

#[test]
fn concave_square_tracking_with_and_without_learning() {
    let git = json_of("run --scenario track --payload 0.125 --json");
    assert!(
        num(&git, "rmse_m") < 5e-4,
        "Git RMSE {}",
        num(&git, "rmse_m")
    );
    let none = json_of("run --scenario track --payload 0.125 --learner none --json");
    let want = -0.125 * G / 38.44;
    let shift = vec3(&none, "steady_offset_m")[1];
    assert!(
        (shift - want).abs() < 0.05 * want.abs(),
        "impedance shift {shift}, want about {want}"
    );
    assert!(num(&none, "rmse_m") > 0.9 * want.abs());
}

#[test]
fn encoder_path_and_baseline_also_learn() {
    let v = json_of("run --scenario setpoint --payload 0.125 --encoder --json");
    assert!(
        (num(&v, "payload_estimate_kg") - 0.125).abs() < 0.00125,
        "{v}"
    );
    let v =
        json_of("run --scenario setpoint --payload 0.125 --learner deluca --eta 1 --t-it 1 --json");
    assert!(
        (num(&v, "payload_estimate_kg") - 0.125).abs() < 0.00125,
        "De Luca-Panzieri: {v}"
    );
    let v = json_of(
        "run --scenario track --payload 0.025 --observer ndob --attach-at 3 --duration 12 --json",
    );
    assert!(
        (num(&v, "payload_estimate_kg") - 0.025).abs() < 0.0005,
        "{v}"
    );
}

#[test]
fn model_output_agrees_with_the_model_crate() {
    let v = json_of("model --q 0.1,-0.2,0.3 --qd 0.5,-1,2 --payload 0.05 --json");
    let model = steady_model::PhantomModel::default()
        .with_payload(0.05)
        .unwrap();
    let q = nalgebra::Vector3::new(0.1, -0.2, 0.3);
    let qd = nalgebra::Vector3::new(0.5, -1.0, 2.0);
    let t = model.terms(&q, &qd);
    for (i, x) in vec3(&v, "x").iter().enumerate() {
        assert!((x - t.x_m[i]).abs() < 1e-15);
        assert!((vec3(&v, "G")[i] - t.gravity[i]).abs() < 1e-15);
    }
    for (key, m) in [("J", t.jacobian), ("M", t.mass), ("C", t.coriolis)] {
        for r in 0..3 {
            for c in 0..3 {
                let got = v[key][r][c].as_f64().unwrap();
                assert!(
                    (got - m[(r, c)]).abs() < 1e-15,
                    "{key}[{r}][{c}] = {got}, want {}",
                    m[(r, c)]
                );
            }
        }
    }
}

#[test]
fn certify_reports_the_condition() {
    let v = json_of("certify --payload 0.125 --json");
    assert_eq!(v["stiffness_condition_holds"], Value::Bool(true));
    assert_eq!(v["gamma_condition_holds"], Value::Bool(false));
    assert!(num(&v, "b") > 30.0 && num(&v, "alpha") < 1.0, "{v}");
    let text = String::from_utf8(lab_of("certify --payload 0.125").stdout).unwrap();
    assert!(
        text.contains("does not hold") && text.contains("only sufficient"),
        "{text}"
    );
}

#[test]
fn run_writes_csv_and_plots() {
    let dir = std::env::temp_dir().join(format!("steady-lab-run-{}", std::process::id()));
    let out = lab(&[
        "run",
        "--scenario",
        "track",
        "--payload",
        "0.025",
        "--duration",
        "2",
        "--observer",
        "ndob",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t_s,x_d_x_m")
            && header.contains("u_y_n")
            && header.contains("tau_1_nm")
            && header.contains("d_hat_y_n"),
        "{header}"
    );
    assert_eq!(lines.count(), 2000);
    let png = std::fs::read(dir.join("run.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn reproduce_writes_every_figure_and_the_report() {
    let dir = std::env::temp_dir().join(format!("steady-lab-reproduce-{}", std::process::id()));
    let out = lab(&["reproduce", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let progress = String::from_utf8_lossy(&out.stderr);
    assert!(progress.contains("[105/105]"), "progress lines: {progress}");
    for fig in [
        "fig02", "fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10", "fig11",
        "baseline", "session", "velocity",
    ] {
        let png = std::fs::read(dir.join(format!("{fig}.png")))
            .unwrap_or_else(|_| panic!("{fig}.png missing"));
        assert!(png.starts_with(b"\x89PNG"), "{fig}.png is not a PNG");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for fig in [
        "fig02", "fig08", "fig10", "fig11", "baseline", "session", "velocity",
    ] {
        assert!(report.contains(&format!("## {fig}")), "report lacks {fig}");
    }
    // Every check is a row with the paper's words, a criterion, a measurement and a
    // verdict; a figure shows the paper's behaviour only when all of its checks hold.
    let checks: Vec<&str> = report
        .lines()
        .filter(|l| l.ends_with("| yes |") || l.ends_with("| **no** |"))
        .collect();
    assert!(checks.len() >= 40, "{} checks", checks.len());
    let failed = checks.iter().filter(|l| l.ends_with("| **no** |")).count();
    let verdicts = report.matches("**Shows the paper's behaviour").count();
    let not = report.matches("**Does NOT show all").count();
    assert_eq!(verdicts + not, 13, "{report}");
    // The velocity estimators' comparison: the default's four claims hold.
    let velocity = &report[report.find("## velocity").unwrap()..];
    let velocity = &velocity[..velocity.find("\n---").unwrap_or(velocity.len())];
    assert!(
        velocity.contains("**Shows the paper's behaviour: all 5 checks hold.**"),
        "{velocity}"
    );
    assert!(not <= failed, "{not} figures fail on {failed} checks");
    // The summary counts the paper's ten figures and reports the other two apart; which
    // of them hold is the report's finding (docs/lab.md), not fixed here.
    let summary = report.lines().last().unwrap();
    assert!(summary.contains(" of 10 paper figures show"), "{summary}");
    assert!(
        summary.contains("Not paper figures, reported apart: baseline"),
        "{summary}"
    );
    // Where the paper states a number, it stands beside ours.
    assert!(
        report.contains("| Km, simulations [N/m] | 38.44 I | 38.44 I |"),
        "{report}"
    );
    assert!(
        report.contains("| offset y, 25 g [mm] | -m g / Km = -6.380 |"),
        "{report}"
    );
    let csvs = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "csv")
        })
        .count();
    assert_eq!(csvs, 105, "one CSV per run");
    std::fs::remove_dir_all(&dir).ok();
}

fn fails_with(args: &[&str], needle: &str) {
    let out = lab(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(
        err.contains(needle),
        "{args:?}: '{err}' does not name '{needle}'"
    );
    assert!(out.stdout.is_empty(), "nothing on stdout on error");
}

#[test]
fn bad_arguments_fail_with_one_line_naming_the_problem() {
    fails_with(&["run", "--scenario", "circle"], "circle");
    fails_with(
        &[
            "run",
            "--scenario",
            "setpoint",
            "--encoder",
            "--velocity-hz",
            "10",
        ],
        "--velocity-hz does not apply to --velocity default",
    );
    fails_with(
        &[
            "run",
            "--scenario",
            "setpoint",
            "--encoder",
            "--velocity",
            "observer",
            "--tracking-hz",
            "600",
        ],
        "observer_tracking_hz = 600",
    );
    fails_with(
        &[
            "run",
            "--scenario",
            "setpoint",
            "--encoder",
            "--velocity",
            "observer",
            "--velocity-hz",
            "80",
            "--tracking-hz",
            "20",
        ],
        "must be at least observer_interaction_hz",
    );
    fails_with(
        &[
            "run",
            "--scenario",
            "setpoint",
            "--encoder",
            "--velocity",
            "foaw",
            "--foaw-window",
            "64",
        ],
        "foaw_max_window = 64",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--payload", "-0.1"],
        "payload_kg = -0.1",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--payload", "NaN"],
        "payload_kg = NaN",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--payload", "inf"],
        "payload_kg = inf",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--km", "NaN"],
        "stiffness_n_per_m = NaN",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--dm", "-1"],
        "damping_n_s_per_m = -1",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--eta", "-1"],
        "eta = -1",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--t-it", "0.0005"],
        "t_it_s = 0.0005",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--set-point", "0,0,0.5"],
        "out of reach",
    );
    fails_with(
        &[
            "run",
            "--scenario",
            "setpoint",
            "--set-point",
            "0,0.5188,-0.2035",
        ],
        "near a singularity",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--set-point", "0,0.1,-0.2"],
        "q3 = -108.0 deg is outside [-29, 214] deg",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--set-point", "1,2"],
        "three comma-separated numbers",
    );
    fails_with(
        &["run", "--scenario", "track", "--learner", "deluca"],
        "set-point method",
    );
    fails_with(
        &["run", "--scenario", "setpoint", "--duration", "0"],
        "duration_s = 0",
    );
    fails_with(&["model", "--q", "nan,0,0"], "q = NaN");
    fails_with(&["certify", "--gamma", "0"], "gamma = 0");
}

/// 250 g at the set-point needs more than joint 2's continuous torque; the motors' heat
/// model decides how long it is held: the run says how long the tool can be held from cold, warns at 80 % and
/// faults at 100 % about then. The paper's ideal actuator never faults.
#[test]
fn a_run_stops_where_steadyd_would_and_the_ideal_actuator_does_not() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "--scenario",
            "setpoint",
            "--payload",
            "0.25",
            "--json",
        ];
        args.extend(extra);
        json(&args)
    };
    let short = run(&["--duration", "15"]);
    assert!(short["fault_at_s"].is_null(), "{short}");
    let from_cold_s = num(&short, "hold_from_cold_s");
    assert!((120.0..600.0).contains(&from_cold_s), "{from_cold_s} s");
    let long = run(&["--duration", "600"]);
    let at = num(&long, "fault_at_s");
    assert_eq!(
        long["fault_bits"].as_u64(),
        Some(steady_control::cycle::fault_bits::MOTOR_HOT as u64)
    );
    // As predicted from the held torque, within the start's few seconds.
    assert!(
        (at - from_cold_s).abs() < 0.05 * from_cold_s,
        "fault at {at} s, predicted {from_cold_s} s"
    );
    let warned = num(&long, "motor_warm_at_s");
    assert!(warned < at - 10.0, "warned at {warned} s, fault at {at} s");
    let ideal = run(&["--duration", "600", "--ideal-actuator"]);
    assert!(ideal["fault_at_s"].is_null(), "{ideal}");
    assert!((num(&ideal, "payload_estimate_kg") - 0.25).abs() < 0.0025);
    // 25 g is well within the ratings: no fault either way, held for ever.
    let light = json_of("run --scenario setpoint --payload 0.025 --json");
    assert!(light["fault_at_s"].is_null(), "{light}");
    assert!(light["hold_from_cold_s"].is_null(), "{light}");
}

/// Through encoder counts at the daemon's gains (Table I's
/// simulation row), the interpolation's own velocity brings the tool to the set-point
/// without running past it, with no tool and with a 50 g tool from t = 0; (12) as printed
/// runs 4.4 and 3.8 mm past it (the lab's default, kept for the paper's figures).
#[test]
fn the_interpolated_start_stays_within_0_2_mm_of_the_set_point_and_the_papers_form_does_not() {
    for payload in ["0", "0.05"] {
        let run = |velocity: &str| {
            num(
                &json(&[
                    "run",
                    "--scenario",
                    "setpoint",
                    "--encoder",
                    "--duration",
                    "6",
                    "--startup-velocity",
                    velocity,
                    "--payload",
                    payload,
                    "--json",
                ]),
                "startup_overshoot_m",
            )
        };
        let interpolated = run("interpolated");
        assert!(
            interpolated <= 0.2e-3,
            "{payload} kg: {:.3} mm past the set-point",
            interpolated * 1e3
        );
        let scaled = run("scaled");
        assert!(
            scaled > 2e-3,
            "{payload} kg, (12) as printed: {:.3} mm",
            scaled * 1e3
        );
    }
}

/// The torque's standard deviation on a still hold, through encoder counts. On the ideal
/// measurement path it is nothing; with the low-pass velocity it is the buzz of 17.7,
/// 17.9, 12.8 mN m; the default observer keeps it within 2 mN m per joint, with and
/// without a tool (docs/control.md, "Velocity from encoder counts").
#[test]
fn the_still_holds_torque_noise_is_measured_per_joint() {
    let sd = |extra: &[&str]| {
        let mut args = vec![
            "run",
            "--scenario",
            "setpoint",
            "--duration",
            "12",
            "--json",
        ];
        args.extend(extra);
        vec3(&json(&args), "hold_torque_sd_nm")
    };
    let ideal = sd(&[]);
    assert!(ideal.iter().all(|s| *s < 1e-4), "{ideal:?} N m");
    let low_pass = sd(&["--encoder", "--velocity", "low-pass"]);
    assert!(
        low_pass.iter().all(|s| (0.01..0.03).contains(s)),
        "{low_pass:?} N m"
    );
    for payload in ["0", "0.05", "0.25"] {
        let observer = sd(&["--encoder", "--payload", payload]);
        assert!(
            observer.iter().all(|s| (1e-5..2e-3).contains(s)),
            "{payload} kg: {observer:?} N m"
        );
    }
    // A tracking run has no still hold.
    let track = json_of("run --scenario track --duration 10 --json");
    assert!(track["hold_torque_sd_nm"].is_null(), "{track}");
}

/// The paper's figures through encoder counts and DAC codes with the default velocity
/// observer: the same figures hold as with the exact velocity. Fig. 7(c)'s "almost the
/// same" gap and Fig. 10's push and move checks fail on every path, the exact one
/// included (docs/lab.md).
#[test]
fn the_paper_figures_through_encoder_counts_keep_their_learning_checks() {
    let dir = std::env::temp_dir().join(format!("steady-lab-encoder-{}", std::process::id()));
    let out = lab(&[
        "reproduce",
        "--out",
        dir.to_str().unwrap(),
        "--encoder",
        "default",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("Every run through encoder counts and DAC codes, the velocity estimated by the observer estimator."),
        "{report}"
    );
    let section = |fig: &str| {
        let at = report
            .find(&format!("## {fig}:"))
            .unwrap_or_else(|| panic!("{fig} missing"));
        let rest = &report[at + 3..];
        rest[..rest.find("\n## ").unwrap_or(rest.len())].to_string()
    };
    for fig in [
        "fig02", "fig03", "fig04", "fig05", "fig06", "fig08", "fig09", "fig11",
    ] {
        let s = section(fig);
        assert!(s.contains("**Shows the paper's behaviour"), "{fig}: {s}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
