//! Each encoder_status bit where the loop sets it, read back from the samples it
//! publishes on real iceoryx2 services under a prefix of the test's own.
use super::*;
use nalgebra::Vector3;
use steady_model::{Calibration, DacSpec};

/// Records what it is told to output.
struct Fake {
    simulated: bool,
    calibration: Calibration,
    written: Vec<[i32; 3]>,
}

impl Fake {
    fn new(simulated: bool) -> Self {
        Self {
            simulated,
            calibration: Calibration::default(),
            written: Vec::new(),
        }
    }
}

impl Backend for Fake {
    fn is_simulated(&self) -> bool {
        self.simulated
    }
    fn calibration(&self) -> &Calibration {
        &self.calibration
    }
    fn read_counts(&self) -> [i64; 3] {
        [1, -2, 3]
    }
    fn write_dac(&mut self, codes: &[i32; 3]) {
        self.written.push(*codes);
    }
    fn advance(&mut self, _: f64) -> Result<(), crate::backend::BackendError> {
        Ok(())
    }
    fn event(&mut self, _: &PlantRequest) -> Result<(), RequestError> {
        Ok(())
    }
    fn payload_kg(&self) -> f64 {
        0.0
    }
    fn q_rad(&self) -> Vector3<f64> {
        Vector3::zeros()
    }
    fn x_m(&self) -> Vector3<f64> {
        Vector3::zeros()
    }
}

fn config(test: &str, clock: Clock) -> PlantConfig {
    // The test process is the plant and the daemon both: it makes their services.
    steady_ipc::access::declare_serving();
    PlantConfig {
        clock,
        period_s: 0.001,
        watchdog_ns: 40_000_000,
        names: ServiceNames::new(&format!("t{}-runner-{test}", std::process::id())).unwrap(),
        core: None,
        priority: None,
        cpu_dma_latency_us: None,
        profile: steady_rt::TimingProfile::General,
        hdr_dir: steady_ipc::files::OutputDir::prepare(
            "--hdr-dir",
            &std::env::temp_dir().join("steady-plant-test-hdr"),
        )
        .unwrap(),
    }
}

/// The daemon's end of the test: reads samples, sends commands.
struct Daemon {
    _node: iceoryx2::prelude::Node<services::Ipc>,
    samples: iceoryx2::port::subscriber::Subscriber<services::Ipc, EncoderSample, ()>,
    dac: iceoryx2::port::publisher::Publisher<services::Ipc, DacCommand, ()>,
    session_id: u64,
}

impl Daemon {
    fn new(cfg: &PlantConfig) -> Self {
        let node = services::node("runner-test-daemon").unwrap();
        Self {
            session_id: 0x5e55_1011,
            samples: services::subscriber(&services::encoder(&node, &cfg.names).unwrap(), 4)
                .unwrap(),
            dac: services::publisher(&services::dac(&node, &cfg.names).unwrap()).unwrap(),
            _node: node,
        }
    }

    fn command(&self, flags: u32, dac: [i32; 3], answers_seq: u64) {
        self.dac
            .send_copy(DacCommand {
                protocol_version: PROTOCOL_VERSION,
                flags,
                answers_seq,
                daemon_time_ns: 0,
                dac,
                reserved: 0,
                session_id: self.session_id,
            })
            .unwrap();
    }

    /// The newest sample published since the last call.
    fn sample(&self) -> EncoderSample {
        let mut last = None;
        while let Some(s) = self.samples.receive().unwrap() {
            last = Some(*s.payload());
        }
        last.expect("a sample was published")
    }
}

/// One command through the loop's own path, then the sample it publishes.
fn apply(io: &mut Io, daemon: &Daemon, flags: u32, dac: [i32; 3]) -> u32 {
    daemon.command(flags, dac, io.seq);
    io.take_command().unwrap();
    io.seq += 1;
    io.publish(now_ns()).unwrap();
    daemon.sample().status
}

