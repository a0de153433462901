//! A foreign process speaking the wrong protocol version on every channel: rejected,
//! counted, and nothing else happens.

use std::time::Duration;
use steady_ipc::*;
use steady_tests::Rig;

#[test]
fn wrong_version_messages_are_rejected_and_counted_on_every_channel() {
    let rig = Rig::start(
        "foreign",
        &["--clock", "lockstep"],
        &["--clock", "lockstep"],
    );
    let before = rig.wait_until(Duration::from_secs(10), |s| s.mode == Mode::Holding as u32);
    let plant_before = rig.clients.plant(plant_request::STATUS, [0.0; 6]).unwrap();

    let node = services::node("foreign").unwrap();
    let encoder = services::publisher(&services::encoder(&node, &rig.names).unwrap()).unwrap();
    let dac = services::publisher(&services::dac(&node, &rig.names).unwrap()).unwrap();
    for k in 0..10u64 {
        encoder
            .send_copy(EncoderSample {
                protocol_version: PROTOCOL_VERSION + 1,
                status: 0,
                seq: u64::MAX - k,
                applied_command_seq: 0,
                plant_time_ns: 0,
                counts: [i64::MAX, i64::MIN, 0],
                publish_time_ns: u64::MAX,
                command_latency_ns: i64::MIN,
                calibration_id: u64::MAX,
            })
            .unwrap();
        dac.send_copy(DacCommand {
            protocol_version: 0,
            flags: dac_flags::ENABLE,
            answers_seq: u64::MAX,
            daemon_time_ns: 0,
            dac: [i32::MAX, i32::MIN, 0],
            reserved: 0,
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut request = Request::PhriOn.encode();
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
        s.rejected_messages >= before.rejected_messages + 11
    });
    assert_eq!(after.fault_bits, 0, "{}", after.fault_reason.text());
    assert_eq!(
        after.flags & status_flags::PHRI_ENABLED,
        0,
        "the refused request changed state"
    );
    let plant_after = rig.clients.plant(plant_request::STATUS, [0.0; 6]).unwrap();
    assert!(
        plant_after.rejected_messages >= plant_before.rejected_messages + 10,
        "plant rejected {} -> {}",
        plant_before.rejected_messages,
        plant_after.rejected_messages
    );
    // The daemon still runs on the real plant's samples.
    let c0 = after.cycle;
    rig.wait_until(Duration::from_secs(5), |s| {
        s.cycle > c0 + 200 && s.fault_bits == 0
    });
}
