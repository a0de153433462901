//! `steadyctl plot FILE.mcap --out DIR`: PNGs of a recording, drawn with steady-plot:
//! position against set-point per axis, the learned force and payload estimate, the
//! torques, the loop's timing, and the paper's Fig. 11 layout (position and torque with the
//! periods the daemon held shaded).

use crate::RecordError;
use crate::channels as ch;
use crate::read::Recording;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use steady_cli::FileError;
use steady_plot::{Envelope, Figure, Panel, Series, render_png};

/// Buckets kept per series: each keeps its lowest and highest point, so a spike in a
/// 30-minute run still shows.
const BUCKETS: u64 = 4000;

/// The value at a message path like `pose.position.x` or `tau_nm[1]`.
fn at(v: &Value, path: &str) -> Option<f64> {
    let mut v = v;
    for part in path.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        v = v.get(name)?;
        if let Some(i) = index {
            v = v.get(i)?;
        }
    }
    v.as_f64()
}

/// (topic, message path, scale) for every plotted series, by key.
const SERIES: [(&str, &str, &str, f64); 16] = [
    ("x", ch::POSE, "pose.position.x", 1e3),
    ("y", ch::POSE, "pose.position.y", 1e3),
    ("z", ch::POSE, "pose.position.z", 1e3),
    ("x_d", ch::SET_POINT, "pose.position.x", 1e3),
    ("y_d", ch::SET_POINT, "pose.position.y", 1e3),
    ("z_d", ch::SET_POINT, "pose.position.z", 1e3),
    ("u_x", ch::LEARNING, "learned_force_n[0]", 1.0),
    ("u_y", ch::LEARNING, "learned_force_n[1]", 1.0),
    ("u_z", ch::LEARNING, "learned_force_n[2]", 1.0),
    ("payload", ch::LEARNING, "payload_estimate_kg", 1e3),
    ("tau_1", ch::TORQUE, "tau_nm[0]", 1.0),
    ("tau_2", ch::TORQUE, "tau_nm[1]", 1.0),
    ("tau_3", ch::TORQUE, "tau_nm[2]", 1.0),
    ("wake", ch::TIMING, "wake_latency_ns", 1e-3),
    ("compute", ch::TIMING, "compute_ns", 1e-3),
    (
        "sensor_to_actuator",
        ch::TIMING,
        "sensor_to_actuator_ns",
        1e-3,
    ),
];

