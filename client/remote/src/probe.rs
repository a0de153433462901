//! `steadyctl --remote EP remote probe`: one subscriber of a bridge, measured. It counts
//! the relayed cycles (gaps and order by their cycle numbers), their latency from the
//! cycle's own clock reading to their arrival (meaningful on the arm's host or one whose
//! CLOCK_MONOTONIC is the same: a network namespace of it), and the bytes of every key.
//! With `stall` it subscribes and never reads, as a client that hangs would.

use crate::RemoteError;
use crate::client::Remote;
use hdrhistogram::Histogram;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use steady_ipc::Telemetry;
use zenoh::Wait;

/// What a probe saw.
#[derive(Debug, Clone)]
pub struct Probed {
    pub seconds: f64,
    /// Relayed cycles received, and the cycle numbers missing between them.
    pub cycles: u64,
    pub missing: u64,
    /// Cycles that came after a later one.
    pub reordered: u64,
    /// Samples and payload bytes of every key under the arm.
    pub samples: u64,
    pub bytes: u64,
    /// From the cycle's clock reading to its arrival here, ns.
    pub latency_ns: Histogram<u64>,
}

impl Probed {
    fn new() -> Result<Self, RemoteError> {
        Ok(Self {
            seconds: 0.0,
            cycles: 0,
            missing: 0,
            reordered: 0,
            samples: 0,
            bytes: 0,
            latency_ns: Histogram::new_with_bounds(1, 60_000_000_000, 3)
                .map_err(|e| RemoteError::Zenoh(format!("a histogram: {e}")))?,
        })
    }

    fn cycle(&mut self, t: &Telemetry, last: &mut Option<u64>) {
        let now = steady_rt::now_ns() as u64;
        let _ = self.latency_ns.record(now.saturating_sub(t.time_ns).max(1));
        self.count(t.cycle, last);
    }

    /// One numbered sample (a cycle, a sequence number): counted, with the numbers missing
    /// before it or whether it came late.
    fn count(&mut self, n: u64, last: &mut Option<u64>) {
        self.cycles += 1;
        match *last {
            Some(l) if n <= l => self.reordered += 1,
            Some(l) => self.missing += n - l - 1,
            None => {}
        }
        *last = Some(last.map_or(n, |l| l.max(n)));
    }
}

/// The ROS 2 node's joint states (`remote serve --ros2`) for `for_`: their count, the
/// sequence numbers missing from their attachments, and their latency from the source
/// time in the attachment (the arm's system clock) to their arrival here.
pub fn probe_ros2(
    remote: &Remote,
    o: &crate::ros2::Ros2Options,
    for_: Duration,
) -> Result<Probed, RemoteError> {
    let key = crate::ros2::joint_states_key(o)?;
    let probed: Counted = Arc::new(Mutex::new((Probed::new()?, None)));
    let seen = Arc::clone(&probed);
    let subscriber = remote
        .session
        .declare_subscriber(key)
        .callback(move |sample| {
            let now_ns = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as i64);
            let bytes = sample.payload().len() as u64;
            let attachment = sample.attachment().map(|a| a.to_bytes().into_owned());
            let Ok(mut guard) = seen.lock() else { return };
            let (p, last) = &mut *guard;
            p.samples += 1;
            p.bytes += bytes;
            if let Some((seq, source_ns)) =
                attachment.as_deref().and_then(crate::ros2::read_attachment)
            {
                let _ = p
                    .latency_ns
                    .record(now_ns.saturating_sub(source_ns).max(1) as u64);
                p.count(seq as u64, last);
            }
        })
        .wait()?;
    listen(subscriber, &probed, for_)
}

/// Subscribes to every key of the arm for `for_`, measuring what arrives (or, with
/// `stall`, reading nothing).
pub fn probe(remote: &Remote, for_: Duration, stall: bool) -> Result<Probed, RemoteError> {
    let all = remote.keys.all();
    if stall {
        // Zenoh's channel fills and is never emptied: the bridge's link to this
        // subscriber backs up, as to a client that hangs.
        let _subscriber = remote.session.declare_subscriber(all).wait()?;
        std::thread::sleep(for_);
        let mut p = Probed::new()?;
        p.seconds = for_.as_secs_f64();
        return Ok(p);
    }
    let probed: Counted = Arc::new(Mutex::new((Probed::new()?, None)));
    let cycle_key = remote.keys.cycle();
    let seen = Arc::clone(&probed);
    let subscriber = remote
        .session
        .declare_subscriber(all)
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            let Ok(mut guard) = seen.lock() else { return };
            let (p, last) = &mut *guard;
            p.samples += 1;
            p.bytes += bytes.len() as u64;
            if sample.key_expr().as_str() == cycle_key
                && let Ok(t) = Telemetry::read_bytes(&bytes)
            {
                p.cycle(&t, last);
            }
        })
        .wait()?;
    listen(subscriber, &probed, for_)
}

/// What a probe's callback counted, and the last number it saw.
type Counted = Arc<Mutex<(Probed, Option<u64>)>>;

/// Lets `subscriber`'s callback count into `probed` for `for_`, then what it counted.
fn listen(
    subscriber: zenoh::pubsub::Subscriber<()>,
    probed: &Counted,
    for_: Duration,
) -> Result<Probed, RemoteError> {
    let since = Instant::now();
    std::thread::sleep(for_);
    subscriber.undeclare().wait()?;
    let mut p = probed
        .lock()
        .map_err(|_| RemoteError::Zenoh("the probe's callback panicked".into()))?
        .0
        .clone();
    p.seconds = since.elapsed().as_secs_f64();
    Ok(p)
}
