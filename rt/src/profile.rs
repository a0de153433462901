//! Timing profiles: how long a loop tolerates silence from the other side before it acts
//! (steadyd latches the stale fault, steady-plant zeroes its outputs). Until then a missed
//! message holds the last one. The general profile is chosen from measurements on an
//! ordinary Linux host without PREEMPT_RT (docs/performance.md): its stalls of a few
//! milliseconds (kernel threads, the hypervisor) must not fault, while a dead peer is
//! still caught well within 50 ms. A PREEMPT_RT host can hold the strict one.

use std::fmt;
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimingProfile {
    /// An ordinary Linux host: 40 ms of silence (this VM stalled a core for 31 ms).
    #[default]
    General,
    /// A PREEMPT_RT host, tuned as docs/deployment.md says: 5 ms.
    Strict,
}

impl TimingProfile {
    pub fn stale_timeout_ms(self) -> f64 {
        match self {
            Self::General => 40.0,
            Self::Strict => 5.0,
        }
    }

    /// A lockstep run (tests, comparisons with steady-lab) is not real time: each cycle
    /// waits for the answer, so both sides allow the silence of a slow step.
    pub const LOCKSTEP_TIMEOUT_MS: f64 = 500.0;

    pub fn name(self) -> &'static str {
        match self {
            Self::General => "general",
            Self::Strict => "strict",
        }
    }
}

impl fmt::Display for TimingProfile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("timing profile '{0}' is not known: general or strict")]
pub struct UnknownProfile(pub String);

impl FromStr for TimingProfile {
    type Err = UnknownProfile;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "general" => Ok(Self::General),
            "strict" => Ok(Self::Strict),
            other => Err(UnknownProfile(other.into())),
        }
    }
}

/// A stale timeout in ms, checked: at least one period, at most 1 s (past that a dead
/// peer goes unnoticed while the arm falls).
/// `setting` names it in the error (a config key or a flag).
pub fn check_stale_timeout_ms(
    setting: &'static str,
    timeout_ms: f64,
    period_ms: f64,
) -> Result<f64, StaleTimeoutError> {
    if !timeout_ms.is_finite() || timeout_ms < period_ms || timeout_ms > 1000.0 {
        return Err(StaleTimeoutError {
            setting,
            timeout_ms,
            period_ms,
        });
    }
    Ok(timeout_ms)
}

#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{setting} = {timeout_ms} is out of range: one period ({period_ms} ms) to 1000 ms")]
pub struct StaleTimeoutError {
    pub setting: &'static str,
    pub timeout_ms: f64,
    pub period_ms: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_parse_by_name_and_strict_is_tighter() {
        assert_eq!("general".parse(), Ok(TimingProfile::General));
        assert_eq!("strict".parse(), Ok(TimingProfile::Strict));
        assert!(
            "rt".parse::<TimingProfile>()
                .unwrap_err()
                .to_string()
                .contains("'rt'")
        );
        assert!(
            TimingProfile::Strict.stale_timeout_ms() < TimingProfile::General.stale_timeout_ms()
        );
        assert!(TimingProfile::General.stale_timeout_ms() <= 50.0);
    }

    #[test]
    fn a_timeout_is_refused_below_a_period_above_a_second_or_not_finite() {
        assert_eq!(
            check_stale_timeout_ms("stale_timeout_ms", 20.0, 1.0),
            Ok(20.0)
        );
        for bad in [0.5, 1001.0, f64::NAN, f64::INFINITY] {
            let e = check_stale_timeout_ms("stale_timeout_ms", bad, 1.0).unwrap_err();
            assert!(e.to_string().contains("stale_timeout_ms"), "{e}");
        }
    }
}
