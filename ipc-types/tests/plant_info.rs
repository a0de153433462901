//! PlantInfo: the calibration round trip is bit-exact, a corrupt message is refused
//! naming the field, no bit pattern panics, and a subscriber that comes after the plant
//! published still gets it (iceoryx2's history).

use proptest::prelude::*;
use steady_ipc::iceoryx2::port::update_connections::UpdateConnections;
use steady_ipc::services;
use steady_ipc::*;
use steady_model::{Calibration, DacSpec, JointCalibration};

/// A calibration unlike the default in every field.
fn odd_calibration() -> Calibration {
    let joint =
        |counts_per_motor_rev, capstan_ratio, direction, zero_offset_counts| JointCalibration {
            counts_per_motor_rev,
            capstan_ratio,
            direction,
            zero_offset_counts,
            torque_constant_nm_per_a: 0.0311,
        };
    Calibration {
        joints: [
            joint(2000.0, 9.7, -1, -1234),
            joint(4096.0, 12.25, 1, 77),
            joint(1024.0, 0.1 + 0.2, -1, 0),
        ],
        dac: DacSpec {
            bits: 14,
            full_scale_v: 5.0,
            amplifier_a_per_v: 1.0 / 1.8181818181818181,
        },
    }
}

fn assert_bits_equal(a: &Calibration, b: &Calibration) {
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert_eq!(
            x.counts_per_motor_rev.to_bits(),
            y.counts_per_motor_rev.to_bits()
        );
        assert_eq!(x.capstan_ratio.to_bits(), y.capstan_ratio.to_bits());
        assert_eq!(x.direction, y.direction);
        assert_eq!(x.zero_offset_counts, y.zero_offset_counts);
        assert_eq!(
            x.torque_constant_nm_per_a.to_bits(),
            y.torque_constant_nm_per_a.to_bits()
        );
    }
    assert_eq!(a.dac.bits, b.dac.bits);
    assert_eq!(a.dac.full_scale_v.to_bits(), b.dac.full_scale_v.to_bits());
    assert_eq!(
        a.dac.amplifier_a_per_v.to_bits(),
        b.dac.amplifier_a_per_v.to_bits()
    );
    assert_eq!(a.fingerprint(), b.fingerprint());
}

#[test]
fn the_calibration_round_trips_bit_exact() {
    for cal in [Calibration::default(), odd_calibration()] {
        let info = PlantInfo::from_calibration(
            &cal,
            plant_backend::HARDWARE,
            plant_clock::FREE,
            1_000_000,
        );
        assert_eq!(info.protocol_version, PROTOCOL_VERSION);
        assert_eq!(info.calibration_id, cal.fingerprint());
        assert_eq!(
            (info.backend, info.clock, info.period_ns),
            (2, 2, 1_000_000)
        );
        assert_eq!(info.reserved, 0);
        let back = info.calibration().unwrap();
        assert_eq!(back, cal);
        assert_bits_equal(&back, &cal);
    }
    let sim = PlantInfo::from_calibration(
        &Calibration::default(),
        plant_backend::SIMULATION,
        plant_clock::LOCKSTEP,
        1_000_000,
    );
    assert_eq!((sim.backend, sim.clock), (1, 1));
    assert_eq!(sim.direction, [1, -1, -1]);
}

fn good() -> PlantInfo {
    PlantInfo::from_calibration(
        &odd_calibration(),
        plant_backend::HARDWARE,
        plant_clock::FREE,
        1_000_000,
    )
}

fn refused(change: impl FnOnce(&mut PlantInfo)) -> String {
    let mut info = good();
    change(&mut info);
    info.calibration().unwrap_err().to_string()
}

