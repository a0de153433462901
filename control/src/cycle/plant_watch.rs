//! What the loop keeps of the plant's samples to judge the next one: its sequence, the
//! last command it reported applied, its clock and period, and who it said it was. Facts
//! only: the cycle decides what they mean (a fault, a restart).

use super::io::PlantSample;
use super::plant_period::{PlantPeriodCheck, Verdict};

#[derive(Debug, Clone, Copy)]
pub(super) struct PlantWatch {
    period: PlantPeriodCheck,
    last_seq: u64,
    last_applied_seq: u64,
    /// The last sample's calibration id and clock, whichever calibration it was in.
    last_plant: Option<(u64, bool)>,
}

/// What one sample says against the ones before it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Seen {
    /// Its sequence went back: a new plant process.
    pub restarted: bool,
    /// Periods since the previous sample: 1, or n when n - 1 were missed.
    pub sample_periods: u32,
    /// The plant's report for the last command it applied, once per command (0: none).
    pub sensor_to_actuator_ns: i64,
    /// The plant's samples come on another period, ns.
    pub period_mismatch_ns: Option<f64>,
}

impl PlantWatch {
    pub fn new(period_ns: i64) -> Self {
        Self {
            period: PlantPeriodCheck::new(period_ns),
            last_seq: 0,
            last_applied_seq: 0,
            last_plant: None,
        }
    }

    /// Any sample, before its calibration is judged.
    pub fn heard(&mut self, sample: &PlantSample) {
        self.last_plant = Some((sample.calibration_id, sample.flags.lockstep));
    }

    /// A sample the loop reads.
    pub fn see(&mut self, sample: &PlantSample) -> Seen {
        let previous_seq = self.last_seq;
        self.last_seq = sample.seq;
        let sensor_to_actuator_ns = if sample.applied_command_seq != self.last_applied_seq {
            self.last_applied_seq = sample.applied_command_seq;
            sample.command_latency_ns.max(0)
        } else {
            0
        };
        let restarted = previous_seq > 0 && sample.seq < previous_seq;
        if restarted {
            self.period.restart();
        }
        let sample_periods = if previous_seq > 0 && sample.seq > previous_seq {
            u32::try_from(sample.seq - previous_seq).unwrap_or(u32::MAX)
        } else {
            1
        };
        let period_mismatch_ns = match self.period.observe(sample.seq, sample.plant_time_ns) {
            Verdict::Mismatch { plant_period_ns } => Some(plant_period_ns),
            _ => None,
        };
        Seen {
            restarted,
            sample_periods,
            sensor_to_actuator_ns,
            period_mismatch_ns,
        }
    }

    /// The last sample's sequence number (0: none yet).
    pub fn last_seq(&self) -> u64 {
        self.last_seq
    }

    pub fn last_plant(&self) -> Option<(u64, bool)> {
        self.last_plant
    }

    /// The period check's standing verdict, for a reset.
    pub fn period_verdict(&self) -> Verdict {
        self.period.verdict()
    }
}
