//! The control cycle's transitions, with numbers: what each input does to the mode, the
//! torque and the replies.

use crate::common::cycle_rig::*;
use nalgebra::Vector3;
use steady_control::cycle::*;
use steady_control::{SetPoint, StandardReference};
use steady_model::{Calibration, PhantomModel};

const TIMEOUT_NS: i64 = 40_000_000;

fn config(lockstep: bool) -> CycleConfig {
    CycleConfig {
        stale_timeout_ns: TIMEOUT_NS,
        ..cycle_config(lockstep)
    }
}

#[test]
fn the_first_sample_starts_the_loop_and_it_holds_after_the_start_up() {
    let mut r = CycleRig::new(config(true));
    assert_eq!(r.step(None, None).mode, Mode::Waiting);
    assert_eq!(r.run(1).mode, Mode::Starting);
    // t1 = 2 s of start-up interpolation.
    assert_eq!(r.run(1990).mode, Mode::Starting);
    assert_eq!(r.run(20).mode, Mode::Holding);
}

#[test]
fn silence_holds_the_torque_then_latches_the_stale_fault_at_the_timeout() {
    let mut r = CycleRig::new(config(true));
    let running = r.run(3000);
    let tau = running.record.tau_nm;
    // 39 silent cycles: 39 ms since the last sample, under the 40 ms timeout.
    for _ in 0..39 {
        let o = r.step(None, None);
        assert_ne!(o.mode, Mode::Fault);
        assert!(o.record.stale);
        assert_eq!(o.record.tau_nm, tau, "a held cycle keeps the torque");
    }
    let o = r.step(None, None);
    assert_eq!(o.mode, Mode::Fault);
    assert_eq!(o.record.fault_bits, fault_bits::STALE_SAMPLES);
    let Some(Fault::Stale { silent_ns, .. }) = r.cycle.status().fault else {
        panic!("{:?}", r.cycle.status().fault)
    };
    assert_eq!(silent_ns, TIMEOUT_NS);
}

#[test]
fn a_fault_ramps_the_torque_out_linearly_and_refuses_everything_but_a_reset() {
    let mut r = CycleRig::new(config(true));
    r.run(3000);
    let good = r.run(1).actuation.unwrap().tau_nm;
    // A new plant process: its seq starts again.
    r.seq = 0;
    let o = r.run(1);
    assert_eq!(o.mode, Mode::Fault);
    assert_eq!(o.record.fault_bits, fault_bits::PLANT_RESTARTED);
    assert!((o.actuation.unwrap().tau_nm - good * (1.0 - 1.0 / 200.0)).norm() < 1e-12);
    let o = r.run(99);
    assert!((o.actuation.unwrap().tau_nm - good * 0.5).norm() < 1e-12);
    assert_eq!(r.command(Command::PhriOn), Some(Err(Refusal::FaultLatched)));
    let o = r.run(99);
    assert_eq!(o.actuation.unwrap().tau_nm, Vector3::zeros());
    assert_eq!(o.actuation.unwrap().dac_codes, [0; 3]);
    assert_eq!(r.command(Command::ResetFault), Some(Ok(())));
    assert_eq!(r.cycle.status().mode, Mode::Starting);
    assert_eq!(r.cycle.status().fault_bits, 0);
    assert_eq!(r.command(Command::ResetFault), Some(Err(Refusal::NoFault)));
}

#[test]
fn a_plant_on_the_other_clock_faults_on_its_first_sample() {
    let mut r = CycleRig::new(config(false));
    let o = r.run(1);
    assert_eq!(o.mode, Mode::Fault);
    assert_eq!(o.record.fault_bits, fault_bits::PLANT_PERIOD);
    assert_eq!(
        r.cycle.status().fault,
        Some(Fault::PlantClock {
            plant_lockstep: true
        })
    );
}

#[test]
fn samples_in_another_calibration_are_not_read() {
    let mut r = CycleRig::new(config(true));
    let mut s = r.sample();
    s.calibration_id = 8;
    // Before a plant is adopted: ignored, the loop keeps waiting.
    let o = r.step(Some(s), None);
    assert_eq!(o.mode, Mode::Waiting);
    assert!(o.actuation.is_none());
    r.run(100);
    // While driving: a fault.
    let mut s = r.sample();
    s.calibration_id = 8;
    let o = r.step(Some(s), None);
    assert_eq!(o.record.fault_bits, fault_bits::CALIBRATION);
    assert_eq!(r.cycle.status().foreign_samples, 2);
    assert_eq!(r.cycle.status().foreign_calibration_id, Some(8));
    // A calibration is taken only while the arm is not driven.
    assert_eq!(
        r.cycle.offer_calibration(8, Calibration::default()),
        Offer::Adopted
    );
    assert_eq!(r.cycle.calibration().1, 8);
    assert_eq!(r.cycle.status().foreign_calibration_id, None);
}

