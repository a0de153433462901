//! The configuration is held to the rules the cycle applies to commands: a set-point outside the workspace box, gains that would fault the arm at
//! start and safety limits above the PHANTOM's ratings are refused, each naming the key;
//! no number in the file may be NaN or infinite.

use steady_daemon::config::Config;

fn parse(text: &str) -> Config {
    toml::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"))
}

fn refused(text: &str) -> String {
    match parse(text).controller() {
        Ok(_) => panic!("accepted: {text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_set_point_outside_the_workspace_box_is_refused() {
    // Reachable and inside the joint limits, 50 mm outside the box in x.
    let e = refused("set_point_m = [0.2, 0.04, 0.0]\n");
    assert!(
        e.starts_with("set_point_m: ") && e.contains("x = 200.0 mm is outside the workspace box"),
        "{e}"
    );
    // A box narrowed in [safety] moves the bound with it.
    let e = refused("[safety]\nworkspace_max_m = [0.005, 0.15, 0.15]\n");
    assert!(
        e.contains("set_point_m") && e.contains("x = 10.0 mm"),
        "{e}"
    );
}

#[test]
fn a_stiffness_that_faults_the_arm_is_refused_even_with_the_limit_raised() {
    // 1e12 N/m faulted at 2e7 N at start; raising [limits] must not let it through.
    let e = refused("[gains]\nstiffness_n_per_m = 1e12\n[limits]\nmax_stiffness_n_per_m = 1e13\n");
    assert!(
        e.starts_with("[gains] with [learning]: km = 1e12") && e.contains("unstable"),
        "{e}"
    );
    let e = refused("[learning]\ngamma = 1e6\n");
    assert!(
        e.contains("gamma = 1000000") && e.contains("max_stiffness_n_per_m = 500"),
        "{e}"
    );
    let e = refused("[learning]\neta = 10.0\n");
    assert!(
        e.contains("eta = 10") && e.contains("the learning diverges"),
        "{e}"
    );
    let e = refused("[gains]\nstiffness_n_per_m = 500.0\ndamping_n_s_per_m = 0.001\n");
    assert!(e.contains("km = 500, dm = 0.001"), "{e}");
    // Table I's columns pass.
    for (km, dm) in [(38.44, 12.40), (7.29, 5.40), (200.0, 2.0)] {
        parse(&format!(
            "[gains]\nstiffness_n_per_m = {km}\ndamping_n_s_per_m = {dm}\n"
        ))
        .controller()
        .unwrap_or_else(|e| panic!("km = {km}, dm = {dm}: {e}"));
    }
}

#[test]
fn safety_limits_above_the_phantom_ratings_are_refused() {
    let e = refused("[safety]\npeak_torque_nm = [100.0, 100.0, 100.0]\n");
    assert_eq!(
        e,
        "[safety]: peak_torque_nm = 100 is above the PHANTOM's rating 1.72: a limit may be lowered, not raised"
    );
    let e = refused("[safety]\nforce_max_n = 1e6\n");
    assert!(
        e.contains("force_max_n = 1000000") && e.contains("8.5"),
        "{e}"
    );
    let e = refused("[safety]\ncontinuous_torque_nm = [0.38, 0.5, 0.32]\n");
    assert!(e.contains("continuous_torque_nm = 0.5"), "{e}");
    let e = refused("[safety]\nworkspace_min_m = [-0.3, -0.1, -0.1]\n");
    assert!(e.contains("workspace_min_m x = -0.3 m"), "{e}");
    // Tighter is fine.
    parse("[safety]\nforce_max_n = 6.0\nlearned_force_max_n = 5.5\n")
        .controller()
        .unwrap();
}

#[test]
fn no_number_in_the_file_may_be_nan_or_infinite() {
    let keys = [
        ("", "set_point_m", "[{v}, 0.04, 0.0]"),
        ("", "startup_s", "{v}"),
        ("[timing]", "stale_timeout_ms", "{v}"),
        ("[timing]", "phase_offset_us", "{v}"),
        ("[gains]", "stiffness_n_per_m", "{v}"),
        ("[gains]", "damping_n_s_per_m", "{v}"),
        ("[learning]", "gamma", "{v}"),
        ("[learning]", "eta", "{v}"),
        ("[learning]", "t_it_s", "{v}"),
        ("[learning]", "bound_n", "{v}"),
        ("[safety]", "continuous_torque_nm", "[0.38, {v}, 0.32]"),
        ("[safety]", "peak_torque_nm", "[1.72, 1.45, {v}]"),
        ("[safety]", "force_max_n", "{v}"),
        ("[safety]", "workspace_min_m", "[-0.15, {v}, -0.1]"),
        ("[safety]", "workspace_max_m", "[0.15, 0.15, {v}]"),
        ("[safety]", "speed_max_m_per_s", "{v}"),
        ("[safety]", "learned_force_max_n", "{v}"),
        ("[safety]", "torque_rate_max_nm_per_s", "{v}"),
        ("[limits]", "max_transition_s", "{v}"),
        ("[limits]", "max_track_radius_m", "{v}"),
        ("[limits]", "min_track_period_s", "{v}"),
        ("[limits]", "max_stiffness_n_per_m", "{v}"),
        ("[limits]", "max_damping_n_s_per_m", "{v}"),
    ];
    for v in ["nan", "inf", "-inf"] {
        for (table, key, value) in keys {
            let text = format!("{table}\n{key} = {}\n", value.replace("{v}", v));
            let e = refused(&text);
            assert!(e.contains(key), "{text}: '{e}' does not name {key}");
        }
    }
}