/// Writes positions.png, learning.png, torques.png and timing.png into `dir`.
pub fn plot(file: &Path, dir: &Path) -> Result<Vec<PathBuf>, RecordError> {
    let recording = Recording::open(file)?;
    std::fs::create_dir_all(dir).map_err(|e| FileError::new("create", dir, e))?;
    let counts = recording.counts();
    let mut series: BTreeMap<&str, Envelope> = SERIES
        .iter()
        .map(|(key, topic, _, _)| {
            (
                *key,
                Envelope::new(counts.get(*topic).copied().unwrap_or(0), BUCKETS),
            )
        })
        .collect();
    let mut start_ns = None;
    let mut holds = Holds::default();
    let wanted = |topic: &str| topic == ch::MODE || SERIES.iter().any(|(_, t, _, _)| *t == topic);
    recording.for_each_on(wanted, |m| {
        let start = *start_ns.get_or_insert(m.log_time_ns);
        let t = m.log_time_ns.saturating_sub(start) as f64 * 1e-9;
        if m.topic == ch::MODE {
            holds.mode_at(
                t,
                m.value.get("mode").and_then(Value::as_str) == Some("Holding"),
            );
        }
        for (key, topic, path, scale) in SERIES {
            if m.topic == topic
                && let Some(v) = at(&m.value, path)
                && let Some(envelope) = series.get_mut(key)
            {
                envelope.push(t, v * scale);
            }
        }
        Ok(())
    })?;
    if start_ns.is_none() {
        return Err(RecordError::NothingToPlot {
            path: file.to_path_buf(),
        });
    }
    let mut points: BTreeMap<&str, Vec<(f64, f64)>> =
        series.into_iter().map(|(k, e)| (k, e.finish())).collect();
    let end_s = points
        .values()
        .filter_map(|p| p.last().map(|q| q.0))
        .fold(0.0, f64::max);
    let held = holds.finish(end_s);
    // Fig. 11's two panels, drawn before the others take their series.
    let shaded_panel = |title: &str, y_label: &str, series: Vec<Series>| Panel {
        shaded: held.clone(),
        ..Panel::new(title, "t [s]", y_label, series)
    };
    let copy = |key: &str, color: usize| {
        Series::new(key, color, points.get(key).cloned().unwrap_or_default())
    };
    let application = Figure {
        title: format!(
            "{}: Fig. 11's layout, holds shaded",
            file.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ),
        // Side by side, as the paper's Fig. 11(b), and wide enough for the title.
        cols: 2,
        panels: vec![
            shaded_panel(
                "tool position",
                "position [mm]",
                vec![copy("x", 0), copy("y", 1), copy("z", 2)],
            ),
            shaded_panel(
                "torque sent",
                "tau [N m]",
                vec![copy("tau_1", 0), copy("tau_2", 1), copy("tau_3", 2)],
            ),
        ],
    };
    let mut line =
        |key: &str, color: usize| Series::new(key, color, points.remove(key).unwrap_or_default());
    let panel = |title: &str, y_label: &str, series| Panel::new(title, "t [s]", y_label, series);
    let name = file
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let figures = [
        (
            "positions.png",
            Figure {
                title: format!("{name}: tool position against set-point"),
                cols: 1,
                panels: vec![
                    panel("x", "x [mm]", vec![line("x_d", 7).dashed(), line("x", 0)]),
                    panel("y", "y [mm]", vec![line("y_d", 7).dashed(), line("y", 1)]),
                    panel("z", "z [mm]", vec![line("z_d", 7).dashed(), line("z", 2)]),
                ],
            },
        ),
        (
            "learning.png",
            Figure {
                title: format!("{name}: learned force and payload estimate"),
                cols: 1,
                panels: vec![
                    panel(
                        "learned force u",
                        "u [N]",
                        vec![line("u_x", 0), line("u_y", 1), line("u_z", 2)],
                    ),
                    panel(
                        "payload estimate u_y / g",
                        "payload [g]",
                        vec![line("payload", 3)],
                    ),
                ],
            },
        ),
        (
            "torques.png",
            Figure {
                title: format!("{name}: joint torques sent (after DAC quantisation)"),
                cols: 1,
                panels: vec![panel(
                    "torques",
                    "tau [N m]",
                    vec![line("tau_1", 0), line("tau_2", 1), line("tau_3", 2)],
                )],
            },
        ),
        (
            "timing.png",
            Figure {
                title: format!("{name}: loop timing per cycle"),
                cols: 1,
                panels: vec![
                    panel("wake latency", "latency [us]", vec![line("wake", 0)]),
                    panel(
                        "compute and sensor to actuator",
                        "time [us]",
                        vec![line("compute", 1), line("sensor_to_actuator", 2)],
                    ),
                ],
            },
        ),
    ];
    let mut written = Vec::new();
    for (file_name, figure) in figures
        .into_iter()
        .chain([("application.png", application)])
    {
        let path = dir.join(file_name);
        render_png(&figure, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// The intervals in which the daemon was in Holding, from the /mode messages (written on
/// change only).
#[derive(Default)]
struct Holds {
    since_s: Option<f64>,
    done: Vec<(f64, f64)>,
}

impl Holds {
    fn mode_at(&mut self, t_s: f64, holding: bool) {
        match (self.since_s, holding) {
            (None, true) => self.since_s = Some(t_s),
            (Some(from), false) => {
                self.done.push((from, t_s));
                self.since_s = None;
            }
            _ => {}
        }
    }

    fn finish(mut self, end_s: f64) -> Vec<(f64, f64)> {
        if let Some(from) = self.since_s {
            self.done.push((from, end_s.max(from)));
        }
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holding_periods_come_from_the_mode_changes() {
        let mut h = Holds::default();
        for (t, holding) in [
            (0.0, false),
            (2.0, true),
            (5.0, true),
            (9.0, false),
            (12.0, true),
        ] {
            h.mode_at(t, holding);
        }
        assert_eq!(h.finish(20.0), vec![(2.0, 9.0), (12.0, 20.0)]);
    }

    #[test]
    fn reads_message_paths() {
        let v: Value =
            serde_json::from_str(r#"{"pose":{"position":{"x":0.25}},"tau_nm":[1.0,2.5,3.0]}"#)
                .unwrap();
        assert_eq!(at(&v, "pose.position.x"), Some(0.25));
        assert_eq!(at(&v, "tau_nm[1]"), Some(2.5));
        assert_eq!(at(&v, "tau_nm[5]"), None);
        assert_eq!(at(&v, "missing"), None);
    }
}
