//! The safety monitor: each limit, with numbers; saturations never exceed their bounds
//! for any input; faults carry the measured value; the paper's runs never trip it.

use crate::common::{ClosedLoop, G, PERIOD_S, paper_set_point};
use nalgebra::Vector3;
use proptest::prelude::*;
use steady_control::safety::{SafetyFault, SafetyLimits, SafetyMonitor};
use steady_control::{
    ConcaveSquare, ControlOutput, ControllerConfig, RefSample, SetPoint, StandardReference,
    StepFlags,
};

const DT: f64 = 0.001;

fn output(tau: [f64; 3]) -> ControlOutput {
    let x = paper_set_point();
    ControlOutput {
        tau_nm: Vector3::from(tau),
        x_m: x,
        desired: RefSample::at_rest(x),
        error_m: Vector3::zeros(),
        learned_force_n: Vector3::new(0.0, 0.25, 0.0),
        qd_rad_per_s: Vector3::zeros(),
        xdot_m_per_s: Vector3::zeros(),
        cartesian_force_n: Vector3::new(0.0, 0.25, 0.0),
        singularity_measure: 0.5,
        flags: StepFlags::default(),
    }
}

fn monitor() -> SafetyMonitor {
    SafetyMonitor::new(SafetyLimits::default()).unwrap()
}

#[test]
fn the_torque_rate_and_the_peak_are_saturations_not_faults() {
    let mut m = monitor();
    let mut last = 0.0;
    let mut cycles_to_peak = 0;
    for k in 1..=40 {
        let v = m.check(&output([5.0, 0.0, 0.0]), DT);
        assert_eq!(v.fault, None);
        // 100 N m/s: at most 0.1 N m per 1 ms cycle, and never past the 1.72 N m peak.
        assert!(
            v.tau_nm.x - last <= 0.1 + 1e-12,
            "cycle {k}: {} -> {}",
            last,
            v.tau_nm.x
        );
        assert!(v.tau_nm.x <= 1.72);
        assert!(v.saturated);
        if v.tau_nm.x == 1.72 && cycles_to_peak == 0 {
            cycles_to_peak = k;
        }
        last = v.tau_nm.x;
    }
    assert_eq!(
        cycles_to_peak, 18,
        "0.1 N m per cycle reaches 1.72 N m on the 18th"
    );
    // Back down is rate-limited too.
    let v = m.check(&output([0.0, 0.0, 0.0]), DT);
    assert!((v.tau_nm.x - 1.62).abs() < 1e-12);
}

/// A joint above its continuous torque is not the monitor's fault: the motor's heat
/// decides (`thermal`, `faults.rs`).
#[test]
fn a_joint_above_its_continuous_torque_is_left_to_the_motors_heat() {
    let mut m = monitor();
    for _ in 0..10_000 {
        assert_eq!(m.check(&output([0.0, 0.5, 0.0]), DT).fault, None);
    }
}

