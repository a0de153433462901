//! Where a cycle's results leave the RT thread: wait-free queues to the service thread
//! (replies, telemetry, snapshots, timing records, the black box). A full queue loses
//! the item, never waits; the replies' queue cannot be full (as long as the commands').

use crate::command::Reply;
use crate::sample_source::Wake;
use crate::snapshot::Outbound;
use crate::wire;
use steady_control::cycle::{ControlCycle, CycleOutput, Mode, Refusal};
use steady_ipc::Telemetry;
use steady_ipc::timing::CycleRecord;

pub struct Outlets {
    pub out: rtrb::Producer<Outbound>,
    pub replies: rtrb::Producer<Reply>,
    pub timings: rtrb::Producer<CycleRecord>,
    pub blackbox: rtrb::Producer<Telemetry>,
    pub telemetry_every: u32,
    dropped_timings: u64,
    last_state: (Mode, u32),
}

/// One cycle as the loop saw it, besides the cycle's own output.
pub struct Seen<'a> {
    pub wake: &'a Wake,
    /// Sample receipt to the command sent, ns (0 on a cycle without a sample).
    pub compute_ns: i64,
    /// The cycle's step alone, ns.
    pub step_ns: i64,
    /// `status_flags` the daemon adds (SCHED_FIFO).
    pub flags: u32,
    pub overruns: u64,
    pub rejected: u64,
    /// (system allocator calls, pool blocks) since warm-up.
    pub allocations: (u64, u64),
}

impl Outlets {
    pub fn new(
        out: rtrb::Producer<Outbound>,
        replies: rtrb::Producer<Reply>,
        timings: rtrb::Producer<CycleRecord>,
        blackbox: rtrb::Producer<Telemetry>,
        telemetry_every: u32,
    ) -> Self {
        Self {
            out,
            replies,
            timings,
            blackbox,
            telemetry_every: telemetry_every.max(1),
            dropped_timings: 0,
            last_state: (Mode::Waiting, 0),
        }
    }

    pub fn reply(&mut self, id: u64, result: Result<(), Refusal>, cycle: u64) {
        let _ = self.replies.push(Reply { id, result, cycle });
    }

    pub fn cycle(&mut self, cycle: &ControlCycle, o: &CycleOutput, seen: &Seen, replied: bool) {
        let r = &o.record;
        let record = wire::telemetry(r, seen.flags, seen.wake, seen.compute_ns);
        // Every cycle to the black box, stale ones too (marked, with the last known values).
        let _ = self.blackbox.push(record);
        if !r.stale && r.cycle.is_multiple_of(self.telemetry_every as u64) {
            let _ = self.out.push(Outbound::Telemetry(record));
        }
        // Every 20 cycles, at once when the mode or the fault bits change (a status asked
        // for just after a fault shows it), and after a command (its reply shows its effect).
        let state = (o.mode, r.fault_bits);
        if replied || state != self.last_state || r.cycle.is_multiple_of(20) {
            let flags = r.flags | seen.flags;
            let _ = self.out.push(Outbound::Snapshot(wire::snapshot(
                cycle,
                flags,
                seen.overruns,
                seen.rejected,
            )));
        }
        self.last_state = state;
        let mut timing = CycleRecord {
            wake_latency_ns: seen.wake.latency_ns,
            compute_ns: seen.compute_ns,
            step_ns: seen.step_ns,
            sensor_to_actuator_ns: r.sensor_to_actuator_ns,
            period_ns: seen.wake.period_ns,
            missed_cycles: seen.wake.missed,
            stale: r.stale,
            dropped_total: self.dropped_timings,
            system_allocations_total: seen.allocations.0,
            pool_allocations_total: seen.allocations.1,
        };
        if r.stale {
            timing.compute_ns = 0;
            timing.step_ns = 0;
        }
        if self.timings.push(timing).is_err() {
            self.dropped_timings += 1;
        }
    }

    /// The last word: a snapshot with the final cycle count.
    pub fn finish(&mut self, cycles: u64) {
        let _ = self.out.push(Outbound::Snapshot(crate::snapshot::Snapshot {
            cycle: cycles,
            ..Default::default()
        }));
    }
}
