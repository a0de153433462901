//! Whose a latched fault is: the host's or steady's. On an ordinary Linux host without
//! PREEMPT_RT, a busy machine can hold a loop off its core for longer than the stale
//! timeout; the daemon then faults as designed. A tool that judges a run (a test, the
//! soak) needs to tell that from a defect, by what the loops themselves measured.

use crate::client::Clients;
use crate::messages::{DaemonStatus, LoopStats, fault_bits};

/// A wake-up this late (half the general profile's 40 ms stale timeout) is a loop the
/// host stopped, not one a step of steady's slowed: that step takes microseconds.
pub const HOST_STALL_NS: i64 = 20_000_000;

#[derive(Debug, Clone, PartialEq)]
pub enum FaultVerdict {
    /// No fault latched.
    None,
    /// A timing fault (stale samples, a stalled daemon) while a loop woke at least
    /// `HOST_STALL_NS` late: the host lost wakeups. The sentence says which and by how much.
    Host(String),
    /// Any other fault, or a timing fault that no loop's wake-up explains.
    Steady(String),
}

/// Judges `status` by the two loops' timing since their last reset (`None` for a loop
/// that did not answer).
pub fn judge(
    status: &DaemonStatus,
    daemon: Option<&LoopStats>,
    plant: Option<&LoopStats>,
) -> FaultVerdict {
    if status.fault_bits == 0 {
        return FaultVerdict::None;
    }
    let reason = status.fault_reason.text().to_string();
    if status.fault_bits & (fault_bits::STALE_SAMPLES | fault_bits::DAEMON_STALLED) == 0 {
        return FaultVerdict::Steady(reason);
    }
    let latest = [("steadyd", daemon), ("steady-plant", plant)]
        .into_iter()
        .filter_map(|(who, stats)| Some((who, stats?.wake_latency.max)))
        .max_by_key(|(_, ns)| *ns);
    match latest {
        Some((who, ns)) if ns >= HOST_STALL_NS => FaultVerdict::Host(format!(
            "the host held {who}'s loop off its core ({:.1} ms late to wake): the daemon faulted as designed ({reason})",
            ns as f64 / 1e6
        )),
        Some((who, ns)) => FaultVerdict::Steady(format!(
            "{reason} (latest wake-up {:.2} ms, {who}'s: not the host)",
            ns as f64 / 1e6
        )),
        None => FaultVerdict::Steady(format!("{reason} (neither loop answered its stats)")),
    }
}

impl Clients {
    /// `judge` with both loops' timing asked for now (not reset).
    pub fn fault_verdict(&self, status: &DaemonStatus) -> FaultVerdict {
        if status.fault_bits == 0 {
            return FaultVerdict::None;
        }
        let daemon = self.stats(false, None).ok();
        let plant = self.plant_stats(false, None).ok();
        judge(status, daemon.as_ref(), plant.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Percentiles;

    fn status(bits: u32) -> DaemonStatus {
        let mut s = DaemonStatus {
            fault_bits: bits,
            ..DaemonStatus::default()
        };
        s.fault_reason = crate::Reason::new("no encoder sample for 52.0 ms");
        s
    }

    fn woke_late_ns(max: i64) -> LoopStats {
        LoopStats {
            wake_latency: Percentiles {
                max,
                ..Percentiles::default()
            },
            ..LoopStats::default()
        }
    }

    #[test]
    fn a_timing_fault_is_the_hosts_only_when_a_loop_woke_that_late() {
        let stale = status(fault_bits::STALE_SAMPLES);
        assert_eq!(judge(&status(0), None, None), FaultVerdict::None);
        let late = woke_late_ns(HOST_STALL_NS + 1_000_000);
        let on_time = woke_late_ns(80_000);
        match judge(&stale, Some(&on_time), Some(&late)) {
            FaultVerdict::Host(note) => assert!(
                note.contains("steady-plant's loop") && note.contains("21.0 ms late"),
                "{note}"
            ),
            other => panic!("{other:?}"),
        }
        match judge(&stale, Some(&on_time), Some(&on_time)) {
            FaultVerdict::Steady(why) => assert!(why.contains("not the host"), "{why}"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(judge(&stale, None, None), FaultVerdict::Steady(_)));
    }

    #[test]
    fn any_other_fault_is_steadys_however_late_the_loops_woke() {
        let late = woke_late_ns(HOST_STALL_NS * 10);
        let workspace = status(fault_bits::WORKSPACE);
        assert!(matches!(
            judge(&workspace, Some(&late), Some(&late)),
            FaultVerdict::Steady(_)
        ));
        let stalled = status(fault_bits::DAEMON_STALLED | fault_bits::STALE_SAMPLES);
        assert!(matches!(
            judge(&stalled, Some(&late), None),
            FaultVerdict::Host(_)
        ));
    }
}
