//! steadyd and steady-plant as real processes over iceoryx2, each test under its own prefix.

use nalgebra::Vector3;
use std::time::Duration;
use steady_ipc::services;
use steady_ipc::*;
use steady_tests::Rig;

const G: f64 = 9.81;

#[test]
fn lockstep_run_learns_a_125_g_payload() {
    let rig = Rig::start(
        "learn",
        &["--payload", "0.125"],
        &["--clock", "lockstep", "--no-pacing"],
    );
    // 15 s of control time: Git at Table I's rate converges in about 5 s.
    let s = rig.wait_until(Duration::from_secs(60), |s| s.cycle >= 15_000);
    let mg = 0.125 * G;
    let uy = s.learned_force_n[1];
    assert!((uy - mg).abs() < 0.01 * mg, "u_y = {uy} N, m g = {mg} N");
    assert!(
        (s.payload_estimate_kg - 0.125).abs() < 0.00125,
        "estimate {} kg",
        s.payload_estimate_kg
    );
    let err: f64 = (0..3)
        .map(|i| (s.x_m[i] - s.set_point_m[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(err < 1e-4, "hold error {err} m");
    assert_eq!(Mode::from_u32(s.mode), Some(Mode::Holding));
    assert!(s.flags & status_flags::LOCKSTEP != 0);
}

/// The daemon's SCHED_FIFO thread and a SCHED_OTHER plant on one core: while it waits
/// for the answering sample the daemon must leave the plant the CPU. (sched_yield from a
/// FIFO thread gives it to FIFO threads only, and this rig faulted within a second.)
#[test]
fn lockstep_on_one_core_leaves_the_plant_the_cpu() {
    let rig = Rig::start(
        "one-core",
        &["--core", "0"],
        &["--clock", "lockstep", "--core", "0"],
    );
    let s = rig.wait_until(Duration::from_secs(30), |s| s.cycle >= 3000);
    assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
    assert_eq!(s.mode, Mode::Holding as u32);
    // A sample late by a whole wait (50 ms) would be one stale cycle.
    assert!(s.stale_samples <= 2, "{} stale cycles", s.stale_samples);
}

#[test]
fn sigterm_ramps_to_zero_torque_and_exits_zero() {
    let mut rig = Rig::start(
        "sigterm",
        &["--payload", "0.05"],
        &["--clock", "lockstep", "--no-pacing"],
    );
    rig.wait_until(Duration::from_secs(30), |s| s.cycle > 3000);
    // Watch the DAC commands from a node of our own.
    let node = services::rt_node("test-watch").unwrap();
    let dac = services::subscriber(&services::dac(&node, &rig.names).unwrap(), 4).unwrap();
    let daemon = rig.daemon.take().unwrap();
    daemon.signal(libc::SIGTERM);
    let (code, err) = daemon.wait(Duration::from_secs(10));
    assert_eq!(code, Some(0), "steadyd exit: {err}");
    assert!(err.contains("final command zero torque"), "{err}");
    // The counting allocator: nothing allocated on the RT thread after warm-up outside
    // iceoryx2's own calls (which are reported separately).
    assert!(
        err.contains("allocations after warm-up: 0 in project code"),
        "{err}"
    );
    let mut last = None;
    while let Some(s) = dac.receive().unwrap() {
        last = Some(*s.payload());
    }
    let last = last.expect("DAC commands were seen");
    assert_eq!(last.dac, [0; 3], "last command {last:?}");
    assert!(last.flags & dac_flags::FINAL != 0 && last.flags & dac_flags::ENABLE == 0);
}

#[test]
fn killing_the_plant_is_detected_as_stale_samples() {
    // Lockstep, paced at 1 kHz: a cycle only counts as stale after a 50 ms wait, so a busy
    // two-core machine cannot fake a dead plant; the detection logic is the free mode's.
    let mut rig = Rig::start(
        "killplant",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    rig.wait_until(Duration::from_secs(10), |s| s.cycle > 500);
    let before = rig.status();
    assert_eq!(before.fault_bits, 0);
    let plant = rig.plant.take().unwrap();
    plant.signal(libc::SIGKILL);
    let _ = plant.wait(Duration::from_secs(5));
    let s = rig.wait_until(Duration::from_secs(2), |s| {
        s.fault_bits & fault_bits::STALE_SAMPLES != 0
    });
    assert_eq!(Mode::from_u32(s.mode), Some(Mode::Fault));
    // Lockstep allows 500 ms of silence (a slow step is not a fault there); each cycle
    // waits 50 ms for its sample, so the fault latches on about the tenth.
    let cycles_to_detect = s.fault_cycle - s.last_sample_cycle;
    assert!(
        (1..=12).contains(&cycles_to_detect),
        "fault {} cycles after the last sample",
        cycles_to_detect
    );
    // Commands other than reset are refused while the fault is latched.
    let r = rig.clients.request(&Command::PhriOn).unwrap();
    assert_eq!(r.result, result_code::FAULT_LATCHED);
    assert!(
        r.reason.text().contains("fault is latched"),
        "{}",
        r.reason.text()
    );
}

#[test]
fn command_service_answers_status_and_rejects_invalid_commands() {
    let rig = Rig::start("commands", &[], &["--clock", "lockstep", "--no-pacing"]);
    let s = rig.status();
    assert_eq!(s.result, RESULT_OK);
    assert!((s.stiffness_n_per_m - 38.44).abs() < 1e-12 && (s.eta - 0.001).abs() < 1e-15);
    // A NaN from a foreign sender, where the protocol expects a number.
    let mut nan_set_point = DaemonRequest::encode(&Command::SetPoint {
        target_m: Vector3::new(0.0, 0.04, 0.0),
        over_s: None,
    });
    nan_set_point.values[0] = f64::NAN;
    let mut unknown = DaemonRequest::encode(&Command::Hold);
    unknown.kind = 99;
    let gains = |km: Option<f64>, t_it_s: Option<f64>| {
        Command::SetGains(GainsChange {
            stiffness_n_per_m: km,
            damping_n_s_per_m: None,
            eta: None,
            gamma: None,
            t_it_s,
        })
    };
    for (wire, code, needle) in [
        (
            nan_set_point,
            result_code::MALFORMED,
            "x_m = NaN is not a finite number",
        ),
        (
            DaemonRequest::encode(&Command::SetPoint {
                target_m: Vector3::new(0.0, 0.0, 0.5),
                over_s: None,
            }),
            result_code::WORKSPACE,
            "out of reach",
        ),
        (
            DaemonRequest::encode(&gains(Some(-5.0), None)),
            result_code::OUT_OF_RANGE,
            "stiffness_n_per_m = -5",
        ),
        (
            DaemonRequest::encode(&gains(Some(600.0), None)),
            result_code::OUT_OF_RANGE,
            "stiffness_n_per_m = 600 is above its limit limits.max_stiffness_n_per_m = 500",
        ),
        (
            DaemonRequest::encode(&gains(None, Some(0.0015))),
            result_code::OUT_OF_RANGE,
            "t_it",
        ),
        (
            DaemonRequest::encode(&Command::LearnLoad(Vector3::new(0.0, 9.0, 0.0))),
            result_code::OUT_OF_RANGE,
            "|learned_force_n| = 9 is above its limit learning.bound_n = 5",
        ),
        (unknown, result_code::MALFORMED, "kind 99 is unknown"),
    ] {
        let r = rig.clients.daemon_raw(wire).unwrap();
        assert_eq!(r.result, code, "{wire:?}: {}", r.reason.text());
        assert!(
            r.reason.text().contains(needle),
            "'{}' lacks '{needle}'",
            r.reason.text()
        );
        assert!(
            (r.stiffness_n_per_m - 38.44).abs() < 1e-12,
            "a refused command changed nothing"
        );
    }
    // A valid change is applied, and the reply already shows it.
    let r = rig.clients.request(&gains(Some(50.0), None)).unwrap();
    assert_eq!(r.result, RESULT_OK, "{}", r.reason.text());
    assert!(
        (r.stiffness_n_per_m - 50.0).abs() < 1e-12,
        "{}",
        r.stiffness_n_per_m
    );
    assert!(
        (r.damping_n_s_per_m - 12.40).abs() < 1e-12,
        "damping unchanged"
    );
    let r = rig.clients.request(&Command::PhriOff).unwrap();
    assert_eq!(
        r.result,
        result_code::PHRI_ALREADY_OFF,
        "pHRI off while already off"
    );
    // The daemon keeps running after all of it.
    let c0 = rig.status().cycle;
    rig.wait_until(Duration::from_secs(5), |s| s.cycle > c0 + 100);
}

#[test]
fn lockstep_matches_steady_lab_bit_for_bit_over_five_seconds() {
    // The same scenario in-process: Table I, 125 g from the start, encoder path, 2 sub-steps,
    // and steadyd's start-up (the lab's default is the paper's form, for its figures).
    let dir = std::env::temp_dir().join(format!("steady-bitexact-{}", std::process::id()));
    steady_tests::run_ok(
        steady_tests::command("steady-lab")
            .args([
                "run",
                "--scenario",
                "setpoint",
                "--payload",
                "0.125",
                "--encoder",
                "--duration",
                "5",
                "--startup-velocity",
                "interpolated",
                "--out",
            ])
            .arg(&dir),
    );
    let csv = steady_tests::Csv::read(&dir.join("run.csv"));
    let [t1, t2, t3]: [Vec<f64>; 3] = ["tau_1_nm", "tau_2_nm", "tau_3_nm"].map(|c| csv.column(c));
    let lab: Vec<[f64; 3]> = (0..t1.len()).map(|k| [t1[k], t2[k], t3[k]]).collect();
    assert_eq!(lab.len(), 5000);

    // Subscribe to every cycle's telemetry before the daemon starts. A client only opens
    // the daemon's services; the test makes this one first, as the daemon's
    // user and with its settings, which the daemon accepts.
    steady_ipc::access::declare_serving();
    let prefix = steady_tests::unique_prefix("bitexact");
    let names = ServiceNames::new(&prefix).unwrap();
    let node = services::node("test-telemetry").unwrap();
    let telemetry =
        services::subscriber(&services::telemetry(&node, &names).unwrap(), 4096).unwrap();
    let _plant = steady_tests::Proc::spawn(
        "steady-plant",
        "steady-plant",
        &["sim", "--prefix", &prefix, "--payload", "0.125"],
    );
    let _daemon = steady_tests::Proc::spawn(
        "steadyd",
        "steadyd",
        &[
            "--prefix",
            &prefix,
            "--clock",
            "lockstep",
            // Paced at 1 kHz, so that the 4096-deep telemetry buffer gives this test
            // seconds of slack to drain even on a loaded machine.
            "--telemetry-every",
            "1",
        ],
    );
    let mut daemon_tau = vec![None; 5000];
    // Telemetry names its control step, so the lab's sample n is the daemon's step n + 1
    // whatever the OS did: a message lost on a loaded machine leaves a gap, not a shift.
    let (mut received, mut newest_step) = (0usize, 0u64);
    let since = std::time::Instant::now();
    while newest_step < 5000 {
        assert!(
            since.elapsed() < Duration::from_secs(60),
            "telemetry stopped at control step {newest_step}"
        );
        while let Some(t) = telemetry.receive().unwrap() {
            let step = t.payload().control_step;
            newest_step = newest_step.max(step);
            // A fault ramps the torque out: a real divergence from the lab, but not a
            // numerical one, so it is reported as what it is.
            assert!(
                t.payload().fault_bits == 0,
                "the daemon faulted at control step {step} (cycle {}): {:?}",
                t.payload().cycle,
                fault_bits::describe(t.payload().fault_bits)
            );
            if (1..=5000).contains(&step) {
                daemon_tau[step as usize - 1] = Some(t.payload().tau_nm);
                received += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(
        received >= 4900,
        "only {received} of 5000 control steps received"
    );
    for (k, (d, l)) in daemon_tau.iter().zip(&lab).enumerate() {
        let Some(d) = d else { continue };
        for j in 0..3 {
            assert!(
                d[j].to_bits() == l[j].to_bits(),
                "cycle {k}: joint {} torque {} (daemon) vs {} (lab)",
                j + 1,
                d[j],
                l[j]
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The plant runs at 1 kHz; a daemon told to run at 2 kHz would take each plant period for
/// one of its own and halve every velocity. It faults instead, and stays faulted.
#[test]
fn a_plant_on_another_period_than_the_controller_is_a_fault() {
    let rig = Rig::start(
        "period",
        &["--clock", "lockstep"],
        &["--clock", "lockstep", "--period-us", "500"],
    );
    let s = rig.wait_until(Duration::from_secs(10), |s| s.mode == Mode::Fault as u32);
    assert_eq!(
        s.fault_bits,
        fault_bits::PLANT_PERIOD,
        "{}",
        s.fault_reason.text()
    );
    let reason = s.fault_reason.text();
    assert!(
        reason.contains("the plant samples every 1000 us, the controller runs every 500 us"),
        "{reason}"
    );
    // About 100 samples are averaged first: the fault comes right after them.
    assert!(s.fault_cycle < 400, "faulted at cycle {}", s.fault_cycle);
    // A reset does not make the same plant acceptable: it is refused with the reason, and
    // the fault stays as it was.
    let first_fault = s.fault_cycle;
    let r = rig.clients.request(&Command::ResetFault).unwrap();
    assert_eq!(r.result, result_code::RESET_REFUSED, "{}", r.reason.text());
    assert!(
        r.reason
            .text()
            .starts_with("the plant still samples every 1000 us, the controller every 500 us"),
        "{}",
        r.reason.text()
    );
    assert_eq!(Mode::from_u32(r.mode), Some(Mode::Fault));
    assert_eq!(r.fault_cycle, first_fault);
    assert_eq!(r.fault_bits, fault_bits::PLANT_PERIOD);
}

/// The simulated plant publishes its calibration (the default) on `{prefix}/plant/info`;
/// a reader that subscribes after the plant started still gets it, and every sample,
/// with a daemon running or not, carries its fingerprint.
#[test]
fn the_simulated_plant_publishes_its_calibration_to_a_late_reader() {
    let prefix = steady_tests::unique_prefix("sim-info");
    let names = ServiceNames::new(&prefix).unwrap();
    let _plant = steady_tests::Proc::spawn(
        "steady-plant",
        "steady-plant",
        &["sim", "--prefix", &prefix, "--clock", "lockstep"],
    );
    std::thread::sleep(Duration::from_millis(500));
    let node = services::rt_node("sim-info-reader").unwrap();
    let info_sub = services::plant_info_subscriber(&node, &names).unwrap();
    let samples = services::subscriber(&services::encoder(&node, &names).unwrap(), 4).unwrap();
    let since = std::time::Instant::now();
    let info = loop {
        if let Some(info) = services::latest_plant_info(&info_sub).unwrap() {
            break info;
        }
        assert!(since.elapsed() < Duration::from_secs(10), "no PlantInfo");
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(
        info.calibration().unwrap(),
        steady_model::Calibration::default()
    );
    assert_eq!(
        (info.backend, info.clock, info.period_ns),
        (plant_backend::SIMULATION, plant_clock::LOCKSTEP, 1_000_000)
    );
    let sample = loop {
        if let Some(s) = samples.receive().unwrap() {
            break *s.payload();
        }
        assert!(since.elapsed() < Duration::from_secs(10), "no sample");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(sample.calibration_id, info.calibration_id);
    let simulated = encoder_status::SIMULATED | encoder_status::LOCKSTEP;
    assert_eq!(sample.status & simulated, simulated);
}

/// Steadyd's default start-up (the ramp's own velocity)
/// brings the tool from where the plant starts to the set-point without running past it
/// by more than 0.2 mm, with no tool and with a 50 g tool from the start. With (12) as
/// printed, the default before, it ran 4.4 mm past (`steady-lab`, lab/tests/cli.rs).
#[test]
fn steadyd_brings_the_tool_to_the_set_point_without_running_past_it() {
    for tool_kg in [0.0, 0.05] {
        let rig = Rig::start(
            "start-overshoot",
            &["--clock", "lockstep"],
            &["--clock", "lockstep"],
        );
        let node = services::node("test-start-overshoot").unwrap();
        let telemetry =
            services::subscriber(&services::telemetry(&node, &rig.names).unwrap(), 4096).unwrap();
        if tool_kg > 0.0 {
            let attached = rig
                .clients
                .plant(
                    plant_request::ATTACH_PAYLOAD,
                    [tool_kg, 0.0, 0.0, 0.0, 0.0, 0.0],
                )
                .unwrap();
            assert_eq!(attached.result, RESULT_OK, "{}", attached.reason.text());
        }
        let mut seen: Vec<Telemetry> = Vec::new();
        let since = std::time::Instant::now();
        while seen.last().is_none_or(|t| t.cycle < 5000) {
            assert!(
                since.elapsed() < Duration::from_secs(30),
                "{} records",
                seen.len()
            );
            while let Some(t) = telemetry.receive().unwrap() {
                seen.push(*t.payload());
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        let target = Vector3::from(rig.status().set_point_m);
        let start = Vector3::from(seen[0].x_m);
        assert!(
            seen[0].cycle < 500,
            "first record at cycle {}",
            seen[0].cycle
        );
        let along = (target - start).normalize();
        let past_m = seen
            .iter()
            .map(|t| along.dot(&(Vector3::from(t.x_m) - target)))
            .fold(0.0, f64::max);
        assert!(
            past_m <= 0.2e-3,
            "{tool_kg} kg: {:.3} mm past the set-point",
            past_m * 1e3
        );
        assert!(seen.iter().all(|t| t.fault_bits == 0), "a fault at start");
    }
}
