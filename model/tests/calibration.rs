use nalgebra::Vector3;
use steady_model::validate::InvalidValue;
use steady_model::{Calibration, JointLimits, ModelError};

#[test]
fn encoder_round_trip_is_within_half_a_count() {
    let cal = Calibration::default();
    let res = cal.encoder_resolution_rad();
    // 4096 counts per motor turn times the capstan ratio.
    assert!((res.x - std::f64::consts::TAU / (4096.0 * 13.3)).abs() < 1e-15);
    for i in -500..=500 {
        let q = Vector3::new(i as f64 * 1.3e-3, i as f64 * -2.1e-3, i as f64 * 0.7e-3);
        let back = cal.angle_from_counts(&cal.counts_from_angle(&q));
        for j in 0..3 {
            assert!(
                (back[j] - q[j]).abs() <= 0.5 * res[j] + 1e-15,
                "joint {j}: {} vs {}",
                back[j],
                q[j]
            );
        }
    }
}

#[test]
fn encoder_direction_and_offset_apply() {
    let mut cal = Calibration::default();
    cal.joints[1].zero_offset_counts = 1000;
    let counts = cal.counts_from_angle(&Vector3::new(0.01, 0.01, 0.0));
    assert!(counts[0] > 0, "joint 1 counts up");
    assert!(
        counts[1] < 1000,
        "joint 2 has direction -1, counts {}",
        counts[1]
    );
}

#[test]
fn dac_round_trip_and_saturation() {
    let cal = Calibration::default();
    let res = cal.dac_resolution_nm();
    let full = cal.dac_full_scale_nm();
    // 5.5 A at full scale through 13.3 x 23.4 mN m/A: the motor's stall torque, ~1.71 N m.
    assert!(
        (full.x - 5.5 * 13.3 * 0.0234).abs() < 1e-9,
        "full scale {}",
        full.x
    );
    let tau = Vector3::new(0.123, -0.456, 0.0789);
    let codes = cal.dac_from_torque(&tau);
    assert_eq!(codes.saturated, [false; 3]);
    let back = cal.torque_from_dac(&codes.codes);
    for j in 0..3 {
        assert!((back[j] - tau[j]).abs() <= 0.5 * res[j] + 1e-15);
    }
    let big = cal.dac_from_torque(&Vector3::new(5.0, -5.0, f64::NAN));
    assert_eq!(big.saturated, [true, true, true]);
    assert_eq!(
        big.codes,
        [32767, 32767, 0],
        "joint 2 flips sign through direction -1"
    );
    let clipped = cal.torque_from_dac(&[i32::MAX, i32::MIN, 0]);
    assert!((clipped.x - full.x).abs() < 1e-12 && (clipped.y - full.y).abs() < 1e-12);
}

#[test]
fn calibration_validation_names_the_bad_value() {
    let mut cal = Calibration::default();
    cal.joints[2].direction = 0;
    let err = cal.validate().unwrap_err();
    assert!(matches!(
        err,
        ModelError::Invalid(InvalidValue::OutOfRange {
            name: "direction",
            ..
        })
    ));
    assert!(err.to_string().contains("+1 or -1"), "{err}");
    let mut cal = Calibration::default();
    cal.joints[0].capstan_ratio = -2.0;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "capstan_ratio = -2 must be greater than zero"
    );
    let mut cal = Calibration::default();
    cal.dac.bits = 64;
    assert!(cal.validate().is_err());
}

#[test]
fn joint_limits_include_home_and_exclude_the_coupling_extremes() {
    let limits = JointLimits::default();
    assert!(limits.contains(&Vector3::zeros()));
    let deg = std::f64::consts::PI / 180.0;
    assert!(
        !limits.contains(&Vector3::new(0.0, 70.0 * deg, 0.0)),
        "q2 - q3 = 70 deg > 65"
    );
    assert!(
        !limits.contains(&Vector3::new(0.0, 0.0, 60.0 * deg)),
        "q3 - q2 = 60 deg > 55"
    );
    assert!(!limits.contains(&Vector3::new(95.0 * deg, 0.0, 0.0)));
    assert!(!limits.contains(&Vector3::new(f64::NAN, 0.0, 0.0)));
}

#[test]
fn joint_limit_violations_read_in_degrees() {
    let limits = JointLimits::default();
    let deg = std::f64::consts::PI / 180.0;
    let v = limits
        .violation(&Vector3::new(100.0 * deg, 0.0, 0.0))
        .unwrap();
    assert_eq!(v.to_string(), "q1 = 100.0 deg is outside [-90, 90] deg");
    let v = limits
        .violation(&Vector3::new(0.0, 70.0 * deg, 0.0))
        .unwrap();
    assert_eq!(v.to_string(), "q2 - q3 = 70.0 deg is outside [-55, 65] deg");
}
