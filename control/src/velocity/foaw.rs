//! First-order adaptive windowing (FOAW, end-fit form; Janabi-Sharifi, Hayward and Chen,
//! IEEE TCST 2000): the velocity is the slope over the longest recent window whose
//! straight line stays within the quantisation band of every sample inside it. Still or
//! slow, the window grows and a count's step is divided by many periods; fast, it shrinks
//! to a few periods and the estimate keeps up.

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, positive};

/// The longest window the ring holds, samples.
pub const FOAW_CAPACITY: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveWindow {
    period_s: f64,
    max_window: usize,
    /// Per joint: how far a sample may sit from the window's line, rad.
    band_rad: Vector3<f64>,
    /// The angles, newest at `head`; `len` of them are valid.
    ring: [Vector3<f64>; FOAW_CAPACITY],
    head: usize,
    len: usize,
    qd_rad_per_s: Vector3<f64>,
}

impl AdaptiveWindow {
    /// `band_rad` is the uncertainty of one reading: one count per joint, since the true
    /// angle is anywhere within the count and two readings' errors differ by up to one.
    pub fn new(
        max_window: usize,
        band_rad: Vector3<f64>,
        period_s: f64,
    ) -> Result<Self, ControlError> {
        positive("period_s", period_s)?;
        for b in band_rad.iter() {
            positive("foaw_band_rad", *b)?;
        }
        if !(2..FOAW_CAPACITY).contains(&max_window) {
            return Err(InvalidValue::OutOfRange {
                name: "foaw_max_window",
                value: max_window as f64,
                reason: "must be at least 2 samples and below the ring's 64",
            }
            .into());
        }
        Ok(Self {
            period_s,
            max_window,
            band_rad,
            ring: [Vector3::zeros(); FOAW_CAPACITY],
            head: 0,
            len: 0,
            qd_rad_per_s: Vector3::zeros(),
        })
    }

    /// The sample `back` periods ago (0: the newest).
    fn at(&self, back: usize) -> &Vector3<f64> {
        &self.ring[(self.head + FOAW_CAPACITY - back) % FOAW_CAPACITY]
    }

    /// Feeds one sample taken `periods` after the previous one. Missed samples are filled
    /// on the line between the two readings, so the window still counts periods.
    #[inline]
    pub fn update(&mut self, q_rad: &Vector3<f64>, periods: u32) -> Vector3<f64> {
        if self.len == 0 {
            self.push(q_rad);
            return self.qd_rad_per_s;
        }
        let gap = (periods.max(1) as usize).min(self.max_window);
        let last = *self.at(0);
        for i in 1..gap {
            self.push(&(last + (q_rad - last) * (i as f64 / gap as f64)));
        }
        self.push(q_rad);
        for joint in 0..3 {
            self.qd_rad_per_s[joint] = self.joint_slope(joint);
        }
        self.qd_rad_per_s
    }

    fn push(&mut self, q_rad: &Vector3<f64>) {
        self.head = (self.head + 1) % FOAW_CAPACITY;
        self.ring[self.head] = *q_rad;
        self.len = (self.len + 1).min(FOAW_CAPACITY);
    }

    /// The end-fit slope of the longest window that every sample inside fits.
    fn joint_slope(&self, joint: usize) -> f64 {
        let newest = self.at(0)[joint];
        let band = self.band_rad[joint];
        let longest = self.max_window.min(self.len - 1);
        let mut slope = (newest - self.at(1)[joint]) / self.period_s;
        for n in 2..=longest {
            let candidate = (newest - self.at(n)[joint]) / (n as f64 * self.period_s);
            let fits = (1..n).all(|i| {
                let on_line = newest - candidate * i as f64 * self.period_s;
                (self.at(i)[joint] - on_line).abs() <= band
            });
            if !fits {
                break;
            }
            slope = candidate;
        }
        slope
    }

    pub fn reset(&mut self) {
        self.len = 0;
        self.qd_rad_per_s = Vector3::zeros();
    }

    pub fn velocity(&self) -> &Vector3<f64> {
        &self.qd_rad_per_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const COUNT_RAD: f64 = 1.153e-4;

    fn quantised(q: f64) -> f64 {
        (q / COUNT_RAD).floor() * COUNT_RAD
    }

    /// A slow ramp of 0.01 rad/s crosses a count every 11.5 ms: a backward difference
    /// reads 0 or 0.115 rad/s, the adaptive window reads the ramp to within a few percent.
    #[test]
    fn a_slow_ramp_through_counts_reads_its_rate_not_count_steps() {
        let (period_s, rate) = (0.001, 0.01);
        let mut w = AdaptiveWindow::new(32, Vector3::repeat(COUNT_RAD), period_s).unwrap();
        let mut worst = 0.0_f64;
        for k in 0..2000 {
            let q = Vector3::repeat(quantised(rate * period_s * k as f64));
            let v = w.update(&q, 1);
            if k > 100 {
                worst = worst.max((v.x - rate).abs());
            }
        }
        assert!(worst < 0.5 * rate, "worst error {worst} rad/s");
    }

    /// A fast ramp (2 rad/s, 17 counts a period) keeps up: the window's line fits, so the
    /// estimate is the rate to within one count over the window.
    #[test]
    fn a_fast_ramp_is_read_at_once() {
        let (period_s, rate) = (0.001, 2.0);
        let mut w = AdaptiveWindow::new(32, Vector3::repeat(COUNT_RAD), period_s).unwrap();
        let mut v = Vector3::zeros();
        for k in 0..50 {
            v = w.update(&Vector3::repeat(quantised(rate * period_s * k as f64)), 1);
        }
        assert!((v.x - rate).abs() < COUNT_RAD / period_s, "{}", v.x);
    }

    /// A stop: after a ramp the angle stays; within a few windows the estimate is zero,
    /// not a slope averaged over the move.
    #[test]
    fn a_stop_is_seen_within_the_window() {
        let period_s = 0.001;
        let mut w = AdaptiveWindow::new(32, Vector3::repeat(COUNT_RAD), period_s).unwrap();
        for k in 0..100 {
            w.update(&Vector3::repeat(quantised(0.5 * period_s * k as f64)), 1);
        }
        let held = Vector3::repeat(quantised(0.5 * period_s * 99.0));
        let mut v = Vector3::zeros();
        for _ in 0..40 {
            v = w.update(&held, 1);
        }
        assert_eq!(v.x, 0.0);
    }

    #[test]
    fn a_missed_sample_is_taken_over_its_real_interval() {
        let (period_s, rate) = (0.001, 0.5);
        let mut w = AdaptiveWindow::new(16, Vector3::repeat(COUNT_RAD), period_s).unwrap();
        let mut v = Vector3::zeros();
        for k in (0..200u32).step_by(2) {
            v = w.update(&Vector3::repeat(rate * period_s * k as f64), 2);
        }
        assert!((v.x - rate).abs() < 1e-9, "{}", v.x);
    }

    #[test]
    fn windows_outside_the_ring_are_refused_with_the_value() {
        let e = AdaptiveWindow::new(64, Vector3::repeat(COUNT_RAD), 0.001).unwrap_err();
        assert!(e.to_string().contains("64"), "{e}");
        assert!(AdaptiveWindow::new(1, Vector3::repeat(COUNT_RAD), 0.001).is_err());
        assert!(AdaptiveWindow::new(8, Vector3::new(COUNT_RAD, 0.0, 1.0), 0.001).is_err());
    }
}
