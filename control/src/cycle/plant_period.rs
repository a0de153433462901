//! The plant's sample period against the controller's. The velocity filter takes one plant
//! seq to be one controller period; a plant on another period would scale every velocity,
//! and with it the damping, so the mismatch is a fault rather than a wrong number.

/// Samples averaged before the verdict: enough that a plant stamping its real wake times
/// with 100 µs of jitter is still judged within 1 µs.
pub const SAMPLES: u64 = 100;
/// Relative difference of the mean sample interval from the period that is a mismatch.
pub const TOLERANCE: f64 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    /// Fewer than `SAMPLES` samples from this plant so far.
    Measuring,
    Matches,
    /// The plant's mean interval between samples, ns.
    Mismatch {
        plant_period_ns: f64,
    },
}

#[derive(Debug, Clone, Copy)]
pub struct PlantPeriodCheck {
    period_ns: f64,
    first: Option<(u64, u64)>,
    verdict: Verdict,
}

impl PlantPeriodCheck {
    pub fn new(period_ns: i64) -> Self {
        Self {
            period_ns: period_ns as f64,
            first: None,
            verdict: Verdict::Measuring,
        }
    }

    /// A new plant process (its seq began again): judged afresh.
    pub fn restart(&mut self) {
        self.first = None;
        self.verdict = Verdict::Measuring;
    }

    /// The verdict so far (a mismatch stays until a new plant).
    pub fn verdict(&self) -> Verdict {
        self.verdict
    }

    /// One sample's seq and stamp; the verdict once `SAMPLES` samples have been seen.
    pub fn observe(&mut self, seq: u64, plant_time_ns: u64) -> Verdict {
        if self.verdict != Verdict::Measuring {
            return self.verdict;
        }
        let Some((seq0, t0)) = self.first else {
            self.first = Some((seq, plant_time_ns));
            return Verdict::Measuring;
        };
        let samples = seq.saturating_sub(seq0);
        if samples < SAMPLES {
            return Verdict::Measuring;
        }
        let plant_period_ns = plant_time_ns.saturating_sub(t0) as f64 / samples as f64;
        self.verdict = if (plant_period_ns - self.period_ns).abs() <= TOLERANCE * self.period_ns {
            Verdict::Matches
        } else {
            Verdict::Mismatch { plant_period_ns }
        };
        self.verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(check: &mut PlantPeriodCheck, plant_period_ns: u64, jitter_ns: &[i64]) -> Verdict {
        let mut verdict = Verdict::Measuring;
        for seq in 1..=SAMPLES + 1 {
            let jitter = jitter_ns[seq as usize % jitter_ns.len()];
            let t = (seq * plant_period_ns) as i64 + jitter;
            verdict = check.observe(seq, t as u64);
        }
        verdict
    }

    #[test]
    fn a_plant_on_the_controllers_period_matches() {
        let mut c = PlantPeriodCheck::new(1_000_000);
        assert_eq!(c.observe(1, 1_000_000), Verdict::Measuring);
        let mut c = PlantPeriodCheck::new(1_000_000);
        assert_eq!(run(&mut c, 1_000_000, &[0]), Verdict::Matches);
        // Real wake times: 100 µs of jitter either way.
        let mut c = PlantPeriodCheck::new(1_000_000);
        assert_eq!(
            run(&mut c, 1_000_000, &[100_000, -100_000, 0, 37_000]),
            Verdict::Matches
        );
    }

    #[test]
    fn a_plant_on_another_period_is_a_mismatch_until_a_new_plant_comes() {
        let mut c = PlantPeriodCheck::new(500_000);
        let Verdict::Mismatch { plant_period_ns } = run(&mut c, 1_000_000, &[0]) else {
            panic!("a 1 ms plant under a 0.5 ms controller must not match");
        };
        assert!((plant_period_ns - 1e6).abs() < 1.0, "{plant_period_ns}");
        // It stays a mismatch: a reset must not make the same plant acceptable.
        assert!(matches!(
            c.observe(500, 500_000_000),
            Verdict::Mismatch { .. }
        ));
        c.restart();
        assert_eq!(run(&mut c, 500_000, &[0]), Verdict::Matches);
        // 11 % off is outside the tolerance, 9 % inside.
        let mut c = PlantPeriodCheck::new(1_000_000);
        assert!(matches!(
            run(&mut c, 1_110_000, &[0]),
            Verdict::Mismatch { .. }
        ));
        let mut c = PlantPeriodCheck::new(1_000_000);
        assert_eq!(run(&mut c, 1_090_000, &[0]), Verdict::Matches);
    }

    #[test]
    fn missed_samples_count_by_seq_not_by_arrival() {
        let mut c = PlantPeriodCheck::new(1_000_000);
        c.observe(1, 1_000_000);
        // Every other sample missed: the stamps still advance one period per seq.
        let mut verdict = Verdict::Measuring;
        for seq in (3..=SAMPLES + 3).step_by(2) {
            verdict = c.observe(seq, seq * 1_000_000);
        }
        assert_eq!(verdict, Verdict::Matches);
    }
}
