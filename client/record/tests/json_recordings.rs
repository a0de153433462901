//! Recordings made before the channels were protobuf (JSON, up to 2026-12-17) still read:
//! `data/json-recording-2026-12-17.mcap` is 101 cycles recorded then by `steadyctl record`
//! from a simulated plant holding its set-point.

use std::path::{Path, PathBuf};
use steady_record::read::Recording;

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/json-recording-2026-12-17.mcap")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("steady-json-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_json_recording_reads_message_for_message() {
    let rec = Recording::open(&fixture()).unwrap();
    assert!(!rec.cut_off());
    let counts = rec.counts();
    for topic in [
        "/joint_states",
        "/pose",
        "/set_point",
        "/torque",
        "/learning",
        "/timing",
    ] {
        assert_eq!(counts[topic], 101, "{topic}");
    }
    let mut cycles = Vec::new();
    let mut set_points = Vec::new();
    rec.for_each(|m| {
        match m.topic.as_str() {
            "/torque" => cycles.push(m.value["cycle"].as_u64().unwrap()),
            "/set_point" => set_points.push(m.value["pose"]["position"]["x"].as_f64().unwrap()),
            _ => {}
        }
        Ok(())
    })
    .unwrap();
    assert_eq!(cycles, (2920..=3020).collect::<Vec<_>>());
    // The simulation's default set-point, (10, 40, 0) mm.
    assert!(
        set_points.iter().all(|x| (x - 0.010).abs() < 1e-12),
        "{set_points:?}"
    );
}

#[test]
fn a_json_recording_exports_and_plots() {
    let dir = scratch("export");
    steady_record::export::export_csv(&fixture(), &dir).unwrap();
    let torque = std::fs::read_to_string(dir.join("torque.csv")).unwrap();
    let mut lines = torque.lines();
    assert_eq!(
        lines.next().unwrap(),
        "log_time_ns,timestamp.sec,timestamp.nsec,cycle,tau_nm[0],tau_nm[1],tau_nm[2]"
    );
    assert_eq!(lines.count(), 101);
    let pngs = steady_record::plot::plot(&fixture(), &dir.join("png")).unwrap();
    assert_eq!(pngs.len(), 5);
    for png in pngs {
        assert!(
            std::fs::metadata(&png).unwrap().len() > 10_000,
            "{}",
            png.display()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