#[test]
fn a_corrupt_plant_info_is_refused_naming_the_field() {
    assert_eq!(
        refused(|i| i.capstan_ratio[1] = f64::NAN),
        "PlantInfo calibration of joint 2: capstan_ratio = NaN is not a finite number"
    );
    assert_eq!(
        refused(|i| i.counts_per_motor_rev[0] = 0.0),
        "PlantInfo calibration of joint 1: counts_per_motor_rev = 0 must be greater than zero"
    );
    assert_eq!(
        refused(|i| i.direction[2] = 0),
        "PlantInfo calibration of joint 3: direction = 0 is out of range: must be +1 or -1"
    );
    // Not truncated to an i8 first: 255 is not -1.
    assert_eq!(
        refused(|i| i.direction[0] = 255),
        "PlantInfo calibration of joint 1: direction = 255 is out of range: must be +1 or -1"
    );
    assert_eq!(
        refused(|i| i.torque_constant_nm_per_a[2] = f64::INFINITY),
        "PlantInfo calibration of joint 3: torque_constant_nm_per_a = inf is not a finite number"
    );
    assert_eq!(
        refused(|i| i.dac_bits = 0),
        "PlantInfo calibration: dac_bits = 0 is out of range: must be between 2 and 32"
    );
    assert_eq!(
        refused(|i| i.dac_full_scale_v = -10.0),
        "PlantInfo calibration: dac_full_scale_v = -10 must be greater than zero"
    );
    assert!(
        refused(|i| i.zero_offset_counts[1] = i64::MAX)
            .starts_with("PlantInfo calibration of joint 2: zero_offset_counts = "),
    );
    assert_eq!(
        refused(|i| i.protocol_version = 2),
        format!("PlantInfo protocol_version = 2 is not {PROTOCOL_VERSION}")
    );
    assert_eq!(
        refused(|i| i.backend = 0),
        "PlantInfo backend = 0 is not 1 (simulation) or 2 (hardware)"
    );
    assert_eq!(
        refused(|i| i.clock = 3),
        "PlantInfo clock = 3 is not 1 (lockstep) or 2 (free)"
    );
    assert_eq!(
        refused(|i| i.period_ns = 0),
        "PlantInfo period_ns = 0 is out of range: 1 ns to 1 s"
    );
    // A valid value that is not what the plant sent: the fingerprint catches it.
    let err = refused(|i| i.capstan_ratio[0] = 9.8);
    assert!(
        err.starts_with("PlantInfo calibration_id = 0x")
            && err.contains("is not the fingerprint of the calibration it carries"),
        "{err}"
    );
    let mut info = good();
    info.calibration_id ^= 1;
    assert_eq!(
        info.calibration(),
        Err(PlantInfoError::Fingerprint {
            found: good().calibration_id ^ 1,
            computed: good().calibration_id,
        })
    );
}

fn any_info() -> impl Strategy<Value = PlantInfo> {
    let f3 = || prop::array::uniform3(any::<u64>().prop_map(f64::from_bits));
    (
        (any::<u32>(), 0u32..4, 0u32..4, any::<u32>(), any::<u64>()),
        (
            f3(),
            f3(),
            prop::array::uniform3(-2i32..3),
            any::<[i64; 3]>(),
        ),
        (f3(), any::<u64>(), any::<u64>(), any::<u64>()),
    )
        .prop_map(
            |(
                (protocol, backend, clock, dac_bits, period_ns),
                (counts, capstan, direction, zero),
                (kt, full_scale, amplifier, id),
            )| PlantInfo {
                protocol_version: if protocol % 2 == 0 {
                    PROTOCOL_VERSION
                } else {
                    protocol
                },
                backend,
                clock,
                dac_bits: dac_bits % 40,
                period_ns: period_ns % 2_000_000_000,
                calibration_id: id,
                counts_per_motor_rev: counts,
                capstan_ratio: capstan,
                direction,
                reserved: 0,
                zero_offset_counts: zero,
                torque_constant_nm_per_a: kt,
                dac_full_scale_v: f64::from_bits(full_scale),
                amplifier_a_per_v: f64::from_bits(amplifier),
            },
        )
}

