//! Where each cycle of the RT loop starts: the plant's sample, so that the loop has one
//! clock (the plant's) and acts on each sample within microseconds of its publish.
//!
//! - `Event` (the default): sleep on the encoder service's wake-up until the sample comes;
//!   a sample that has not come a whole period after it was due (when the next one is due
//!   too) makes the cycle a miss.
//! - `Phase`: a timer locked to the last sample's publish time plus a fixed offset, as
//!   fieldbus masters with distributed clocks run; the sample must be there at the wake.
//! - `Lockstep`: wait (bounded) for the sample that answers the last command, paced at
//!   the period or not at all; deterministic whatever the OS does.
//!
//! docs/performance.md compares event and phase on this VM.

use steady_ipc::IpcError;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::services::Ipc;
use steady_ipc::wakeup::WakeListener;
use steady_ipc::{EncoderSample, PROTOCOL_VERSION};
use steady_rt::{Pacer, PacerError, now_ns};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sync {
    Event,
    Phase { offset_ns: i64 },
    Lockstep { pacing: bool, wait_ns: i64 },
}

/// One cycle's start.
#[derive(Debug, Clone, Copy, Default)]
pub struct Wake {
    /// A sample newer than the last one taken, if one came.
    pub sample: Option<EncoderSample>,
    pub wake_ns: i64,
    /// Event: the wake-up after the sample's publish; phase and paced lockstep: after the
    /// timer's deadline; 0 where nothing was timed (unpaced lockstep).
    pub latency_ns: i64,
    /// Since the previous cycle's wake-up (0 on the first).
    pub period_ns: i64,
    /// Cycles missed since the last one (the loop fell behind): samples or deadlines
    /// passed over, or whole periods without a wake; a wake n periods late counts n - 1.
    pub missed: u64,
}

/// The cycles missed between two wakes `gap_ns` apart: every whole period after the first
/// without a cycle (1.6 periods is jitter, 2 is one missed, a 2 s stall at 1 kHz 1999).
pub fn missed_cycles(gap_ns: i64, period_ns: i64) -> u64 {
    if period_ns <= 0 || gap_ns <= 0 {
        return 0;
    }
    // i64: a gap shorter than a period gives 0 - 1, which must not wrap to u64::MAX.
    (gap_ns / period_ns - 1).max(0) as u64
}

pub struct SampleSource {
    subscriber: Subscriber<Ipc, EncoderSample, ()>,
    wake_up: WakeListener,
    sync: Sync,
    pacer: Pacer,
    period_ns: i64,
    last_seq: u64,
    last_wake_ns: i64,
    /// When the next sample is due (event mode), once one has come.
    due_ns: Option<i64>,
    /// Samples with another protocol version, dropped.
    pub rejected: u64,
}

impl SampleSource {
    pub fn new(
        subscriber: Subscriber<Ipc, EncoderSample, ()>,
        wake_up: WakeListener,
        sync: Sync,
        period_ns: i64,
    ) -> Result<Self, PacerError> {
        Ok(Self {
            subscriber,
            wake_up,
            sync,
            pacer: Pacer::starting_now(period_ns)?,
            period_ns,
            last_seq: 0,
            last_wake_ns: 0,
            due_ns: None,
            rejected: 0,
        })
    }

    /// The seq of the last sample taken (0: none yet).
    pub fn last_seq(&self) -> u64 {
        self.last_seq
    }

    /// Blocks until this cycle may start, and says with what.
    pub fn wait_for_cycle(&mut self) -> Result<Wake, IpcError> {
        let mut wake = match self.sync {
            Sync::Event => self.next_event()?,
            Sync::Phase { offset_ns } => self.next_phase(offset_ns)?,
            Sync::Lockstep { pacing, wait_ns } => self.next_lockstep(pacing, wait_ns)?,
        };
        // Unpaced lockstep runs at the plant's pace: a slow plant is not a missed cycle.
        let paced = !matches!(self.sync, Sync::Lockstep { pacing: false, .. });
        if self.last_wake_ns > 0 {
            wake.period_ns = wake.wake_ns - self.last_wake_ns;
            if paced {
                wake.missed = wake
                    .missed
                    .max(missed_cycles(wake.period_ns, self.period_ns));
            }
        }
        self.last_wake_ns = wake.wake_ns;
        if let Some(s) = &wake.sample {
            // n seqs since the last: the loop missed n - 1 samples.
            if self.last_seq > 0 && s.seq > self.last_seq {
                wake.missed = wake.missed.max(s.seq - self.last_seq - 1);
            }
            self.last_seq = s.seq;
        }
        Ok(wake)
    }

