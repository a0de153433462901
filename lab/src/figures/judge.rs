//! How a figure is judged: each sentence of the paper it reproduces becomes a `Check`, a
//! measured number against a threshold. The thresholds are fixed here, before any run is
//! looked at, and each is derived from the paper's words (docs/lab.md lists them):
//!
//! - `CONVERGED`: a learned force "converges to" m g when its mean over the last second
//!   (set-point) or the last period (tracking) is within 1 % of m g.
//! - `SMOOTH`: a learning curve converges "smoothly" when it never exceeds m g by more than
//!   2 % (the band Fig. 2's convergence is judged in); above that it "oscillates".
//! - `VERY_GOOD` / `ACCURATE`: an error is "very good" or "recovered to be accurate" when
//!   it is at most 1 % (set-point) or 10 % (tracking, where the payload's inertia is not in
//!   the model) of the shift m g / Km the payload causes without learning.
//! - `HELD_M`: a tool "kept at a fixed position" or "moved to wherever the user wanted" is
//!   within 0.5 mm, the band in which the lab counts a set-point as reached.
//! - `ALIKE`: two learning curves are "very similar" when their RMS gap is at most 10 % of
//!   m g.

pub use crate::metrics::tail;
use crate::scenario::PERIOD_S;
use crate::sim::Sample;
use nalgebra::Vector3;

pub const CONVERGED: f64 = 0.01;
pub const SMOOTH: f64 = 0.02;
pub const VERY_GOOD: f64 = 0.01;
pub const ACCURATE: f64 = 0.10;
pub const HELD_M: f64 = crate::metrics::SETTLE_BAND_M;
pub const ALIKE: f64 = 0.10;
/// The payloads of the simulations are attached after the start-up interpolation (t1 =
/// 2 s) has ended, as the paper's experiments attach them to a robot already holding.
pub const ATTACH_S: f64 = 3.0;

/// One sentence of the paper and the number that tests it.
pub struct Check {
    /// The paper's words.
    pub paper: &'static str,
    /// What is measured, against which threshold.
    pub criterion: String,
    pub measured: String,
    pub holds: bool,
}

impl Check {
    pub fn new(
        paper: &'static str,
        criterion: impl Into<String>,
        measured: impl Into<String>,
        holds: bool,
    ) -> Self {
        Self {
            paper,
            criterion: criterion.into(),
            measured: measured.into(),
            holds,
        }
    }
}

/// The samples from `from_s` on.
pub fn since(samples: &[Sample], from_s: f64) -> &[Sample] {
    let i = ((from_s / PERIOD_S).round() as usize).min(samples.len());
    &samples[i..]
}

/// The samples in [from_s, to_s).
pub fn window(samples: &[Sample], from_s: f64, to_s: f64) -> &[Sample] {
    let at = |t: f64| ((t / PERIOD_S).round() as usize).min(samples.len());
    &samples[at(from_s)..at(to_s).max(at(from_s))]
}

pub fn mean(samples: &[Sample], value: impl Fn(&Sample) -> f64) -> f64 {
    samples.iter().map(value).sum::<f64>() / samples.len().max(1) as f64
}

pub fn rms(samples: &[Sample], value: impl Fn(&Sample) -> f64) -> f64 {
    mean(samples, |s| value(s).powi(2)).sqrt()
}

/// How far u_y rises above m g after the payload is attached, as a fraction of m g (0 if
/// it never does).
pub fn overshoot(samples: &[Sample], attach_s: f64, mg: f64) -> f64 {
    let peak = since(samples, attach_s)
        .iter()
        .map(|s| s.u_n.y)
        .fold(f64::MIN, f64::max);
    (peak / mg - 1.0).max(0.0)
}

/// The first time after which u_y stays within `band` (a fraction) of m g.
pub fn learned_by(samples: &[Sample], mg: f64, band: f64) -> Option<f64> {
    match samples
        .iter()
        .rposition(|s| (s.u_n.y - mg).abs() > band * mg)
    {
        None => samples.first().map(|s| s.t_s),
        Some(i) if i + 1 < samples.len() => Some(samples[i + 1].t_s),
        Some(_) => None,
    }
}

/// The first time u_y reaches `fraction` of m g: how fast a curve rises, whether or not
/// it then oscillates.
pub fn rises_by(samples: &[Sample], mg: f64, fraction: f64) -> Option<f64> {
    samples
        .iter()
        .find(|s| s.u_n.y >= fraction * mg)
        .map(|s| s.t_s)
}

/// The tool's mean position over `samples`.
pub fn centre_m(samples: &[Sample]) -> Vector3<f64> {
    samples.iter().map(|s| s.x_m).sum::<Vector3<f64>>() / samples.len().max(1) as f64
}

/// The largest distance of the tool from its mean position over `samples`.
pub fn spread_m(samples: &[Sample]) -> f64 {
    let centre = centre_m(samples);
    samples
        .iter()
        .map(|s| (s.x_m - centre).norm())
        .fold(0.0, f64::max)
}

pub fn all_hold(checks: &[Check]) -> bool {
    !checks.is_empty() && checks.iter().all(|c| c.holds)
}

/// "yes"/"no" for the report.
pub fn yes(holds: bool) -> &'static str {
    if holds { "yes" } else { "**no**" }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn curve(values: &[f64]) -> Vec<Sample> {
        values
            .iter()
            .enumerate()
            .map(|(k, &u)| Sample {
                t_s: k as f64 * PERIOD_S,
                x_d_m: Vector3::zeros(),
                x_m: Vector3::new(0.0, u * 1e-3, 0.0),
                u_n: Vector3::new(0.0, u, 0.0),
                tau_nm: Vector3::zeros(),
                d_hat_n: None,
                f_ext_n: Vector3::zeros(),
                qd_rad_per_s: Vector3::zeros(),
                qd_used_rad_per_s: Vector3::zeros(),
                mode: steady_control::cycle::Mode::Holding,
                fault_bits: 0,
                flags: 0,
            })
            .collect()
    }

    #[test]
    fn overshoot_and_learning_time_read_the_curve() {
        // Rises to 1.1 m g, comes back to m g.
        let s = curve(&[0.0, 0.5, 1.1, 1.015, 0.99, 1.0, 1.0]);
        assert!((overshoot(&s, 0.0, 1.0) - 0.1).abs() < 1e-12);
        assert_eq!(learned_by(&s, 1.0, 0.02), Some(3.0 * PERIOD_S));
        // Never above m g: no overshoot; never within 1 %: never learned.
        let slow = curve(&[0.0, 0.5, 0.9]);
        assert_eq!(overshoot(&slow, 0.0, 1.0), 0.0);
        assert_eq!(learned_by(&slow, 1.0, 0.01), None);
        assert_eq!(rises_by(&s, 1.0, 0.9), Some(2.0 * PERIOD_S));
        assert_eq!(rises_by(&slow, 1.0, 0.95), None);
        assert!((spread_m(&slow) - 1.4e-3 / 3.0).abs() < 1e-12);
        assert!((mean(&slow, |x| x.u_n.y) - 1.4 / 3.0).abs() < 1e-12);
        assert_eq!(window(&s, 2.0 * PERIOD_S, 4.0 * PERIOD_S).len(), 2);
        assert_eq!(tail(&s, 2.0 * PERIOD_S).len(), 2);
    }
}
