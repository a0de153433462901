//! The live loop's rule for missed samples (control::stale): hold the last torque, learn
//! nothing, fault only after the timeout; on the closed loop with a 125 g tool.

use crate::common::*;
use nalgebra::Vector3;
use steady_control::Measurement;
use steady_control::stale::{Miss, StaleError, StaleHold};

const PERIOD_NS: i64 = 1_000_000;
const TIMEOUT_NS: i64 = 20 * PERIOD_NS;

fn measurement(lp: &ClosedLoop) -> Measurement {
    let s = *lp.plant.state();
    Measurement {
        qd_rad_per_s: Some(s.qd_rad_per_s),
        ..Measurement::angles(s.q_rad)
    }
}

/// A loop learning 125 g for 3 s, every sample taken through the hold.
fn learning() -> (ClosedLoop, StaleHold, i64) {
    let mut lp = ClosedLoop::new(set_point_config(0.001), 0.125, set_point());
    let mut hold = StaleHold::new(TIMEOUT_NS, PERIOD_NS).unwrap();
    let mut now = 0;
    for _ in 0..3000 {
        now += PERIOD_NS;
        let m = measurement(&lp);
        let out = hold.step(&mut lp.controller, &m, now);
        lp.plant
            .step(PERIOD_S, &out.tau_nm, &Vector3::zeros())
            .unwrap();
    }
    (lp, hold, now)
}

#[test]
fn a_missed_sample_holds_the_last_torque_and_learns_nothing() {
    let (mut lp, mut hold, mut now) = learning();
    let u_before = *lp.controller.learned_force_n();
    assert!(u_before.y.abs() > 0.1, "nothing learned yet: {u_before:?}");
    let m = measurement(&lp);
    let last = hold.step(&mut lp.controller, &m, now + PERIOD_NS).tau_nm;
    now += PERIOD_NS;
    // 19 missed samples: under the 20 ms timeout.
    for k in 1..20 {
        now += PERIOD_NS;
        match hold.miss(now) {
            Miss::Held { tau_nm, silent_ns } => {
                assert_eq!(tau_nm, last, "the held torque changed at miss {k}");
                assert_eq!(silent_ns, k * PERIOD_NS);
            }
            other => panic!("miss {k}: {other:?}"),
        }
        lp.plant.step(PERIOD_S, &last, &Vector3::zeros()).unwrap();
    }
    let u_after_holds = *lp.controller.learned_force_n();
    // The one step taken above learned; the holds did not.
    let mut lp_ref = learning().0;
    let _ = lp_ref.controller.step(&measurement(&lp_ref));
    assert_eq!(u_after_holds, *lp_ref.controller.learned_force_n());
    // A sample after the gap steps again, and the silence clock starts afresh.
    now += PERIOD_NS;
    let m = measurement(&lp);
    hold.step(&mut lp.controller, &m, now);
    assert_eq!(hold.silent_ns(now), 0);
}

#[test]
fn the_fault_is_due_once_no_sample_came_for_the_whole_timeout() {
    let (lp, hold, now) = learning();
    let u = *lp.controller.learned_force_n();
    let at = |k: i64| now + k * PERIOD_NS;
    assert!(matches!(hold.miss(at(19)), Miss::Held { .. }));
    // 19.999 ms: still held; 20 ms: timed out, with the last torque for the ramp.
    assert!(matches!(hold.miss(at(20) - 1), Miss::Held { .. }));
    match hold.miss(at(20)) {
        Miss::TimedOut { silent_ns, tau_nm } => {
            assert_eq!(silent_ns, TIMEOUT_NS);
            assert!(tau_nm.norm() > 0.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(*lp.controller.learned_force_n(), u);
}

#[test]
fn before_the_first_sample_nothing_times_out() {
    let hold = StaleHold::new(TIMEOUT_NS, PERIOD_NS).unwrap();
    match hold.miss(10 * TIMEOUT_NS) {
        Miss::Held { tau_nm, silent_ns } => {
            assert_eq!((tau_nm, silent_ns), (Vector3::zeros(), 0));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_timeout_shorter_than_a_period_is_refused_with_both_values() {
    let e = StaleHold::new(500_000, PERIOD_NS).unwrap_err();
    assert_eq!(
        e,
        StaleError::Timeout {
            timeout_ns: 500_000,
            period_ns: PERIOD_NS
        }
    );
    assert!(e.to_string().contains("500000") && e.to_string().contains("1000000"));
}