#[test]
fn a_running_loop_keeps_its_calibration_and_a_pinned_one_refuses_others() {
    let mut r = CycleRig::new(config(true));
    r.run(10);
    assert_eq!(
        r.cycle.offer_calibration(9, Calibration::default()),
        Offer::Driving
    );
    assert_eq!(r.cycle.calibration().1, 7);
    let mut cfg = config(true);
    cfg.pinned_calibration_id = Some(7);
    let mut pinned = ControlCycle::new(cfg).unwrap();
    assert_eq!(
        pinned.offer_calibration(9, Calibration::default()),
        Offer::NotPinned
    );
    assert_eq!(
        pinned.offer_calibration(7, Calibration::default()),
        Offer::Adopted
    );
}

#[test]
fn a_gain_change_is_merged_with_the_running_values_and_checked_against_the_limits() {
    let mut cfg = config(true);
    // A configured learning bound other than the default 5 N.
    cfg.controller.git = cfg.controller.git.with_bound_n(Some(2.0)).unwrap();
    let mut r = CycleRig::new(cfg);
    r.run(10);
    let change = |km: Option<f64>, eta: Option<f64>| {
        Command::SetGains(GainsChange {
            stiffness_n_per_m: km,
            eta,
            ..GainsChange::default()
        })
    };
    assert_eq!(r.command(change(Some(100.0), None)), Some(Ok(())));
    let cfg = *r.cycle.controller().config();
    assert_eq!(cfg.gains.stiffness_n_per_m().x, 100.0);
    assert_eq!(cfg.gains.damping_n_s_per_m().x, 12.40, "damping unchanged");
    assert_eq!(cfg.git.eta(), 0.001, "eta unchanged");
    assert_eq!(
        cfg.git.bound_n(),
        Some(2.0),
        "the learning bound is the configured one"
    );
    let refused = r.command(change(Some(501.0), None)).unwrap().unwrap_err();
    assert_eq!(
        refused.to_string(),
        "stiffness_n_per_m = 501 is above its limit limits.max_stiffness_n_per_m = 500"
    );
    assert_eq!(
        r.cycle.controller().config().gains.stiffness_n_per_m().x,
        100.0
    );
}

#[test]
fn a_learned_force_larger_than_the_learning_bound_is_refused() {
    let mut cfg = config(true);
    cfg.controller.git = cfg.controller.git.with_bound_n(Some(2.0)).unwrap();
    let mut r = CycleRig::new(cfg);
    r.run(10);
    // Learning off, so u stays what was loaded.
    assert_eq!(r.command(Command::LearnOff), Some(Ok(())));
    let load = |y: f64| Command::LearnLoad(Vector3::new(0.0, y, 0.0));
    assert_eq!(r.command(load(1.9)), Some(Ok(())));
    let e = r.command(load(2.1)).unwrap().unwrap_err();
    assert_eq!(
        e.to_string(),
        "|learned_force_n| = 2.1 is above its limit learning.bound_n = 2"
    );
    assert!((r.cycle.controller().learned_force_n().y - 1.9).abs() < 1e-12);
}

#[test]
fn moving_the_set_point_is_refused_while_phri_is_on() {
    // pHRI starts only from a settled hold: here the arm's own pose (the counts stay 0),
    // after the 2 s start-up and 0.5 s of holding it.
    let mut cfg = config(true);
    let x0 = PhantomModel::default().forward_kinematics(&Vector3::zeros());
    cfg.reference = StandardReference::SetPoint(SetPoint(x0));
    let mut r = CycleRig::new(cfg);
    r.run(2600);
    assert_eq!(r.command(Command::PhriOn), Some(Ok(())));
    assert_eq!(r.run(1).mode, Mode::Interaction);
    let e = r.command(Command::SetPoint {
        target_m: Vector3::new(0.02, 0.02, 0.0),
        over_s: None,
    });
    assert_eq!(
        e,
        Some(Err(Refusal::PhriOn {
            command: "moving the set-point"
        }))
    );
    assert_eq!(r.command(Command::PhriOff), Some(Ok(())));
    assert_eq!(
        r.command(Command::PhriOff),
        Some(Err(Refusal::PhriAlreadyOff))
    );
}

#[test]
fn a_stop_ramps_out_and_ends_on_a_last_zero_command() {
    let mut r = CycleRig::new(config(true));
    r.run(3000);
    let mut finished_at = None;
    for i in 0..300 {
        let s = r.sample();
        r.now_ns += PERIOD_NS;
        let o = r.cycle.step(&CycleInput {
            now_ns: r.now_ns,
            sample: Some(s),
            command: None,
            stop: true,
        });
        assert_eq!(o.mode, Mode::ShuttingDown);
        if o.finished {
            let a = o.actuation.unwrap();
            assert!(a.last);
            assert_eq!(a.dac_codes, [0; 3]);
            finished_at = Some(i);
            break;
        }
    }
    // A stop ramps over STOP_RAMP_S (50 cycles), not the 200-cycle fault ramp: the 50th
    // sends zero (control/tests/stop.rs has the other cases).
    assert_eq!(finished_at, Some(49));
}