proptest! {
    /// Whatever arrives: an answer, no panic; what is accepted is a valid calibration
    /// whose fingerprint is the message's id and which goes back to the same message.
    #[test]
    fn any_bit_pattern_is_answered_and_what_is_accepted_is_valid(info in any_info()) {
        if let Ok(cal) = info.calibration() {
            prop_assert!(cal.validate().is_ok());
            prop_assert_eq!(cal.fingerprint(), info.calibration_id);
            let again = PlantInfo::from_calibration(&cal, info.backend, info.clock, info.period_ns);
            prop_assert_eq!(again.calibration(), Ok(cal));
        }
    }

    /// Valid calibrations: the round trip is exact and the id is always the fingerprint.
    #[test]
    fn valid_calibrations_round_trip(
        counts in prop::array::uniform3(1.0f64..1e5),
        capstan in prop::array::uniform3(0.01f64..100.0),
        negative in prop::array::uniform3(any::<bool>()),
        zero in prop::array::uniform3(-1_000_000_000i64..1_000_000_000),
        kt in prop::array::uniform3(1e-4f64..1.0),
        bits in 2u32..=32,
        full_scale in 0.1f64..100.0,
        amplifier in 0.01f64..10.0,
    ) {
        let cal = Calibration {
            joints: std::array::from_fn(|i| JointCalibration {
                counts_per_motor_rev: counts[i],
                capstan_ratio: capstan[i],
                direction: if negative[i] { -1 } else { 1 },
                zero_offset_counts: zero[i],
                torque_constant_nm_per_a: kt[i],
            }),
            dac: DacSpec { bits, full_scale_v: full_scale, amplifier_a_per_v: amplifier },
        };
        let info = PlantInfo::from_calibration(&cal, plant_backend::HARDWARE, plant_clock::FREE, 1_000_000);
        let back = info.calibration().unwrap();
        prop_assert_eq!(back, cal);
        prop_assert_eq!(back.fingerprint(), info.calibration_id);
    }
}

fn unique_prefix(test: &str) -> String {
    format!("t{}-{test}", std::process::id())
}

#[test]
fn a_subscriber_that_comes_later_gets_the_published_info() {
    // This process stands in for the plant, which makes its services.
    steady_ipc::access::declare_serving();
    let names = ServiceNames::new(&unique_prefix("info-history")).unwrap();
    let plant = services::node("plant-info-test").unwrap();
    let publisher = services::publisher(&services::plant_info(&plant, &names).unwrap()).unwrap();
    let first = good();
    publisher.send_copy(first).unwrap();

    let daemon = services::node("plant-info-reader").unwrap();
    let subscriber = services::plant_info_subscriber(&daemon, &names).unwrap();
    // iceoryx2 hands the history over when the publisher updates its connections, as
    // the plant does every period.
    publisher.update_connections().unwrap();
    let got = services::latest_plant_info(&subscriber).unwrap();
    assert_eq!(got, Some(first));
    assert_eq!(got.unwrap().calibration().unwrap(), odd_calibration());
    // Read once: nothing new until the plant publishes again.
    assert_eq!(services::latest_plant_info(&subscriber).unwrap(), None);

    // A new plant's info replaces the old: the reader sees the newest only.
    let second = PlantInfo::from_calibration(
        &Calibration::default(),
        plant_backend::SIMULATION,
        plant_clock::LOCKSTEP,
        1_000_000,
    );
    publisher.send_copy(first).unwrap();
    publisher.send_copy(second).unwrap();
    assert_eq!(
        services::latest_plant_info(&subscriber).unwrap(),
        Some(second)
    );

    // Another late reader gets the newest, not the first.
    let late = services::plant_info_subscriber(&daemon, &names).unwrap();
    assert_eq!(services::latest_plant_info(&late).unwrap(), None, "not yet");
    publisher.update_connections().unwrap();
    assert_eq!(services::latest_plant_info(&late).unwrap(), Some(second));
}
