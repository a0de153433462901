//! The black box: the last 2 s of cycles, every cycle, kept on the service thread and
//! written to the run folder whenever a fault latches (once the torque ramp is over, so
//! the file shows the cycles before the fault and the ramp to zero after it).

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use steady_ipc::{Mode, Telemetry, fault_bits, status_flags};

pub const CYCLES: usize = 2000;
/// Cycles written after the fault: the 200-cycle ramp and a margin.
const AFTER: u64 = 250;
/// Written at the latest this long after the fault is seen (a lockstep cycle without a
/// sample lasts 50 ms, so 250 of them would take too long).
const AT_MOST: Duration = Duration::from_secs(1);

/// A file the black box wrote, and the fault it is for.
#[derive(Debug, PartialEq)]
pub struct Written {
    pub path: PathBuf,
    pub fault_cycle: u64,
    pub reason: String,
}

pub struct BlackBox {
    dir: PathBuf,
    ring: VecDeque<Telemetry>,
    /// A fault's cycle whose file is still to be written.
    /// The fault's cycle, when it was seen and why it latched.
    pending: Option<(u64, Instant, String)>,
    written_for: Option<u64>,
}

impl BlackBox {
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            ring: VecDeque::with_capacity(CYCLES),
            pending: None,
            written_for: None,
        }
    }

    pub fn record(&mut self, t: Telemetry) {
        if self.ring.len() == CYCLES {
            self.ring.pop_front();
        }
        self.ring.push_back(t);
    }

    /// Called with the daemon's state as of cycle `now`; writes the file once the ramp is
    /// past, or at the latest a second after the fault was seen. Returns what was written.
    pub fn observe(
        &mut self,
        mode: u32,
        fault_cycle: u64,
        now: u64,
        reason: &str,
    ) -> Result<Option<Written>, String> {
        // (A fault in the very first cycle has fault_cycle 0: it is written too.)
        if mode == Mode::Fault as u32
            && self.written_for != Some(fault_cycle)
            && self.pending.is_none()
        {
            self.pending = Some((fault_cycle, Instant::now(), reason.to_string()));
        }
        match self.pending {
            Some((f, seen, _)) if now >= f + AFTER || seen.elapsed() > AT_MOST => {
                self.write().map(Some)
            }
            _ => Ok(None),
        }
    }

    /// At shutdown: a fault still waiting for its ramp is written with what there is.
    pub fn flush(&mut self) -> Result<Option<Written>, String> {
        match self.pending {
            Some(_) => self.write().map(Some),
            None => Ok(None),
        }
    }

    fn write(&mut self) -> Result<Written, String> {
        let Some((fault_cycle, _, reason)) = self.pending.take() else {
            return Err("no fault pending".into());
        };
        self.written_for = Some(fault_cycle);
        std::fs::create_dir_all(&self.dir)
            .map_err(|e| format!("cannot create {}: {e}", self.dir.display()))?;
        let path = self.dir.join(format!("blackbox-cycle{fault_cycle}.csv"));
        let mut out = String::with_capacity(self.ring.len() * 200);
        out += "cycle,time_ns,mode,stale,q1_rad,q2_rad,q3_rad,x_m,y_m,z_m,x_d_m,y_d_m,z_d_m,\
                tau1_nm,tau2_nm,tau3_nm,u_x_n,u_y_n,u_z_n,fault_bits,faults,wake_latency_ns,\
                compute_ns,sensor_to_actuator_ns\n";
        for t in &self.ring {
            let v = |a: &[f64; 3]| format!("{:e},{:e},{:e}", a[0], a[1], a[2]);
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                t.cycle,
                t.time_ns,
                t.mode,
                u8::from(t.flags & status_flags::STALE_CYCLE != 0),
                v(&t.q_rad),
                v(&t.x_m),
                v(&t.x_d_m),
                v(&t.tau_nm),
                v(&t.learned_force_n),
                t.fault_bits,
                fault_bits::describe(t.fault_bits).join("; "),
                t.wake_latency_ns,
                format_args!("{},{}", t.compute_ns, t.sensor_to_actuator_ns),
            );
        }
        std::fs::write(&path, out).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(Written {
            path,
            fault_cycle,
            reason,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(cycle: u64, mode: Mode) -> Telemetry {
        Telemetry {
            cycle,
            mode: mode as u32,
            ..Telemetry::default()
        }
    }

    #[test]
    fn keeps_two_seconds_and_writes_once_per_fault_after_the_ramp() {
        let dir = std::env::temp_dir().join(format!("steady-bb-{}", std::process::id()));
        let mut bb = BlackBox::new(&dir);
        for c in 1..=5000 {
            bb.record(t(c, Mode::Holding));
        }
        assert_eq!(bb.ring.len(), CYCLES);
        assert_eq!(bb.ring.front().unwrap().cycle, 3001);
        // Fault at 5000: nothing until 250 cycles later.
        assert_eq!(
            bb.observe(
                Mode::Fault as u32,
                5000,
                bb.ring.back().unwrap().cycle,
                "test"
            ),
            Ok(None)
        );
        for c in 5001..5250 {
            bb.record(t(c, Mode::Fault));
            assert_eq!(
                bb.observe(
                    Mode::Fault as u32,
                    5000,
                    bb.ring.back().unwrap().cycle,
                    "test"
                ),
                Ok(None),
                "cycle {c}"
            );
        }
        bb.record(t(5250, Mode::Fault));
        let written = bb
            .observe(
                Mode::Fault as u32,
                5000,
                bb.ring.back().unwrap().cycle,
                "test",
            )
            .unwrap()
            .expect("written");
        assert_eq!(
            (written.fault_cycle, written.reason.as_str()),
            (5000, "test")
        );
        let path = written.path;
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 1 + CYCLES);
        assert!(text.lines().nth(1).unwrap().starts_with("3251,"));
        assert!(text.lines().last().unwrap().starts_with("5250,"));
        // The same fault is not written again; a later one is.
        bb.record(t(5300, Mode::Fault));
        assert_eq!(
            bb.observe(
                Mode::Fault as u32,
                5000,
                bb.ring.back().unwrap().cycle,
                "test"
            ),
            Ok(None)
        );
        bb.record(t(5301, Mode::Fault));
        assert_eq!(bb.observe(Mode::Fault as u32, 5301, 5301, "test"), Ok(None));
        assert!(
            bb.flush().unwrap().is_some(),
            "a pending fault is flushed at shutdown"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
