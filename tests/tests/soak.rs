//! The soak's short version: 40 s of random commands, payloads and pushes with two
//! injected plant crashes. The 30-minute run is a script (scripts/soak.sh) and its record
//! is in docs/reliability.md.

use serde_json::Value;
use std::process::Command;
use steady_tests::binary;

#[test]
fn a_short_soak_passes_every_check_with_two_injected_crashes() {
    let dir = std::env::temp_dir().join(format!("steady-soak-{}", std::process::id()));
    let out = Command::new(binary("steadyctl"))
        .args([
            "soak",
            "--json",
            "--seconds",
            "40",
            "--kill-plant-every",
            "15",
        ])
        .args(["--prefix", &steady_tests::unique_prefix("soak")])
        .arg("--out")
        .arg(&dir)
        // Under cargo, steadyctl would first build its sibling binaries; the test has.
        .env_remove("CARGO")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {stdout} {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert!(out.status.success(), "{v:#}");
    assert_eq!(v["passed"], true, "{v:#}");
    assert_eq!(v["injected_faults"], 2, "{v:#}");
    assert_eq!(v["unexpected_faults"].as_array().unwrap().len(), 0);
    assert!(v["actions"].as_u64().unwrap() >= 15, "{v:#}");
    assert!(v["telemetry_messages"].as_u64().unwrap() > 3000, "{v:#}");
    assert_eq!(v["rt_project_allocations_after_warm_up"], 0);
    // Each injected crash left its black box.
    let boxes = std::fs::read_dir(dir.join("blackbox")).unwrap().count();
    assert_eq!(boxes, 2, "black boxes: {boxes}");
    std::fs::remove_dir_all(&dir).ok();
}
