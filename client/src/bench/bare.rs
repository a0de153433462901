//! The OS limit: a bare clock_nanosleep(TIMER_ABSTIME) loop at the daemon's period,
//! priority and core with nothing else in it (the cyclictest method). Its deadline and
//! overrun handling mirror steadyd's RT loop, so the two histograms compare like for like.

use hdrhistogram::Histogram;
use steady_ipc::timing::{histogram, record};
use steady_rt::{now_ns, pin_to_core, set_fifo_priority, sleep_until_ns};

pub struct BareLoop {
    pub cycles: u64,
    pub overruns: u64,
    pub wake_latency: Histogram<u64>,
    pub period: Histogram<u64>,
    /// Why SCHED_FIFO or pinning was refused, if it was.
    pub refused: Vec<String>,
}

/// Runs `cycles` periods on a thread of its own (so the caller's scheduling is untouched)
/// and returns its histograms.
pub fn run(core: usize, priority: i32, period_ns: i64, cycles: u64) -> Result<BareLoop, String> {
    std::thread::Builder::new()
        .name("steadyctl-bare-loop".into())
        .spawn(move || {
            let mut refused = Vec::new();
            if !pin_to_core(core) {
                refused.push(format!("could not pin the bare loop to core {core}"));
            }
            if let Err(e) = set_fifo_priority(priority) {
                refused.push(format!(
                    "SCHED_FIFO {priority} refused for the bare loop ({e})"
                ));
            }
            let (mut wake_latency, mut period) = (histogram(), histogram());
            let mut overruns = 0;
            let mut deadline = now_ns() + period_ns;
            let mut last_wake = now_ns();
            for _ in 0..cycles {
                sleep_until_ns(deadline);
                let wake = now_ns();
                record(&mut wake_latency, wake - deadline);
                record(&mut period, wake - last_wake);
                last_wake = wake;
                deadline += period_ns;
                if wake > deadline {
                    overruns += 1;
                    deadline = wake + period_ns - (wake - deadline) % period_ns;
                }
            }
            BareLoop {
                cycles,
                overruns,
                wake_latency,
                period,
                refused,
            }
        })
        .map_err(|e| format!("cannot start the bare loop thread: {e}"))?
        .join()
        .map_err(|_| "the bare loop thread panicked".to_string())
}

impl BareLoop {
    /// Before and after together.
    pub fn merged(a: &BareLoop, b: &BareLoop) -> BareLoop {
        let mut wake_latency = a.wake_latency.clone();
        let mut period = a.period.clone();
        // Same bounds on both sides: adding cannot fail.
        let _ = wake_latency.add(&b.wake_latency);
        let _ = period.add(&b.period);
        BareLoop {
            cycles: a.cycles + b.cycles,
            overruns: a.overruns + b.overruns,
            wake_latency,
            period,
            refused: Vec::new(),
        }
    }
}
