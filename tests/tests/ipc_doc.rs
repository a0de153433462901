//! docs/ipc.md's "Value limits" table against the code: every `default` the table gives
//! is the value of the one definition its `setting` names, and every limit listed here
//! is in the table. A limit changed in the code and not in the docs fails here.

use std::collections::BTreeMap;
use steady_control::cycle::{CommandLimits, SETTLE_FORCE_N, SETTLE_S, combination};
use steady_daemon::config::Config;
use steady_daemon::rate_limit::{BURST, REQUESTS_PER_S};
use steady_plant::backend::SimLimits;

/// Each documented setting, from where the code defines it.
fn from_the_code() -> BTreeMap<&'static str, f64> {
    let limits = CommandLimits::default();
    let sim = SimLimits::default();
    let learning_bound_n = Config::default()
        .learning
        .bound_n
        .expect("a default learning bound");
    BTreeMap::from([
        ("max_stiffness_n_per_m", limits.max_stiffness_n_per_m),
        ("max_damping_n_s_per_m", limits.max_damping_n_s_per_m),
        ("min_eta", 0.0),
        ("stiffness_margin", combination::STIFFNESS_MARGIN),
        ("min_damping_ratio", combination::MIN_DAMPING_RATIO),
        ("max_transition_s", limits.max_transition_s),
        (
            "min_singularity_measure",
            steady_control::workspace::MIN_SINGULARITY_MEASURE,
        ),
        ("workspace_margin_m", combination::WORKSPACE_MARGIN_M),
        ("limit_fraction", combination::LIMIT_FRACTION),
        ("max_track_radius_m", limits.max_track_radius_m),
        ("min_track_period_s", limits.min_track_period_s),
        ("learning_bound_n", learning_bound_n),
        ("settle_force_n", SETTLE_FORCE_N),
        ("settle_s", SETTLE_S),
        ("pending_commands", steady_daemon::link::PENDING as f64),
        ("requests_per_s", REQUESTS_PER_S),
        ("burst", BURST),
        ("max_payload_kg", sim.max_payload_kg),
        ("max_push_n", sim.max_push_n),
        ("max_hand_s", sim.max_hand_s),
        ("max_guide_distance_m", sim.max_guide_distance_m),
        (
            "max_guide_stiffness_n_per_m",
            sim.max_guide_stiffness_n_per_m,
        ),
    ])
}

/// (setting, default) of each row of the table that names a setting.
fn documented() -> Vec<(String, f64)> {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/ipc.md")).unwrap();
    let section = text
        .split("\n## Value limits\n")
        .nth(1)
        .expect("docs/ipc.md has a \"## Value limits\" section");
    let section = section.split("\n## ").next().unwrap();
    section
        .lines()
        .filter(|line| line.starts_with("| ") && !line.starts_with("| request"))
        .filter_map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let (setting, default) = (cells[5], cells[6]);
            let setting = setting.trim_matches('`');
            (!setting.is_empty()).then(|| {
                let value = default
                    .parse()
                    .unwrap_or_else(|_| panic!("{setting}: default '{default}' is not a number"));
                (setting.to_string(), value)
            })
        })
        .collect()
}

#[test]
fn every_documented_limit_is_the_codes() {
    let code = from_the_code();
    let docs = documented();
    assert!(docs.len() >= 20, "{docs:?}");
    for (setting, value) in &docs {
        let actual = code.get(setting.as_str()).unwrap_or_else(|| {
            panic!("docs/ipc.md names `{setting}`, which this test does not know")
        });
        assert_eq!(
            value, actual,
            "docs/ipc.md gives {setting} = {value}, the code {actual}"
        );
    }
    for setting in code.keys() {
        assert!(
            docs.iter().any(|(s, _)| s == setting),
            "{setting} is not in docs/ipc.md's value limits"
        );
    }
}