#[test]
fn lockstep_and_simulated_are_set_by_clock_and_backend_in_every_sample() {
    for (clock, simulated, expected) in [
        (
            Clock::Lockstep,
            true,
            encoder_status::LOCKSTEP | encoder_status::SIMULATED,
        ),
        (Clock::Lockstep, false, encoder_status::LOCKSTEP),
        (Clock::Free, true, encoder_status::SIMULATED),
        (Clock::Free, false, 0),
    ] {
        let cfg = config(&format!("bits-{clock:?}-{simulated}"), clock);
        let node = services::node("runner-test").unwrap();
        let mut fake = Fake::new(simulated);
        let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
        let daemon = Daemon::new(&cfg);
        io.publish(now_ns()).unwrap();
        let s = daemon.sample();
        assert_eq!(s.status, expected, "{clock:?}, simulated {simulated}");
        assert_eq!(s.calibration_id, Calibration::default().fingerprint());
        assert_eq!(s.counts, [1, -2, 3]);
        // And after commands of either kind, which make the plant a driven one.
        let driven = expected | encoder_status::DRIVEN;
        assert_eq!(
            apply(&mut io, &daemon, dac_flags::ENABLE, [5, 5, 5]),
            driven
        );
        assert_eq!(apply(&mut io, &daemon, 0, [0; 3]), driven);
    }
}

#[test]
fn dac_saturated_is_set_for_an_enabled_full_scale_code_of_the_backends_dac() {
    let cfg = config("saturated", Clock::Free);
    let node = services::node("runner-test").unwrap();
    let mut fake = Fake::new(true);
    // A 12-bit DAC: full scale is 2047, not a 16-bit DAC's 32767.
    fake.calibration.dac = DacSpec {
        bits: 12,
        ..DacSpec::default()
    };
    let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
    let daemon = Daemon::new(&cfg);
    io.publish(now_ns()).unwrap();
    let on = dac_flags::ENABLE;
    let sat = encoder_status::DAC_SATURATED;
    assert_eq!(apply(&mut io, &daemon, on, [2046, -2046, 0]) & sat, 0);
    assert_eq!(apply(&mut io, &daemon, on, [0, -2047, 0]) & sat, sat);
    assert_eq!(apply(&mut io, &daemon, on, [40_000, 0, 0]) & sat, sat);
    assert_eq!(apply(&mut io, &daemon, on, [100, 0, 0]) & sat, 0, "cleared");
    // Not enabled: the output is zero, nothing is clipped.
    assert_eq!(apply(&mut io, &daemon, 0, [2047, 2047, 2047]) & sat, 0);
    // Saturated, then the watchdog zeroes the output: no longer saturated.
    assert_eq!(apply(&mut io, &daemon, on, [2047, 0, 0]) & sat, sat);
    io.watchdog(now_ns() + cfg.watchdog_ns + 1, cfg.watchdog_ns);
    io.publish(now_ns()).unwrap();
    assert_eq!(daemon.sample().status & sat, 0);
    drop(io);
    assert_eq!(
        fake.written,
        [
            [2046, -2046, 0],
            [0, -2047, 0],
            [40_000, 0, 0],
            [100, 0, 0],
            [0, 0, 0],
            [2047, 0, 0],
            [0, 0, 0],
        ]
    );
}

#[test]
fn watchdog_tripped_is_set_from_the_trip_until_the_next_command() {
    let cfg = config("watchdog", Clock::Free);
    let node = services::node("runner-test").unwrap();
    let mut fake = Fake::new(false);
    let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
    let daemon = Daemon::new(&cfg);
    io.publish(now_ns()).unwrap();
    let tripped = encoder_status::WATCHDOG_TRIPPED;
    assert_eq!(
        apply(&mut io, &daemon, dac_flags::ENABLE, [9, 9, 9]) & tripped,
        0
    );
    // Within the watchdog time: not tripped.
    io.watchdog(io.last_command_ns + cfg.watchdog_ns, cfg.watchdog_ns);
    io.publish(now_ns()).unwrap();
    assert_eq!(daemon.sample().status & tripped, 0);
    io.watchdog(io.last_command_ns + cfg.watchdog_ns + 1, cfg.watchdog_ns);
    assert_eq!(io.counts.watchdog_trips, 1);
    for _ in 0..3 {
        io.seq += 1;
        io.publish(now_ns()).unwrap();
        assert_eq!(daemon.sample().status & tripped, tripped);
    }
    // A command, enabled or not, clears it.
    assert_eq!(apply(&mut io, &daemon, 0, [0; 3]) & tripped, 0);
    drop(io);
    assert_eq!(fake.written, [[9, 9, 9], [0, 0, 0], [0, 0, 0]]);
}

