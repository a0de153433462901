//! Physical human-robot interaction (Fig. 1): a hand pushes the tool.

use crate::common::*;
use nalgebra::Vector3;

const PUSH_N: f64 = 0.5;

/// Converged Git hold at the set-point with 125 g.
fn converged() -> ClosedLoop {
    let mut lp = ClosedLoop::new(set_point_config(0.001), 0.125, set_point());
    lp.run(15.0);
    assert!((lp.x_m() - paper_set_point()).norm() < 1e-4);
    lp
}

fn push(lp: &mut ClosedLoop, seconds: f64) -> f64 {
    let f = Vector3::new(PUSH_N, 0.0, 0.0);
    let mut peak = 0.0_f64;
    for _ in 0..(seconds / PERIOD_S) as usize {
        lp.step(&f);
        peak = peak.max((lp.x_m() - paper_set_point()).norm());
    }
    peak
}

#[test]
fn with_phri_off_a_push_is_rejected() {
    let mut lp = converged();
    let peak = push(&mut lp, 1.0);
    // The spring yields F / Km = 13 mm at most.
    assert!(peak < 1.05 * PUSH_N / 38.44, "peak deflection {peak} m");
    assert!(
        peak > 0.5 * PUSH_N / 38.44,
        "the push had no effect: {peak} m"
    );
    lp.run(3.0);
    let back = (lp.x_m() - paper_set_point()).norm();
    assert!(
        back < 5e-4,
        "not back within 0.5 mm of the set-point: {back} m"
    );
}

#[test]
fn with_phri_on_the_tool_follows_the_hand_and_is_held_where_released() {
    let mut lp = converged();
    let u_before = *lp.controller.learned_force_n();
    lp.controller.set_phri_enabled(true);
    push(&mut lp, 1.0);
    let moved = lp.x_m() - paper_set_point();
    // Against damping alone the tip moves at about F / Dm = 40 mm/s.
    assert!(moved.x > 0.025, "moved only {moved:?}");
    // Gravity stays compensated: the tool does not sag while the hand guides it.
    assert!(moved.y.abs() < 1e-3, "sagged {} m while guided", moved.y);
    assert_eq!(
        *lp.controller.learned_force_n(),
        u_before,
        "u is kept, not updated, in pHRI"
    );

    // Let go, then switch pHRI off: the pose at the switch becomes the set-point.
    lp.run(0.5);
    let released = lp.x_m();
    lp.controller.set_phri_enabled(false);
    let mut peak = 0.0_f64;
    let mut outs = Vec::new();
    for _ in 0..1000 {
        outs.push(lp.step(&Vector3::zeros()));
        peak = peak.max((lp.x_m() - released).norm());
    }
    assert!(peak < 5e-4, "jump of {peak} m after switching pHRI off");
    let x_star = lp.controller.hold_point_m().copied().expect("holding x*");
    assert!(
        (x_star - released).norm() < 1e-3,
        "x* = {x_star:?}, released at {released:?}"
    );
    assert!(
        outs.iter()
            .all(|o| o.flags.holding && !o.flags.phri_enabled)
    );
}

#[test]
fn switching_phri_on_and_off_is_bumpless_in_torque() {
    let mut lp = converged();
    let before = lp.step(&Vector3::zeros());
    lp.controller.set_phri_enabled(true);
    let on = lp.step(&Vector3::zeros());
    lp.controller.set_phri_enabled(false);
    let off = lp.step(&Vector3::zeros());
    // At a converged hold the position term is already ~0, so the torque barely moves.
    assert!(
        (on.tau_nm - before.tau_nm).norm() < 1e-4,
        "{:?} -> {:?}",
        before.tau_nm,
        on.tau_nm
    );
    assert!(
        (off.tau_nm - on.tau_nm).norm() < 1e-6,
        "{:?} -> {:?}",
        on.tau_nm,
        off.tau_nm
    );
    assert!(on.error_m.norm() == 0.0, "x_d := x in pHRI");
}
