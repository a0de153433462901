//! The black box: the last 2 s of cycles, every cycle, kept on the service thread. A fault
//! is seen in the cycles themselves (the first record in mode fault), not in a snapshot:
//! the file always holds the fault's cycle, however far the service thread lags the RT
//! thread. Once the ramp is over (or a second later, or at shutdown) the ring is copied
//! and handed to the writer, a low-priority thread of its own, so that formatting and
//! writing the file never hold up the service thread's replies.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use steady_ipc::files::{FilesError, OutputDir};
use steady_ipc::{Mode, Telemetry, fault_bits, status_flags};

pub const CYCLES: usize = 2000;
/// Cycles written after the fault: the 200-cycle ramp and a margin.
pub const AFTER: u64 = 250;
/// Written at the latest this long after the fault cycle was recorded (a lockstep cycle
/// without a sample lasts 50 ms, so 250 of them would take too long).
const AT_MOST: Duration = Duration::from_secs(1);

/// A file the black box wrote, and the fault it is for.
#[derive(Debug, PartialEq)]
pub struct Written {
    pub path: PathBuf,
    pub fault_cycle: u64,
    pub reason: String,
}

/// The ring as it was once a fault's cycles were in: what the writer writes.
#[derive(Debug)]
pub struct Dump {
    pub fault_cycle: u64,
    pub reason: String,
    pub cycles: Vec<Telemetry>,
}

pub struct BlackBox {
    ring: VecDeque<Telemetry>,
    /// The fault's cycle whose file is still to be written, and when it was recorded.
    pending: Option<(u64, Instant)>,
    last_mode: Option<u32>,
}

impl Default for BlackBox {
    fn default() -> Self {
        Self::new()
    }
}

impl BlackBox {
    pub fn new() -> Self {
        Self {
            ring: VecDeque::with_capacity(CYCLES),
            pending: None,
            last_mode: None,
        }
    }

    /// One cycle, in order. A record entering fault starts a pending file; the record
    /// `AFTER` cycles later closes it: the copy returned holds both. `reason` is asked for
    /// then (the service thread's latest snapshot).
    pub fn record(&mut self, t: Telemetry, reason: impl FnOnce() -> String) -> Option<Dump> {
        if self.ring.len() == CYCLES {
            self.ring.pop_front();
        }
        self.ring.push_back(t);
        let fault = Mode::Fault as u32;
        if t.mode == fault && self.last_mode != Some(fault) && self.pending.is_none() {
            self.pending = Some((t.cycle, Instant::now()));
        }
        self.last_mode = Some(t.mode);
        match self.pending {
            Some((f, _)) if t.cycle >= f + AFTER => self.dump(reason),
            _ => None,
        }
    }

    /// Called every pass of the service thread: a fault recorded more than a second ago
    /// is written with what there is (its cycle is in the ring).
    pub fn tick(&mut self, reason: impl FnOnce() -> String) -> Option<Dump> {
        match self.pending {
            Some((_, seen)) if seen.elapsed() > AT_MOST => self.dump(reason),
            _ => None,
        }
    }

    /// At shutdown: a fault still waiting for its ramp is written with what there is.
    pub fn flush(&mut self, reason: impl FnOnce() -> String) -> Option<Dump> {
        self.dump(reason)
    }

    fn dump(&mut self, reason: impl FnOnce() -> String) -> Option<Dump> {
        let (fault_cycle, _) = self.pending.take()?;
        Some(Dump {
            fault_cycle,
            reason: reason(),
            cycles: self.ring.iter().copied().collect(),
        })
    }
}

