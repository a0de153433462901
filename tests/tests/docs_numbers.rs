//! Numbers the docs state in prose, against the code that defines them: a value changed
//! in the code and not in the docs fails here.

use steady_rt::TimingProfile;

fn doc(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../docs")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The paragraph (blank-line delimited) of `text` that contains `needle`.
fn paragraph<'a>(text: &'a str, needle: &str) -> &'a str {
    text.split("\n\n")
        .find(|p| p.contains(needle))
        .unwrap_or_else(|| panic!("no paragraph with {needle:?}"))
}

fn ms(v: f64) -> String {
    format!("{v} ms")
}

#[test]
fn the_plants_watchdog_is_documented_as_the_timing_profiles_timeouts() {
    let general = ms(TimingProfile::General.stale_timeout_ms());
    let strict = ms(TimingProfile::Strict.stale_timeout_ms());
    let lockstep = ms(TimingProfile::LOCKSTEP_TIMEOUT_MS);
    for (file, needle) in [
        ("daemon.md", "- **Watchdog**: no command"),
        (
            "reliability.md",
            "steady-plant: no DAC command for its watchdog",
        ),
    ] {
        let text = doc(file);
        let p = paragraph(&text, needle);
        for value in [&general, &strict, &lockstep] {
            assert!(p.contains(value.as_str()), "{file}: no {value} in\n{p}");
        }
    }
    let control = doc("control.md");
    let stall = paragraph(&control, "the plant's watchdog (the same");
    for value in [&general, &strict] {
        assert!(
            stall.contains(value.as_str()),
            "control.md: no {value} in\n{stall}"
        );
    }
}
