//! The control period, kept once: in seconds for the physics, in nanoseconds for the
//! clocks, the one computed from the other in a single place.

use crate::validate::{InvalidValue, positive};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    s: f64,
    ns: i64,
}

impl Period {
    /// A period of `period_s` seconds: positive, finite and at least a nanosecond.
    pub fn from_s(period_s: f64) -> Result<Self, InvalidValue> {
        positive("period_s", period_s)?;
        let ns = (period_s * 1e9).round();
        if !(1.0..=i64::MAX as f64).contains(&ns) {
            return Err(InvalidValue::OutOfRange {
                name: "period_s",
                value: period_s,
                reason: "must be between a nanosecond and 292 years",
            });
        }
        Ok(Self {
            s: period_s,
            ns: ns as i64,
        })
    }

    pub fn s(self) -> f64 {
        self.s
    }

    pub fn ns(self) -> i64 {
        self.ns
    }

    /// How many periods `duration_s` lasts, rounded.
    pub fn periods_in(self, duration_s: f64) -> u64 {
        (duration_s / self.s).round().max(0.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_millisecond_is_a_million_nanoseconds_and_a_second_is_a_thousand_periods() {
        let p = Period::from_s(0.001).unwrap();
        assert_eq!((p.s(), p.ns()), (0.001, 1_000_000));
        assert_eq!(p.periods_in(1.0), 1000);
        assert_eq!(p.periods_in(0.0005), 1);
        assert_eq!(p.periods_in(-1.0), 0);
    }

    #[test]
    fn periods_that_are_not_a_duration_are_refused_by_name() {
        for bad in [0.0, -0.001, f64::NAN, f64::INFINITY, 1e-12, 1e12] {
            let e = Period::from_s(bad).unwrap_err();
            assert!(e.to_string().starts_with("period_s = "), "{bad}: {e}");
        }
    }
}