/// The writer thread: lowest priority (nice 19), one file per dump, one line for each.
pub struct Writer {
    to_writer: Option<mpsc::Sender<Dump>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Writer {
    /// `keep_off` is the RT thread's core.
    pub fn start(dir: OutputDir, keep_off: Option<usize>) -> std::io::Result<Self> {
        let (to_writer, dumps) = mpsc::channel::<Dump>();
        let thread = std::thread::Builder::new()
            .name("steadyd-blackbox".into())
            .spawn(move || {
                if let Some(core) = keep_off {
                    let _ = steady_rt::keep_off_core(core);
                }
                steady_rt::set_thread_nice(19);
                for dump in dumps {
                    report(write(&dir, &dump));
                }
            })?;
        Ok(Self {
            to_writer: Some(to_writer),
            thread: Some(thread),
        })
    }

    pub fn send(&self, dump: Option<Dump>) {
        if let (Some(d), Some(tx)) = (dump, &self.to_writer) {
            let _ = tx.send(d);
        }
    }

    /// Writes what was sent, then ends the thread.
    pub fn finish(mut self) {
        self.to_writer = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One line per black-box file, or why it failed.
fn report(written: Result<Written, FilesError>) {
    match written {
        Ok(w) => eprintln!(
            "steadyd: fault at cycle {} ({}): black box written to {}",
            w.fault_cycle,
            w.reason,
            w.path.display()
        ),
        Err(e) => eprintln!("steadyd: black box not written: {e}"),
    }
}

/// The dump as a new file, whole or not at all, never over an earlier run's dump of the
/// same cycle number: `-2`, `-3`...
pub fn write(dir: &OutputDir, dump: &Dump) -> Result<Written, FilesError> {
    let mut out = String::with_capacity(dump.cycles.len() * 200);
    out += "cycle,time_ns,mode,stale,q1_rad,q2_rad,q3_rad,x_m,y_m,z_m,x_d_m,y_d_m,z_d_m,\
            tau1_nm,tau2_nm,tau3_nm,u_x_n,u_y_n,u_z_n,fault_bits,faults,wake_latency_ns,\
            compute_ns,sensor_to_actuator_ns\n";
    for t in &dump.cycles {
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
    let path = write_new(dir, dump.fault_cycle, out.as_bytes())?;
    Ok(Written {
        path,
        fault_cycle: dump.fault_cycle,
        reason: dump.reason.clone(),
    })
}

/// The first free name of 100 (`-2`, `-3`, ...); past them, the last one's refusal.
fn write_new(dir: &OutputDir, fault_cycle: u64, bytes: &[u8]) -> Result<PathBuf, FilesError> {
    let mut n = 1;
    loop {
        let name = match n {
            1 => format!("blackbox-cycle{fault_cycle}.csv"),
            n => format!("blackbox-cycle{fault_cycle}-{n}.csv"),
        };
        match dir.write_new(&name, bytes) {
            Ok(path) => return Ok(path),
            Err(FilesError::Exists { .. }) if n < 100 => n += 1,
            Err(e) => return Err(e),
        }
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

    fn reason() -> String {
        "test".into()
    }

    #[test]
    fn keeps_two_seconds_and_dumps_once_per_fault_after_the_ramp() {
        let mut bb = BlackBox::new();
        for c in 1..5000 {
            assert!(bb.record(t(c, Mode::Holding), reason).is_none());
        }
        // The fault at 5000: nothing until 250 cycles later.
        for c in 5000..5250 {
            assert!(bb.record(t(c, Mode::Fault), reason).is_none(), "cycle {c}");
        }
        let dump = bb.record(t(5250, Mode::Fault), reason).expect("dumped");
        assert_eq!((dump.fault_cycle, dump.reason.as_str()), (5000, "test"));
        assert_eq!(dump.cycles.len(), CYCLES);
        assert_eq!(dump.cycles[0].cycle, 3251);
        assert_eq!(dump.cycles.last().unwrap().cycle, 5250);
        // The same fault is not dumped again; a later one (after a reset) is.
        for c in 5251..6000 {
            assert!(bb.record(t(c, Mode::Fault), reason).is_none());
        }
        bb.record(t(6000, Mode::Starting), reason);
        bb.record(t(6001, Mode::Fault), reason);
        assert!(bb.tick(reason).is_none(), "not a second yet");
        let dump = bb
            .flush(reason)
            .expect("a pending fault is flushed at shutdown");
        assert_eq!(dump.fault_cycle, 6001);
        assert!(bb.flush(reason).is_none());
    }

    /// The hazard: the cycles came 4 000 behind the snapshots, and the file written a
    /// second after the fault was seen held cycles 8 619-10 617 for a fault at 12 800.
    /// The fault is now found in the cycles, so however late they come the dump holds it.
    #[test]
    fn a_lagging_ring_still_dumps_the_fault_cycle_and_the_ramp_after_it() {
        let mut bb = BlackBox::new();
        let mut dumps = Vec::new();
        // All at once, as after a stall of the service thread.
        for c in 1..=20_000 {
            let mode = if c >= 12_800 {
                Mode::Fault
            } else {
                Mode::Holding
            };
            dumps.extend(bb.record(t(c, mode), reason));
        }
        assert_eq!(dumps.len(), 1);
        let d = &dumps[0];
        assert_eq!(d.fault_cycle, 12_800);
        assert_eq!(
            d.cycles.first().unwrap().cycle,
            12_800 + AFTER - CYCLES as u64 + 1
        );
        assert_eq!(d.cycles.last().unwrap().cycle, 12_800 + AFTER);
        assert!(d.cycles.iter().any(|r| r.cycle == 12_800));
    }

    #[test]
    fn the_writer_thread_writes_every_dump_it_was_sent() {
        let dir = std::env::temp_dir().join(format!("steady-bb-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let writer =
            Writer::start(OutputDir::prepare("blackbox_dir", &dir).unwrap(), None).unwrap();
        let mut bb = BlackBox::new();
        for c in 1..=300 {
            let mode = if c >= 40 { Mode::Fault } else { Mode::Holding };
            writer.send(bb.record(t(c, mode), reason));
        }
        writer.finish();
        let text = std::fs::read_to_string(dir.join("blackbox-cycle40.csv")).unwrap();
        assert_eq!(text.lines().count(), 1 + 290);
        assert!(text.lines().nth(1).unwrap().starts_with("1,"));
        assert!(text.lines().last().unwrap().starts_with("290,"));
        // A second run's dump of the same cycle goes beside it, never over it.
        let again = write(
            &OutputDir::prepare("blackbox_dir", &dir).unwrap(),
            &Dump {
                fault_cycle: 40,
                reason: "again".into(),
                cycles: vec![t(40, Mode::Fault)],
            },
        )
        .unwrap();
        assert_eq!(again.path, dir.join("blackbox-cycle40-2.csv"));
        assert_eq!(
            std::fs::read_to_string(dir.join("blackbox-cycle40.csv")).unwrap(),
            text
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