#[test]
fn a_lockstep_loop_resends_its_last_command_on_a_missed_sample() {
    let mut r = CycleRig::new(config(true));
    let sent = r.run(5).actuation.unwrap();
    let o = r.step(None, None);
    assert_eq!(o.actuation.unwrap().answers_seq, sent.answers_seq);
    assert_eq!(o.actuation.unwrap().dac_codes, sent.dac_codes);
    let mut free = CycleRig::new(config(false));
    let mut s = free.sample();
    s.flags.lockstep = false;
    free.step(Some(s), None);
    assert!(
        free.step(None, None).actuation.is_none(),
        "a free loop sends nothing"
    );
}

/// The arm's own pose as the set-point, held and settled: pHRI may start.
fn settled_at_rest() -> CycleRig {
    let mut cfg = config(true);
    let x0 = PhantomModel::default().forward_kinematics(&Vector3::zeros());
    cfg.reference = StandardReference::SetPoint(SetPoint(x0));
    let mut r = CycleRig::new(cfg);
    r.run(2600);
    r
}

// `hold` during pHRI answered "holding the current pose" and left
// pHRI on. pHRI off is the hold; a hold under the user's hand is refused with that reason.
#[test]
fn hold_during_phri_is_refused_with_its_reason_and_phri_stays_as_it_was() {
    let mut r = settled_at_rest();
    assert_eq!(r.command(Command::PhriOn), Some(Ok(())));
    assert_eq!(r.run(1).mode, Mode::Interaction);
    let refused = r.command(Command::Hold).unwrap().unwrap_err();
    assert_eq!(refused.code(), 14);
    assert_eq!(
        refused.to_string(),
        "pHRI is on: switch it off before holding (pHRI off holds the tool where the hand let go)"
    );
    assert_eq!(r.run(1).mode, Mode::Interaction, "nothing changed");
    assert!(r.cycle.controller().phri_enabled());
    assert_eq!(r.command(Command::PhriOff), Some(Ok(())));
    assert_eq!(r.command(Command::Hold), Some(Ok(())));
    assert_eq!(r.run(1).mode, Mode::Holding);
}

// `learn load` of 5 N during pHRI was accepted and the tool rose out
// of the box. With pHRI on, the learned force alone carries the tool: it is not changed.
#[test]
fn changing_the_learned_force_during_phri_is_refused_and_changes_nothing() {
    let mut r = settled_at_rest();
    assert_eq!(r.command(Command::PhriOn), Some(Ok(())));
    let before = *r.cycle.controller().learned_force_n();
    for command in [
        Command::LearnLoad(Vector3::new(0.0, 5.0, 0.0)),
        Command::LearnLoad(Vector3::new(0.0, 0.1, 0.0)),
        Command::LearnReset,
    ] {
        assert_eq!(
            r.command(command),
            Some(Err(Refusal::PhriOn {
                command: "changing the learned force"
            })),
            "{command:?}"
        );
    }
    assert_eq!(*r.cycle.controller().learned_force_n(), before);
    assert_eq!(r.run(1).mode, Mode::Interaction);
}

// In a hold a loaded force had no step limit (5 N is a 130 mm step
// at 38.44 N/m) while a set-point step of that size is refused. Both are now bounded alike.
#[test]
fn a_learned_force_change_in_a_hold_is_bounded_as_a_set_point_step_of_that_force_is() {
    let mut r = settled_at_rest();
    assert_eq!(r.command(Command::LearnOff), Some(Ok(())));
    let start = *r.cycle.controller().learned_force_n();
    let load = |u_y: f64| Command::LearnLoad(Vector3::new(0.0, u_y, 0.0));
    let refused = r.command(load(start.y + 5.0)).unwrap().unwrap_err();
    assert_eq!(refused.code(), 21);
    assert!(
        refused
            .to_string()
            .starts_with("learned force change 5.00 N = a 130.1 mm set-point step"),
        "{refused}"
    );
    assert!(refused.to_string().len() <= 120, "fits a reply: {refused}");
    assert_eq!(*r.cycle.controller().learned_force_n(), start, "unchanged");
    // A set-point step of that size is refused by the same rule.
    let x0 = PhantomModel::default().forward_kinematics(&Vector3::zeros());
    let step = r.command(Command::SetPoint {
        target_m: x0 + Vector3::new(5.0 / 38.44, 0.0, 0.0),
        over_s: None,
    });
    assert!(
        matches!(step, Some(Err(Refusal::Unsafe(Unsafe::Motion { .. })))),
        "{step:?}"
    );
    // A tool's force loaded from zero, as `learn load` is used: 1.2 N (125 g) is taken.
    assert_eq!(r.command(load(start.y + 1.2)), Some(Ok(())));
    assert!((r.cycle.controller().learned_force_n().y - start.y - 1.2).abs() < 1e-12);
    // A reset is a change of the force too: from 1.2 N it is a 31 mm step, taken.
    assert_eq!(r.command(Command::LearnReset), Some(Ok(())));
}
