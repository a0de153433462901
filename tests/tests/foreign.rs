//! Foreign processes (same user) on a running rig: a request of another version is
//! refused and counted; a foreign publisher on the DAC or encoder service is refused, so
//! it can neither drive the arm nor fake its samples.

use std::time::Duration;
use steady_ipc::services::CYCLES_BUFFER;
use steady_ipc::*;
use steady_tests::Rig;

/// A request of another protocol version is refused with its reason and counted, and
/// changes nothing. (Samples and commands of another version cannot come from a foreign
/// process: the encoder and DAC services admit one publisher each, tested below; the
/// plant's and the daemon's own tests send them through that one.)
#[test]
fn wrong_version_requests_are_rejected_and_counted() {
    let rig = Rig::start(
        "foreign",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    let before = rig.wait_until(Duration::from_secs(10), |s| s.mode == Mode::Holding as u32);
    let mut request = DaemonRequest::encode(&Command::PhriOn);
    request.protocol_version = 7;
    let stale_request = rig.clients.daemon_raw(request).unwrap();
    assert_eq!(stale_request.result, result_code::PROTOCOL);
    assert!(
        stale_request
            .reason
            .text()
            .contains(&format!("protocol_version 7 is not {PROTOCOL_VERSION}"))
    );
    let after = rig.wait_until(Duration::from_secs(5), |s| {
        s.rejected_messages > before.rejected_messages
    });
    assert_eq!(after.fault_bits, 0, "{}", after.fault_reason.text());
    assert_eq!(
        after.flags & status_flags::PHRI_ENABLED,
        0,
        "the refused request changed state"
    );
    let c0 = after.cycle;
    rig.wait_until(Duration::from_secs(5), |s| {
        s.cycle > c0 + 200 && s.fault_bits == 0
    });
}

/// The worst |x - x_d| and the fault bits over every cycle the daemon ran while `f` ran.
fn watch_hold<T>(rig: &Rig, f: impl FnOnce() -> T) -> (T, f64, u32, u64) {
    let node = services::node("foreign-watch").unwrap();
    let cycles =
        services::subscriber(&services::cycles(&node, &rig.names).unwrap(), CYCLES_BUFFER).unwrap();
    let start = std::time::Instant::now();
    let result = f();
    // What the daemon ran after `f` too: 100 ms more, and at least 600 ms in all (a refused
    // publisher returns at once, and the hold is still watched over the attack's 0.5 s).
    let rest = Duration::from_millis(600).saturating_sub(start.elapsed());
    std::thread::sleep(rest.max(Duration::from_millis(100)));
    let (mut worst_m, mut faults, mut seen) = (0.0f64, 0u32, 0u64);
    while let Some(t) = cycles.receive().unwrap() {
        let t = *t.payload();
        let e = (0..3)
            .map(|i| (t.x_m[i] - t.x_d_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst_m = worst_m.max(e);
        faults |= t.fault_bits;
        seen += 1;
    }
    (result, worst_m, faults, seen)
}

/// A foreign process (same user) publishes full-scale DAC codes of the
/// current protocol version for 0.5 s, answering the plant's newest sample as a daemon
/// would. It must not drive the arm: its publisher is refused (one writer per service),
/// or, if it got one, the plant rejects and counts every one of its commands.
#[test]
fn a_foreign_dac_publisher_cannot_drive_the_arm() {
    let rig = Rig::start("foreign-dac", &["--clock", "free"], &["--clock", "free"]);
    rig.wait_until(Duration::from_secs(20), |s| {
        s.mode == Mode::Holding as u32 && s.cycle > 3000
    });
    // The hold's own error over the same window, with nobody attacking (Git may still be
    // learning the arm's gravity error).
    let (_, baseline_m, _, _) = watch_hold(&rig, || ());
    let plant_before = rig.clients.plant(plant_request::STATUS, [0.0; 6]).unwrap();
    let node = services::rt_node("foreign-dac").unwrap();
    let samples = services::subscriber(&services::encoder(&node, &rig.names).unwrap(), 4).unwrap();
    let (outcome, worst_m, faults, seen) = watch_hold(&rig, || {
        let publisher = match services::publisher(&services::dac(&node, &rig.names).unwrap()) {
            Ok(p) => p,
            Err(e) => return Err(e.to_string()),
        };
        let (mut sent, mut newest_seq) = (0u64, 0u64);
        let since = std::time::Instant::now();
        while since.elapsed() < Duration::from_millis(500) {
            while let Some(s) = samples.receive().unwrap() {
                newest_seq = s.payload().seq;
            }
            publisher
                .send_copy(DacCommand {
                    protocol_version: PROTOCOL_VERSION,
                    flags: dac_flags::ENABLE,
                    answers_seq: newest_seq,
                    daemon_time_ns: 0,
                    dac: [32767; 3],
                    reserved: 0,
                    // A session of its own: a daemon's is random, this one guesses.
                    session_id: 0x0bad_5e55_1011 + sent,
                })
                .unwrap();
            sent += 1;
            std::thread::sleep(Duration::from_micros(500));
        }
        Ok(sent)
    });
    assert!(seen > 0, "no cycle watched");
    let plant_after = rig.clients.plant(plant_request::STATUS, [0.0; 6]).unwrap();
    println!(
        "foreign DAC publisher: {outcome:?}; worst hold error {:.3} mm over {seen} cycles; fault bits {faults}; plant rejected {} -> {}",
        worst_m * 1e3,
        plant_before.rejected_messages,
        plant_after.rejected_messages
    );
    match &outcome {
        Err(refusal) => assert!(
            refusal.contains(&rig.names.dac) && refusal.contains("one publisher"),
            "{refusal}"
        ),
        Ok(sent) => assert!(
            plant_after.rejected_messages >= plant_before.rejected_messages + sent,
            "{sent} foreign commands, plant rejected {} -> {}",
            plant_before.rejected_messages,
            plant_after.rejected_messages
        ),
    }
    if faults == 0 || rig.no_fault_of_steady(&rig.status()) {
        assert_hold_kept(worst_m, baseline_m);
    }
}

/// The other direction: a foreign process publishes encoder samples of the current
/// protocol, in the plant's calibration, numbered as the plant's next ones, with the arm
/// 5 cm away. Its publisher is refused, or the daemon rejects what it sends: the hold
/// does not move and nothing faults.
#[test]
fn a_foreign_encoder_publisher_cannot_fake_the_arm() {
    let rig = Rig::start(
        "foreign-encoder",
        &["--clock", "free"],
        &["--clock", "free"],
    );
    let before = rig.wait_until(Duration::from_secs(20), |s| {
        s.mode == Mode::Holding as u32 && s.cycle > 3000
    });
    let (_, baseline_m, _, _) = watch_hold(&rig, || ());
    let node = services::rt_node("foreign-encoder").unwrap();
    let samples = services::subscriber(&services::encoder(&node, &rig.names).unwrap(), 4).unwrap();
    let (outcome, worst_m, faults, seen) = watch_hold(&rig, || {
        let publisher = match services::publisher(&services::encoder(&node, &rig.names).unwrap()) {
            Ok(p) => p,
            Err(e) => return Err(e.to_string()),
        };
        let mut sent = 0u64;
        let since = std::time::Instant::now();
        while since.elapsed() < Duration::from_millis(500) {
            let mut newest = None;
            while let Some(s) = samples.receive().unwrap() {
                newest = Some(*s.payload());
            }
            if let Some(mut s) = newest {
                s.seq += 1;
                s.counts[1] += 2000;
                publisher.send_copy(s).unwrap();
                sent += 1;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        Ok(sent)
    });
    let after = rig.status();
    println!(
        "foreign encoder publisher: {outcome:?}; worst hold error {:.3} mm over {seen} cycles; fault bits {faults}; daemon rejected {} -> {}",
        worst_m * 1e3,
        before.rejected_messages,
        after.rejected_messages
    );
    if let Err(refusal) = &outcome {
        assert!(
            refusal.contains(&rig.names.encoder) && refusal.contains("one publisher"),
            "{refusal}"
        );
    }
    assert!(seen > 0, "no cycle watched");
    if faults == 0 || rig.no_fault_of_steady(&after) {
        assert_hold_kept(worst_m, baseline_m);
    }
}

/// The attacked hold stays within 0.5 mm of the unattacked one: full-scale codes (or a
/// sample 5 cm off) for even a few cycles would move the arm by centimetres.
fn assert_hold_kept(worst_m: f64, baseline_m: f64) {
    assert!(
        worst_m < baseline_m + 0.5e-3,
        "hold error up to {} mm, {} mm unattacked",
        worst_m * 1e3,
        baseline_m * 1e3
    );
}

/// A client that makes the telemetry service first, as iceoryx2's own
/// examples do (`open_or_create`, a buffer of 2), no longer leaves steadyd unable to start
/// with an iceoryx2 error: steadyd names the service, who made it, and what to do. And a
/// client of steady's library never makes a service: with no daemon running it creates
/// nothing and says so.
#[test]
fn a_service_a_client_made_first_is_named_and_a_library_client_makes_none() {
    let prefix = steady_tests::unique_prefix("shadow");
    let names = ServiceNames::new(&prefix).unwrap();
    // steady's own client, nothing running: no answer, and nothing made.
    let clients = steady_ipc::client::Clients::new(&names, Duration::from_millis(300)).unwrap();
    let err = clients.request(&Command::Status).unwrap_err().to_string();
    assert!(err.contains("is it running"), "{err}");
    // The test's own root: no folder of services yet is nothing made.
    let services_dir = steady_ipc::access::ipc_root().path.join("services");
    let made: Vec<_> = std::fs::read_dir(&services_dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            std::fs::read_to_string(e.path()).is_ok_and(|t| t.contains(&format!("\"{prefix}/")))
        })
        .collect();
    assert!(made.is_empty(), "the client made {made:?}");
    drop(clients);

    // A foreign client, the way iceoryx2's examples make a subscriber's service.
    let node = steady_ipc::services::node("foreign-shadow").unwrap();
    let _shadow = node
        .service_builder(&names.telemetry.as_str().try_into().unwrap())
        .publish_subscribe::<Telemetry>()
        .subscriber_max_buffer_size(2)
        .open_or_create()
        .unwrap();
    let daemon = steady_tests::command("steadyd")
        .args(["--prefix", &prefix])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&daemon.stderr);
    let last = err.lines().last().unwrap_or_default();
    assert_eq!(daemon.status.code(), Some(1), "{err}");
    assert!(
        last.contains(&format!(
            "service {}/daemon/telemetry exists with other settings",
            prefix
        )) && last.contains("made by uid")
            && last.contains("stop the process that made it"),
        "{last}"
    );
}
