use nalgebra::Vector3;
use steady_model::validate::InvalidValue;
use steady_model::{Calibration, CalibrationError, DacSpec, JointLimits};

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
fn calibration_validation_names_the_joint_the_field_and_the_value() {
    let mut cal = Calibration::default();
    cal.joints[2].direction = 0;
    let err = cal.validate().unwrap_err();
    assert!(matches!(
        err,
        CalibrationError::Joint {
            joint: 3,
            source: InvalidValue::OutOfRange {
                name: "direction",
                ..
            }
        }
    ));
    assert_eq!(
        err.to_string(),
        "calibration of joint 3: direction = 0 is out of range: must be +1 or -1"
    );
    let mut cal = Calibration::default();
    cal.joints[0].capstan_ratio = -2.0;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "calibration of joint 1: capstan_ratio = -2 must be greater than zero"
    );
    let mut cal = Calibration::default();
    cal.dac.bits = 64;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "calibration: dac_bits = 64 is out of range: must be between 2 and 32"
    );
    let mut cal = Calibration::default();
    cal.dac.amplifier_a_per_v = f64::NAN;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "calibration: amplifier_a_per_v = NaN is not a finite number"
    );
    let mut cal = Calibration::default();
    cal.joints[1].zero_offset_counts = i64::MIN;
    assert!(
        cal.validate()
            .unwrap_err()
            .to_string()
            .contains("joint 2: zero_offset_counts = -9223372036854776000 is out of range"),
        "{:?}",
        cal.validate()
    );
    // Each factor finite, their product not: the resolution is refused.
    let mut cal = Calibration::default();
    cal.joints[0].counts_per_motor_rev = 1e300;
    cal.joints[0].capstan_ratio = 1e300;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "calibration of joint 1: encoder_resolution_rad = 0 must be greater than zero"
    );
    let mut cal = Calibration::default();
    cal.joints[2].torque_constant_nm_per_a = 1e308;
    cal.dac.amplifier_a_per_v = 1e308;
    assert_eq!(
        cal.validate().unwrap_err().to_string(),
        "calibration of joint 3: dac_resolution_nm = inf is not a finite number"
    );
    Calibration::default().validate().unwrap();
}

#[test]
fn conversions_never_panic_on_extreme_values() {
    let mut cal = Calibration::default();
    cal.joints[0].zero_offset_counts = i64::MAX;
    cal.joints[1].zero_offset_counts = i64::MIN;
    // Joint 2 counts backwards: +1e300 rad is -inf counts.
    let counts = cal.counts_from_angle(&Vector3::new(1e300, 1e300, f64::NAN));
    assert_eq!(counts, [i64::MAX, i64::MIN, 0]);
    let q = cal.angle_from_counts(&[i64::MIN, i64::MAX, i64::MAX]);
    assert!(q.iter().all(|x| x.is_finite()), "{q}");
    // An invalid DAC width is refused by validate and never a shift overflow here.
    cal.dac.bits = 0;
    assert!(cal.validate().is_err());
    let _ = cal.dac_from_torque(&Vector3::new(1.0, 2.0, 3.0));
    cal.dac.bits = u32::MAX;
    let _ = cal.torque_from_dac(&[i32::MAX, i32::MIN, 0]);
}

#[test]
fn dac_volts_are_codes_over_full_scale_clipped() {
    let dac = DacSpec::default();
    assert_eq!(dac.max_code(), 32767);
    assert_eq!(dac.volts_from_code(32767), 10.0);
    assert_eq!(dac.volts_from_code(-40_000), -10.0);
    assert_eq!(dac.volts_from_code(0), 0.0);
    assert!((dac.volts_from_code(16384) - 16384.0 * 10.0 / 32767.0).abs() < 1e-15);
    assert_eq!(Calibration::default().dac_max_code(), 32767);
}

/// Every field of the calibration, changed one at a time.
fn each_field_changed() -> Vec<(&'static str, Calibration)> {
    let base = Calibration::default();
    let mut out = Vec::new();
    let mut push = |name, f: &dyn Fn(&mut Calibration)| {
        let mut c = base;
        f(&mut c);
        out.push((name, c));
    };
    for j in 0..3 {
        push("counts_per_motor_rev", &|c| {
            c.joints[j].counts_per_motor_rev = 2048.0
        });
        push("capstan_ratio", &|c| {
            c.joints[j].capstan_ratio = f64::from_bits(c.joints[j].capstan_ratio.to_bits() + 1)
        });
        push("direction", &|c| c.joints[j].direction *= -1);
        push("zero_offset_counts", &|c| {
            c.joints[j].zero_offset_counts = 1
        });
        push("torque_constant_nm_per_a", &|c| {
            c.joints[j].torque_constant_nm_per_a = 0.0235
        });
    }
    push("dac.bits", &|c| c.dac.bits = 12);
    push("dac.full_scale_v", &|c| c.dac.full_scale_v = 5.0);
    push("dac.amplifier_a_per_v", &|c| c.dac.amplifier_a_per_v = 0.5);
    out
}

#[test]
fn the_fingerprint_changes_with_every_field_and_only_with_them() {
    let base = Calibration::default();
    assert_eq!(base.fingerprint(), Calibration::default().fingerprint());
    let copy = base;
    assert_eq!(copy.fingerprint(), base.fingerprint());
    let changed = each_field_changed();
    assert_eq!(changed.len(), 18, "one per hashed word");
    let mut seen = vec![base.fingerprint()];
    for (name, c) in &changed {
        assert_ne!(c, &base, "{name}");
        let f = c.fingerprint();
        assert!(!seen.contains(&f), "{name}: fingerprint {f:#x} not new");
        seen.push(f);
        // Changed back, the fingerprint is the base's again.
        let mut back = *c;
        back.joints = base.joints;
        back.dac = base.dac;
        assert_eq!(back.fingerprint(), base.fingerprint(), "{name}");
    }
    // The same field on another joint is another fingerprint: position counts.
    let mut a = base;
    a.joints[1].capstan_ratio = 13.3;
    a.joints[0].capstan_ratio = 11.2;
    assert_ne!(a.fingerprint(), base.fingerprint());
}

#[test]
fn the_fingerprint_is_fnv1a_of_the_documented_words() {
    // The definition written out independently: a reader in another language checks
    // its own implementation against this value.
    let c = Calibration::default();
    let mut h: u64 = 0xcbf29ce484222325;
    let mut word = |w: u64| {
        for b in w.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for j in &c.joints {
        word(j.counts_per_motor_rev.to_bits());
        word(j.capstan_ratio.to_bits());
        word(j.direction as i64 as u64);
        word(j.zero_offset_counts as u64);
        word(j.torque_constant_nm_per_a.to_bits());
    }
    word(c.dac.bits as u64);
    word(c.dac.full_scale_v.to_bits());
    word(c.dac.amplifier_a_per_v.to_bits());
    assert_eq!(c.fingerprint(), h);
    assert_eq!(
        c.fingerprint(),
        DEFAULT_FINGERPRINT,
        "Calibration::default() changed, or the fingerprint's definition did"
    );
}

/// `Calibration::default().fingerprint()`, pinned: docs/ipc.md quotes it.
const DEFAULT_FINGERPRINT: u64 = 0xcce3_d42a_e4df_1e70;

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
