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

/// Writes positions.png, learning.png, torques.png, timing.png and application.png into
/// `dir`.
pub fn plot(file: &Path, dir: &Path) -> Result<Vec<PathBuf>, RecordError> {
    let recording = Recording::open(file)?;
    std::fs::create_dir_all(dir).map_err(|e| FileError::new("create", dir, e))?;
    let traces = Traces::read(&recording, file)?;
    let name = file
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let mut written = Vec::new();
    for (file_name, figure) in traces.figures(&name) {
        let path = dir.join(file_name);
        render_png(&figure, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// Every series' points by key (time from the first message, in s), and the periods the
/// daemon held.
struct Traces {
    points: BTreeMap<&'static str, Vec<(f64, f64)>>,
    held: Vec<(f64, f64)>,
}

impl Traces {
    fn read(recording: &Recording, file: &Path) -> Result<Self, RecordError> {
        let counts = recording.counts();
        let mut envelopes: Vec<Envelope> = SERIES
            .iter()
            .map(|(_, topic, _, _)| {
                Envelope::new(counts.get(*topic).copied().unwrap_or(0), BUCKETS)
            })
            .collect();
        let mut start_ns = None;
        let mut holds = Holds::default();
        let wanted =
            |topic: &str| topic == ch::MODE || SERIES.iter().any(|(_, t, _, _)| *t == topic);
        recording.for_each_on(wanted, |m| {
            let start = *start_ns.get_or_insert(m.log_time_ns);
            let t = m.log_time_ns.saturating_sub(start) as f64 * 1e-9;
            if m.topic == ch::MODE {
                holds.mode_at(
                    t,
                    m.value.get("mode").and_then(Value::as_str) == Some("Holding"),
                );
            }
            for ((_, topic, path, scale), envelope) in SERIES.iter().zip(&mut envelopes) {
                if m.topic == *topic
                    && let Some(v) = at(&m.value, path)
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
        let points: BTreeMap<_, _> = SERIES
            .iter()
            .zip(envelopes)
            .map(|((key, _, _, _), e)| (*key, e.finish()))
            .collect();
        let end_s = points
            .values()
            .filter_map(|p| p.last().map(|q| q.0))
            .fold(0.0, f64::max);
        Ok(Self {
            points,
            held: holds.finish(end_s),
        })
    }

    /// The five figures, by file name, titled after the recording's `name`.
    fn figures(&self, name: &str) -> [(&'static str, Figure); 5] {
        let figure = |file, title: &str, cols, panels| {
            let title = format!("{name}: {title}");
            (
                file,
                Figure {
                    title,
                    cols,
                    panels,
                },
            )
        };
        let line = |key, color| self.line(key, color);
        let positions = (0..3).map(|axis| self.against_set_point(axis)).collect();
        let (u, payload) = (self.xyz(["u_x", "u_y", "u_z"]), vec![line("payload", 3)]);
        let timing = vec![line("compute", 1), line("sensor_to_actuator", 2)];
        [
            figure(
                "positions.png",
                "tool position against set-point",
                1,
                positions,
            ),
            figure(
                "learning.png",
                "learned force and payload estimate",
                1,
                vec![
                    panel("learned force u", "u [N]", u),
                    panel("payload estimate u_y / g", "payload [g]", payload),
                ],
            ),
            figure(
                "torques.png",
                "joint torques sent (after DAC quantisation)",
                1,
                vec![panel("torques", "tau [N m]", self.xyz(TORQUES))],
            ),
            figure(
                "timing.png",
                "loop timing per cycle",
                1,
                vec![
                    panel("wake latency", "latency [us]", vec![line("wake", 0)]),
                    panel("compute and sensor to actuator", "time [us]", timing),
                ],
            ),
            // Side by side, as the paper's Fig. 11(b), and wide enough for the title.
            figure(
                "application.png",
                "Fig. 11's layout, holds shaded",
                2,
                vec![
                    self.shaded(panel("tool position", "position [mm]", self.xyz(AXES))),
                    self.shaded(panel("torque sent", "tau [N m]", self.xyz(TORQUES))),
                ],
            ),
        ]
    }

    fn line(&self, key: &str, color: usize) -> Series {
        let points = self.points.get(key).cloned().unwrap_or_default();
        Series::new(key, color, points)
    }

    /// Three series in the palette's first three colours.
    fn xyz(&self, keys: [&str; 3]) -> Vec<Series> {
        keys.into_iter()
            .zip(0..)
            .map(|(key, color)| self.line(key, color))
            .collect()
    }

    /// One axis of the tool's position, its set-point dashed behind it.
    fn against_set_point(&self, axis: usize) -> Panel {
        let key = AXES[axis];
        let set_point = self.line(&format!("{key}_d"), 7).dashed();
        panel(
            key,
            &format!("{key} [mm]"),
            vec![set_point, self.line(key, axis)],
        )
    }

    /// `panel` with the periods the daemon held shaded.
    fn shaded(&self, panel: Panel) -> Panel {
        Panel {
            shaded: self.held.clone(),
            ..panel
        }
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];
const TORQUES: [&str; 3] = ["tau_1", "tau_2", "tau_3"];

fn panel(title: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel::new(title, "t [s]", y_label, series)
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
