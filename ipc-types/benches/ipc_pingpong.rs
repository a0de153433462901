//! Round trip between two processes over iceoryx2 with the project's own services and
//! message types: an EncoderSample out on `{prefix}/plant/encoder`, the DacCommand
//! answering it back on `{prefix}/daemon/dac`, both sides busy-polling on cores of their
//! own. One-way latency is half the round trip; compare it with iceoryx2's own
//! publish-subscribe benchmark on the same machine (docs/performance.md).
//!
//! The echo side is this same executable, started again with STEADY_PINGPONG_ECHO set.

use criterion::Criterion;
use std::hint::black_box;
use std::process::{Child, Command};
use std::time::{Duration, Instant};
use steady_ipc::services::{self, Ipc};
use steady_ipc::*;

const ECHO_ENV: &str = "STEADY_PINGPONG_ECHO";
/// The echo exits after this long without a sample (its parent is gone).
const ECHO_IDLE: Duration = Duration::from_secs(10);

type EncoderPublisher = iceoryx2::port::publisher::Publisher<Ipc, EncoderSample, ()>;
type DacSubscriber = iceoryx2::port::subscriber::Subscriber<Ipc, DacCommand, ()>;

fn sample(seq: u64) -> EncoderSample {
    EncoderSample {
        protocol_version: PROTOCOL_VERSION,
        status: 0,
        seq,
        applied_command_seq: seq.saturating_sub(1),
        plant_time_ns: seq * 1_000_000,
        counts: [1, 2, 3],
        publish_time_ns: 0,
        command_latency_ns: 0,
        // The echo does not read it; hashing a calibration here would be timed.
        calibration_id: 0,
    }
}

/// The daemon's side, reduced to answering: each new sample gets its DacCommand at once.
/// It calls iceoryx2 directly, so any error ends it with its message.
fn echo(prefix: &str, core: usize) -> Result<(), Box<dyn std::error::Error>> {
    steady_rt::pin_to_core(core);
    let names = ServiceNames::new(prefix)?;
    let node = services::node("pingpong-echo")?;
    let encoder = services::subscriber(&services::encoder(&node, &names)?, 4)?;
    let dac = services::publisher(&services::dac(&node, &names)?)?;
    let mut last_seen = Instant::now();
    let mut polls = 0u32;
    loop {
        if let Some(s) = encoder.receive()? {
            let s = *s.payload();
            if s.seq == u64::MAX {
                return Ok(());
            }
            dac.send_copy(DacCommand {
                protocol_version: PROTOCOL_VERSION,
                flags: dac_flags::ENABLE,
                answers_seq: s.seq,
                daemon_time_ns: 0,
                dac: [0; 3],
                reserved: 0,
                session_id: 1,
            })?;
            polls = 0;
            last_seen = Instant::now();
        } else {
            polls += 1;
            if polls.is_multiple_of(1 << 20) && last_seen.elapsed() > ECHO_IDLE {
                return Ok(());
            }
        }
    }
}

struct Pinger {
    _node: iceoryx2::node::Node<Ipc>,
    encoder: EncoderPublisher,
    dac: DacSubscriber,
    seq: u64,
    echo: Child,
}

impl Pinger {
    fn start(core: usize, echo_core: usize) -> Self {
        let prefix = format!("pingpong-{}", std::process::id());
        let names = ServiceNames::new(&prefix).unwrap();
        let node = services::node("pingpong").unwrap();
        let encoder = services::publisher(&services::encoder(&node, &names).unwrap()).unwrap();
        let dac = services::subscriber(&services::dac(&node, &names).unwrap(), 4).unwrap();
        let echo = Command::new(std::env::current_exe().unwrap())
            .env(ECHO_ENV, format!("{prefix},{echo_core}"))
            .spawn()
            .expect("cannot start the echo process");
        steady_rt::pin_to_core(core);
        let mut p = Self {
            _node: node,
            encoder,
            dac,
            seq: 0,
            echo,
        };
        // The first exchanges connect the ports; they are not measured.
        let since = Instant::now();
        while !p.round_trip_within(Duration::from_millis(100)) {
            assert!(since.elapsed() < Duration::from_secs(10), "no echo");
        }
        p
    }

    fn round_trip_within(&mut self, timeout: Duration) -> bool {
        self.seq += 1;
        self.encoder.send_copy(sample(self.seq)).unwrap();
        let since = Instant::now();
        loop {
            if let Some(c) = self.dac.receive().unwrap()
                && c.answers_seq == self.seq
            {
                return true;
            }
            if since.elapsed() > timeout {
                return false;
            }
        }
    }

    #[inline]
    fn round_trip(&mut self) {
        self.seq += 1;
        self.encoder.send_copy(sample(self.seq)).unwrap();
        loop {
            if let Some(c) = self.dac.receive().unwrap()
                && c.answers_seq == self.seq
            {
                return;
            }
        }
    }
}

impl Drop for Pinger {
    fn drop(&mut self) {
        let _ = self.encoder.send_copy(sample(u64::MAX));
        let since = Instant::now();
        while since.elapsed() < Duration::from_secs(2) {
            if self.echo.try_wait().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.echo.kill();
        let _ = self.echo.wait();
    }
}

fn benches(c: &mut Criterion) {
    let mut p = Pinger::start(0, 1);
    c.bench_function("ipc/round_trip_two_processes", |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                p.round_trip();
            }
            start.elapsed()
        })
    });
    drop(p);

    // What one publish costs the publisher (the daemon pays it every cycle).
    let names = ServiceNames::new(&format!("pingpong-pub-{}", std::process::id())).unwrap();
    let node = services::node("pingpong-pub").unwrap();
    let encoder = services::publisher(&services::encoder(&node, &names).unwrap()).unwrap();
    let encoder_sub = services::subscriber(&services::encoder(&node, &names).unwrap(), 4).unwrap();
    let mut seq = 0;
    c.bench_function("ipc/publish_encoder_sample", |b| {
        b.iter(|| {
            seq += 1;
            encoder.send_copy(black_box(sample(seq))).unwrap();
        })
    });
    black_box(encoder_sub.receive().unwrap().is_some());
}

fn main() {
    // Both ends stand in for the daemon and the plant, which make their services.
    steady_ipc::access::declare_serving();
    if let Ok(spec) = std::env::var(ECHO_ENV) {
        let (prefix, core) = spec.split_once(',').expect("prefix,core");
        if let Err(e) = echo(prefix, core.parse().expect("core")) {
            eprintln!("pingpong echo: {e}");
            std::process::exit(1);
        }
        return;
    }
    let mut c = Criterion::default().configure_from_args();
    benches(&mut c);
    c.final_summary();
}