    /// The sample's publish time, trusted only as far as it can be true: not after it was
    /// received, nor more than ten periods before (a foreign or broken publisher's stamp
    /// must not move this loop's deadlines).
    fn publish_time(&self, s: &EncoderSample, now: i64) -> i64 {
        i64::try_from(s.publish_time_ns)
            .unwrap_or(now)
            .clamp(now - 10 * self.period_ns, now)
    }

    fn next_event(&mut self) -> Result<Wake, IpcError> {
        let give_up = match self.due_ns {
            Some(due) => due + self.period_ns,
            None => now_ns() + self.period_ns,
        };
        loop {
            let woken = self.wake_up.wait_until(give_up)?;
            if let Some(s) = self.newest()? {
                let wake_ns = now_ns();
                let published = self.publish_time(&s, wake_ns);
                self.due_ns = Some(published + self.period_ns);
                return Ok(Wake {
                    sample: Some(s),
                    wake_ns,
                    latency_ns: wake_ns - published,
                    ..Wake::default()
                });
            }
            // Wake-ups with nothing new (another notifier) never extend the wait.
            if !woken || now_ns() >= give_up {
                // Missed: the next sample is due one period on.
                self.due_ns = self.due_ns.map(|d| d + self.period_ns);
                return Ok(Wake {
                    wake_ns: now_ns(),
                    ..Wake::default()
                });
            }
        }
    }

    fn next_phase(&mut self, offset_ns: i64) -> Result<Wake, IpcError> {
        let tick = self.pacer.wait();
        let sample = self.newest()?;
        if let Some(s) = &sample {
            let now = now_ns();
            let published = self.publish_time(s, now);
            self.pacer
                .lock_to(published + self.period_ns, offset_ns, now);
        }
        Ok(Wake {
            sample,
            wake_ns: tick.wake_ns,
            latency_ns: tick.latency_ns,
            period_ns: 0,
            missed: tick.skipped,
        })
    }

    fn next_lockstep(&mut self, pacing: bool, wait_ns: i64) -> Result<Wake, IpcError> {
        let tick = pacing.then(|| self.pacer.wait());
        let give_up = now_ns() + wait_ns;
        loop {
            if let Some(s) = self.newest()? {
                return Ok(Wake {
                    sample: Some(s),
                    wake_ns: tick.map_or_else(now_ns, |t| t.wake_ns),
                    latency_ns: tick.map_or(0, |t| t.latency_ns),
                    period_ns: 0,
                    missed: tick.map_or(0, |t| t.skipped),
                });
            }
            if now_ns() >= give_up {
                return Ok(Wake {
                    wake_ns: tick.map_or_else(now_ns, |t| t.wake_ns),
                    latency_ns: tick.map_or(0, |t| t.latency_ns),
                    missed: tick.map_or(0, |t| t.skipped),
                    ..Wake::default()
                });
            }
            self.wake_up.wait_until(give_up)?;
        }
    }

    /// The newest valid sample, if its seq differs from the last taken (a seq that went
    /// back is a new plant process: it counts from 1).
    fn newest(&mut self) -> Result<Option<EncoderSample>, IpcError> {
        let mut newest: Option<EncoderSample> = None;
        while let Some(s) = self
            .subscriber
            .receive()
            .map_err(IpcError::receiving("an encoder sample"))?
        {
            let s = *s.payload();
            if s.protocol_version != PROTOCOL_VERSION {
                self.rejected += 1;
                continue;
            }
            newest = Some(s);
        }
        Ok(newest.filter(|s| s.seq != self.last_seq))
    }
}

#[cfg(test)]
mod tests {
    use super::missed_cycles;

    const P: i64 = 1_000_000;

    #[test]
    fn a_wake_n_periods_late_counts_n_minus_one_missed_cycles() {
        assert_eq!(missed_cycles(P, P), 0);
        // A wake early (a lockstep plant answering fast): nothing missed, no wrap.
        assert_eq!(missed_cycles(P / 3, P), 0);
        // Jitter: a late wake followed by an early one misses nothing.
        assert_eq!(missed_cycles(P * 16 / 10, P), 0);
        assert_eq!(missed_cycles(2 * P, P), 1);
        assert_eq!(missed_cycles(5 * P + P / 2, P), 4);
        // A 2 s SIGSTOP at 1 kHz: 1999 cycles never ran, not one overrun.
        assert_eq!(missed_cycles(2_000 * P, P), 1_999);
        assert_eq!(missed_cycles(0, P), 0);
        assert_eq!(missed_cycles(-P, P), 0);
    }
}
