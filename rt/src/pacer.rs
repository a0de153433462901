//! The absolute-deadline pacer every loop uses (steadyd, steady-plant, the bench's bare
//! loop): deadlines on a fixed grid of the period, so jitter never accumulates; an overrun
//! skips the deadlines already past and keeps the grid's phase (no burst of catch-up
//! cycles); and a phase lock that moves the grid to another clock's events (a sample's
//! publish time plus an offset), as fieldbus masters with distributed clocks do.

use crate::clock::{now_ns, sleep_until_ns};

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PacerError {
    #[error("period_ns = {0} must be positive")]
    Period(i64),
}

/// What one wake-up saw, ns on CLOCK_MONOTONIC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tick {
    /// The deadline this wake-up was for.
    pub deadline_ns: i64,
    pub wake_ns: i64,
    /// wake - deadline: what the OS added.
    pub latency_ns: i64,
    /// Since the previous wake-up (0 on the first).
    pub period_ns: i64,
    /// Deadlines that passed while this cycle slept or ran, skipped rather than run late.
    pub skipped: u64,
}

impl Tick {
    /// This wake-up came after the next deadline had passed.
    pub fn overrun(&self) -> bool {
        self.skipped > 0
    }
}

#[derive(Debug, Clone)]
pub struct Pacer {
    period_ns: i64,
    deadline_ns: i64,
    last_wake_ns: Option<i64>,
}

impl Pacer {
    /// The first deadline at `first_deadline_ns`.
    pub fn new(period_ns: i64, first_deadline_ns: i64) -> Result<Self, PacerError> {
        if period_ns <= 0 {
            return Err(PacerError::Period(period_ns));
        }
        Ok(Self {
            period_ns,
            deadline_ns: first_deadline_ns,
            last_wake_ns: None,
        })
    }

    /// The first deadline one period from now.
    pub fn starting_now(period_ns: i64) -> Result<Self, PacerError> {
        Self::new(period_ns, now_ns() + period_ns)
    }

    pub fn period_ns(&self) -> i64 {
        self.period_ns
    }

    /// The deadline the next [`Pacer::wait`] sleeps until.
    pub fn deadline_ns(&self) -> i64 {
        self.deadline_ns
    }

    /// Sleeps until the deadline, then moves to the next one.
    pub fn wait(&mut self) -> Tick {
        sleep_until_ns(self.deadline_ns);
        self.woke(now_ns())
    }

    /// Accounts a wake-up at `wake_ns` for the current deadline and moves to the next one;
    /// deadlines already past are skipped on the grid. Pure: no clock, no sleep.
    pub fn woke(&mut self, wake_ns: i64) -> Tick {
        let deadline_ns = self.deadline_ns;
        let mut next = deadline_ns + self.period_ns;
        let mut skipped = 0;
        if wake_ns > next {
            let behind = wake_ns - next;
            let periods = behind / self.period_ns + 1;
            next += periods * self.period_ns;
            skipped = periods as u64;
        }
        self.deadline_ns = next;
        let period_ns = self.last_wake_ns.map_or(0, |last| wake_ns - last);
        self.last_wake_ns = Some(wake_ns);
        Tick {
            deadline_ns,
            wake_ns,
            latency_ns: wake_ns - deadline_ns,
            period_ns,
            skipped,
        }
    }

    /// Phase lock: the next deadline becomes `event_ns + offset_ns`, moved by whole periods
    /// to the first such time after `now_ns`, so the grid follows the event's clock.
    pub fn lock_to(&mut self, event_ns: i64, offset_ns: i64, now_ns: i64) {
        let mut next = event_ns + offset_ns;
        if next <= now_ns {
            next += ((now_ns - next) / self.period_ns + 1) * self.period_ns;
        }
        self.deadline_ns = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: i64 = 1_000_000;

    #[test]
    fn deadlines_stay_on_the_grid_whatever_the_wake_latency() {
        let mut p = Pacer::new(P, 10 * P).unwrap();
        let t = p.woke(10 * P + 40_000);
        assert_eq!((t.latency_ns, t.period_ns, t.skipped), (40_000, 0, 0));
        assert_eq!(p.deadline_ns(), 11 * P);
        let t = p.woke(11 * P + 5_000);
        assert_eq!((t.latency_ns, t.period_ns), (5_000, P - 35_000));
        assert_eq!(p.deadline_ns(), 12 * P);
    }

    #[test]
    fn an_overrun_skips_past_deadlines_and_keeps_the_phase() {
        let mut p = Pacer::new(P, 10 * P).unwrap();
        // Woke 3.5 periods late: deadlines 11, 12 and 13 are gone, the next is 14.
        let t = p.woke(13 * P + P / 2);
        assert_eq!(t.skipped, 3);
        assert!(t.overrun());
        assert_eq!(p.deadline_ns(), 14 * P);
        // Exactly on the next deadline is not an overrun.
        let t = p.woke(15 * P);
        assert_eq!(t.skipped, 0);
        assert_eq!(p.deadline_ns(), 15 * P);
    }

    #[test]
    fn the_phase_lock_follows_the_event_and_never_sets_a_past_deadline() {
        let mut p = Pacer::new(P, 10 * P).unwrap();
        p.lock_to(20 * P + 300_000, 50_000, 20 * P + 310_000);
        assert_eq!(p.deadline_ns(), 20 * P + 350_000);
        // An event whose deadline has already passed: the same phase, one period on.
        p.lock_to(20 * P, 50_000, 20 * P + 60_000);
        assert_eq!(p.deadline_ns(), 21 * P + 50_000);
    }

    #[test]
    fn a_period_that_is_not_positive_is_refused() {
        assert_eq!(Pacer::new(0, 0).unwrap_err(), PacerError::Period(0));
        assert!(Pacer::new(-5, 0).unwrap_err().to_string().contains("-5"));
    }
}