#[test]
fn each_violation_is_a_fault_that_names_its_value() {
    type Case = (fn(&mut ControlOutput), &'static str);
    let cases: [Case; 6] = [
        (|o| o.x_m.z = 0.2, "z = 200.0 mm outside the workspace box"),
        (|o| o.x_m.y = -0.12, "y = -120.0 mm outside"),
        (
            |o| o.xdot_m_per_s = Vector3::new(0.0, 1.2, 0.0),
            "speed 1.200 m/s",
        ),
        (
            |o| o.cartesian_force_n = Vector3::new(9.0, 0.0, 0.0),
            "force 9.00 N",
        ),
        (
            |o| o.learned_force_n = Vector3::new(0.0, 6.5, 0.0),
            "learned force 6.50 N",
        ),
        (|o| o.tau_nm.y = f64::NAN, "not finite"),
    ];
    for (make, text) in cases {
        let mut m = monitor();
        let first = m.check(&output([0.05, 0.05, 0.05]), DT);
        let mut bad = output([0.05, 0.05, 0.05]);
        make(&mut bad);
        let v = m.check(&bad, DT);
        let fault = v.fault.unwrap_or_else(|| panic!("'{text}' did not fault"));
        assert!(fault.to_string().contains(text), "'{fault}' lacks '{text}'");
        assert!(
            fault.to_string().len() < 120,
            "does not fit a Reason: {fault}"
        );
        // The torque handed back on a fault is the last one sent, for the ramp.
        assert_eq!(v.tau_nm, first.tau_nm);
    }
}

#[test]
fn bad_limits_are_refused_with_their_name() {
    let bad = [
        (
            SafetyLimits {
                thermal: steady_control::thermal::MotorThermal {
                    housing_time_constant_s: 0.0,
                    ..Default::default()
                },
                ..SafetyLimits::default()
            },
            "housing_time_constant_s = 0",
        ),
        (
            SafetyLimits {
                force_max_n: f64::NAN,
                ..SafetyLimits::default()
            },
            "force_max_n = NaN",
        ),
        (
            SafetyLimits {
                workspace_min_m: Vector3::new(0.2, -0.1, -0.1),
                ..SafetyLimits::default()
            },
            "workspace_max_m",
        ),
    ];
    for (limits, text) in bad {
        let e = SafetyMonitor::new(limits).unwrap_err().to_string();
        assert!(e.contains(text), "'{e}' lacks '{text}'");
    }
}

proptest! {
    /// Whatever the controller asks, what leaves the monitor is within the peak, within
    /// the rate of the previous cycle, finite, or a fault.
    #[test]
    fn saturations_hold_for_any_request(
        taus in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 1..200),
    ) {
        let mut m = monitor();
        let limits = SafetyLimits::default();
        let mut last = Vector3::zeros();
        for tau in taus {
            let v = m.check(&output(tau), DT);
            if v.fault.is_some() {
                prop_assert_eq!(v.tau_nm, last);
                break;
            }
            for j in 0..3 {
                prop_assert!(v.tau_nm[j].abs() <= limits.torque.peak_nm[j]);
                prop_assert!((v.tau_nm[j] - last[j]).abs() <= 0.1 + 1e-12);
            }
            last = v.tau_nm;
        }
    }

    /// A NaN or an infinity in any field the monitor reads is a fault, never a torque.
    #[test]
    fn any_non_finite_field_is_a_fault(field in 0usize..15, bad in prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY])) {
        let mut o = output([0.05, 0.05, 0.05]);
        let (vector, i) = (field / 3, field % 3);
        match vector {
            0 => o.tau_nm[i] = bad,
            1 => o.x_m[i] = bad,
            2 => o.xdot_m_per_s[i] = bad,
            3 => o.cartesian_force_n[i] = bad,
            _ => o.learned_force_n[i] = bad,
        }
        prop_assert_eq!(monitor().check(&o, DT).fault, Some(SafetyFault::NonFinite));
    }
}

/// The paper's runs stay inside every limit: learning 125 g at a set-point and tracking
/// the concave square, through encoder counts, never fault and never saturate after the
/// first 50 ms.
#[test]
fn the_papers_runs_never_trip_the_monitor() {
    let config = ControllerConfig::table_i_simulation(PERIOD_S).unwrap();
    for (name, reference, seconds) in [
        (
            "set-point, 125 g",
            StandardReference::SetPoint(SetPoint(paper_set_point())),
            20.0,
        ),
        (
            "concave square, 125 g",
            StandardReference::ConcaveSquare(ConcaveSquare::paper()),
            15.0,
        ),
    ] {
        let mut lp = ClosedLoop::new(config, 0.125, reference);
        lp.encoder = Some(steady_model::Calibration::default());
        let mut m = monitor();
        let cycles = (seconds / PERIOD_S) as usize;
        let mut saturated_after_start = 0;
        for k in 0..cycles {
            let out = lp.step(&Vector3::zeros());
            let v = m.check(&out, PERIOD_S);
            assert_eq!(v.fault, None, "{name}: fault at cycle {k}: {:?}", v.fault);
            if v.saturated && k >= 50 {
                saturated_after_start += 1;
            }
        }
        assert_eq!(saturated_after_start, 0, "{name}");
        let u_y = lp.controller.learned_force_n().y;
        assert!(
            (u_y - 0.125 * G).abs() < 0.05 * 0.125 * G,
            "{name}: u_y {u_y}"
        );
    }
}