/// One writer per plant, through the loop's own receive path: only the bound
/// session's commands answering samples sent reach the outputs; FINAL sticks.
#[test]
fn only_the_bound_sessions_commands_reach_the_outputs_and_final_sticks() {
    let cfg = config("sessions", Clock::Free);
    let node = services::node("runner-test").unwrap();
    let mut fake = Fake::new(true);
    let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
    let mut daemon = Daemon::new(&cfg);
    let daemon_session = daemon.session_id;
    let on = dac_flags::ENABLE;
    io.publish(now_ns()).unwrap();
    apply(&mut io, &daemon, on, [100, 0, 0]);
    // Another session on the same port, answering the newest sample: refused.
    daemon.session_id = 0xf0e1_9000;
    apply(&mut io, &daemon, on, [32767; 3]);
    daemon.session_id = 0;
    apply(&mut io, &daemon, on, [32767; 3]);
    // The bound session answering a sample not sent yet, or none: refused.
    daemon.session_id = daemon_session;
    daemon.command(on, [32767; 3], io.seq + 1);
    daemon.command(on, [32767; 3], 0);
    assert_eq!(io.take_command().unwrap(), None);
    // Another protocol: refused.
    daemon
        .dac
        .send_copy(DacCommand {
            protocol_version: PROTOCOL_VERSION - 1,
            flags: on,
            answers_seq: io.seq,
            daemon_time_ns: 0,
            dac: [32767; 3],
            reserved: 0,
            session_id: daemon_session,
        })
        .unwrap();
    io.take_command().unwrap();
    apply(&mut io, &daemon, on, [200, 0, 0]);
    // FINAL: zero, and nothing more from this session.
    apply(&mut io, &daemon, dac_flags::FINAL, [0; 3]);
    apply(&mut io, &daemon, on, [32767; 3]);
    let server_side = (
        io.gate.session_id(),
        io.gate.counts,
        io.counts.rejected,
        io.counts.commands,
    );
    drop(io);
    assert_eq!(fake.written, [[100, 0, 0], [200, 0, 0], [0, 0, 0]]);
    assert_eq!(
        server_side,
        (
            daemon_session,
            crate::gate::GateCounts {
                session_refusals: 3,
                unsent_seq_refusals: 2
            },
            6,
            3
        )
    );
}

#[test]
fn plant_info_goes_out_before_the_first_sample_and_reaches_a_later_subscriber() {
    let cfg = config("info", Clock::Free);
    let node = services::node("runner-test").unwrap();
    let mut fake = Fake::new(false);
    fake.calibration.joints[1].zero_offset_counts = -4321;
    let expected = fake.calibration;
    let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
    let early = services::plant_info_subscriber(&node, &cfg.names).unwrap();
    io.announce().unwrap();
    io.publish(now_ns()).unwrap();
    let info = services::latest_plant_info(&early).unwrap().unwrap();
    assert_eq!(info.calibration().unwrap(), expected);
    assert_eq!(
        (info.backend, info.clock, info.period_ns),
        (plant_backend::HARDWARE, plant_clock::FREE, 1_000_000)
    );
    // A daemon that starts later: the next period hands it the same PlantInfo.
    let reader = services::node("runner-test-late").unwrap();
    let late = services::plant_info_subscriber(&reader, &cfg.names).unwrap();
    io.deliver_info();
    assert_eq!(services::latest_plant_info(&late).unwrap(), Some(info));
    // The samples say they are in it.
    let daemon = Daemon::new(&cfg);
    io.seq += 1;
    io.publish(now_ns()).unwrap();
    assert_eq!(daemon.sample().calibration_id, info.calibration_id);
}

#[test]
fn a_plant_whose_calibration_a_daemon_would_refuse_does_not_start() {
    let cfg = config("bad-calibration", Clock::Free);
    let node = services::node("runner-test").unwrap();
    let mut fake = Fake::new(true);
    fake.calibration.joints[0].capstan_ratio = f64::NAN;
    let mut io = Io::open(&node, &node, &mut fake, &cfg).unwrap();
    let err = io.announce().unwrap_err().to_string();
    assert_eq!(
        err,
        "the plant's own PlantInfo is refused: PlantInfo calibration of joint 1: capstan_ratio = NaN is not a finite number"
    );
}
