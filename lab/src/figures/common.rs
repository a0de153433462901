//! What several figures read from their runs and how they draw it.

use super::Done;
use super::judge::{mean, tail};
use crate::output::{series_t, series_xy};
use crate::scenario::{PERIOD_S, Task};
use crate::sim::Sample;
use steady_plot::{Panel, Series};

/// Gravity as the figures weigh a payload, m/s^2.
pub const G: f64 = 9.81;
/// Table I's simulation stiffness, N/m.
const KM: f64 = 38.44;

/// The letter of panel `i`: a, b, c, ...
pub fn letter(i: usize) -> char {
    (b'a' + i as u8) as char
}

/// The last period of the concave square.
pub fn last_period(d: &Done) -> &[Sample] {
    tail(&d.result.samples, d.result.scenario.square.period_s())
}

/// The sample at `t_s`, or the last one.
pub fn sample_at(samples: &[Sample], t_s: f64) -> &Sample {
    &samples[((t_s / PERIOD_S).round() as usize).min(samples.len() - 1)]
}

/// The learned force's mean where it is read: the last second of a set-point run, the
/// last period of a tracking run (it ripples with the square).
pub fn final_u_y(d: &Done) -> f64 {
    match d.result.scenario.task {
        Task::SetPoint => mean(tail(&d.result.samples, 1.0), |s| s.u_n.y),
        Task::Track => mean(last_period(d), |s| s.u_n.y),
    }
}

/// The mean of y - y_d over the last period: how far the path sags.
pub fn mean_y_shift(d: &Done) -> f64 {
    mean(last_period(d), |x| x.x_m.y - x.x_d_m.y)
}

/// Metres as millimetres, three decimals.
pub fn mm(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

/// Seconds, or "never".
pub fn opt_s(v: Option<f64>) -> String {
    v.map_or("never".into(), |t| format!("{t:.2}"))
}

/// A fraction as a percentage, one decimal, or "-".
pub fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.1}", x * 100.0))
}

pub fn joined(items: impl Iterator<Item = String>, separator: &str) -> String {
    items.collect::<Vec<_>>().join(separator)
}

/// A table's rows of two columns, a name and its value.
pub fn two_columns<const N: usize>(rows: [(&str, String); N]) -> Vec<Vec<String>> {
    rows.into_iter()
        .map(|(name, value)| vec![name.into(), value])
        .collect()
}

/// Panel `i`: the last period's path in the x-y plane against the desired one.
pub fn path_panel(i: usize, what: &str, d: &Done) -> Panel {
    let tail = last_period(d);
    Panel {
        title: format!("({}) {what}, last period", letter(i)),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![
            series_xy(tail, "desired", 7, true),
            series_xy(tail, "actual", 0, false),
        ],
        equal_aspect: true,
        ..Panel::default()
    }
}

/// The weight m g of `grams`, dashed.
pub fn mg_line(samples: &[Sample], grams: f64) -> Series {
    series_t(samples, "m g", 7, true, move |_| grams / 1e3 * G)
}

/// The offset -m g / Km the paper's (8) settles at with an unknown payload.
pub fn expected_shift(grams: f64) -> f64 {
    -grams / 1e3 * G / KM
}

/// The shifts payloads cause without learning, against -m g / Km (Figs. 3 and 5).
#[derive(Default)]
pub struct Shifts {
    /// The largest relative difference; infinite for a shift that is not downward.
    pub worst_rel: f64,
    values: Vec<f64>,
    pub paper_values: Vec<[String; 3]>,
}

impl Shifts {
    pub fn add(&mut self, what: &str, grams: f64, got: f64) {
        let expected = expected_shift(grams);
        let rel = (got - expected).abs() / expected.abs();
        self.worst_rel = self
            .worst_rel
            .max(if got < 0.0 { rel } else { f64::INFINITY });
        self.values.push(got);
        self.paper_values.push([
            format!("{what}, {grams} g [mm]"),
            format!("-m g / Km = {}", mm(expected)),
            mm(got),
        ]);
    }

    /// Downward and larger with each heavier payload.
    pub fn grow(&self) -> bool {
        self.values.windows(2).all(|w| w[1] < w[0])
    }

    pub fn list(&self) -> String {
        joined(self.values.iter().map(|o| format!("{} mm", mm(*o))), ", ")
    }
}
