//! The OS limit, measured the daemon's way: steady-rt's pacer at the daemon's period,
//! priority and core with nothing in it, once with /dev/cpu_dma_latency held at 0 (as
//! steadyd holds it) and once without, so the cost of deep idle states shows apart.

use crate::RigError;
use hdrhistogram::Histogram;
use steady_ipc::timing::{histogram, record};
use steady_rt::{Pacer, hold_cpu_dma_latency, pin_to_core, set_fifo_priority};

pub struct BareLoop {
    pub cycles: u64,
    pub overruns: u64,
    pub wake_latency: Histogram<u64>,
    pub period: Histogram<u64>,
    /// Whether /dev/cpu_dma_latency was held at 0 while it ran.
    pub pm_qos: bool,
    /// Why SCHED_FIFO, pinning or PM QoS was refused, if it was.
    pub refused: Vec<String>,
}

/// Runs `cycles` periods on a thread of its own (so the caller's scheduling is untouched)
/// and returns its histograms.
pub fn run(
    core: usize,
    priority: i32,
    period_ns: i64,
    cycles: u64,
    pm_qos: bool,
) -> Result<BareLoop, RigError> {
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
            let guard = if pm_qos {
                hold_cpu_dma_latency(0)
                    .map_err(|e| refused.push(format!("bare loop: PM QoS refused: {e}")))
                    .ok()
            } else {
                None
            };
            let (mut wake_latency, mut period) = (histogram(), histogram());
            let mut overruns = 0;
            let mut pacer = Pacer::starting_now(period_ns)?;
            for _ in 0..cycles {
                let tick = pacer.wait();
                record(&mut wake_latency, tick.latency_ns);
                if tick.period_ns > 0 {
                    record(&mut period, tick.period_ns);
                }
                overruns += tick.overrun() as u64;
            }
            Ok(BareLoop {
                cycles,
                overruns,
                wake_latency,
                period,
                pm_qos: guard.is_some(),
                refused,
            })
        })
        .map_err(|source| RigError::Thread {
            what: "bare loop thread".into(),
            source,
        })?
        .join()
        .map_err(|_| RigError::Panicked("the bare loop thread"))?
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
            pm_qos: a.pm_qos && b.pm_qos,
            refused: Vec::new(),
        }
    }
}
