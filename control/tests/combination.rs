//! Values that are each in range but together would fault the arm, or hold it badly, are
//! refused by the cycle with code 21 and a reason naming them; the
//! paper's Table I stays accepted.

use crate::common::cycle_rig::*;
use nalgebra::Vector3;
use steady_control::ConcaveSquare;
use steady_control::cycle::*;
use steady_control::safety::SafetyLimits;

/// Refusal::code of an unsafe combination (ipc-types result_code::UNSAFE_COMBINATION).
const UNSAFE: u32 = 21;

fn config() -> CycleConfig {
    cycle_config(true)
}

/// The cycle running at q = 0, a command at a time.
struct Rig(CycleRig);

impl Rig {
    fn new(cfg: CycleConfig) -> Self {
        let mut rig = Self(CycleRig::new(cfg));
        let _ = rig.command(Command::Status);
        rig
    }

    fn command(&mut self, command: Command) -> Result<(), Refusal> {
        self.0.command(command).unwrap()
    }

    fn gains(&self) -> (f64, f64, f64, f64, f64) {
        let c = self.0.cycle.controller().config();
        (
            c.gains.stiffness_n_per_m().x,
            c.gains.damping_n_s_per_m().x,
            c.git.eta(),
            c.git.gamma(),
            c.git.t_it_s(),
        )
    }
}

fn set(km: Option<f64>, dm: Option<f64>, eta: Option<f64>, gamma: Option<f64>) -> Command {
    Command::SetGains(GainsChange {
        stiffness_n_per_m: km,
        damping_n_s_per_m: dm,
        eta,
        gamma,
        t_it_s: None,
    })
}

/// What a reply carries of the reason (ipc-types REASON_BYTES).
const REASON_BYTES: usize = 120;

/// The refusal's code and sentence; panics if the command was accepted.
fn refused(r: Result<(), Refusal>, what: &str) -> (u32, String) {
    match r {
        Ok(()) => panic!("{what} was accepted"),
        Err(e) => {
            let reason = e.to_string();
            assert!(
                reason.len() <= REASON_BYTES,
                "{what}: the reason does not fit a reply: {reason}"
            );
            (e.code(), reason)
        }
    }
}

#[test]
fn gains_that_fault_the_arm_or_do_not_hold_it_are_refused_and_change_nothing() {
    let mut rig = Rig::new(config());
    let before = rig.gains();
    for (command, what, needles) in [
        // A 1 090 N force fault when it ran: gamma multiplies Km in the feedback.
        (
            set(None, None, None, Some(1e6)),
            "gamma = 1e6",
            &[
                "gamma = 1000000",
                "3.844e7 N/m",
                "max_stiffness_n_per_m = 500",
            ][..],
        ),
        (
            set(None, None, Some(10.0), None),
            "eta = 10",
            &["eta = 10", "learning diverges", ">= 1"][..],
        ),
        // The speed fault: a spring with no damper.
        (
            set(Some(500.0), Some(0.001), None, None),
            "km = 500, dm = 0.001",
            &["km = 500", "dm = 0.001"][..],
        ),
        // "Holding" 40 mm away: no spring at all.
        (
            set(Some(1e-300), None, None, None),
            "km = 1e-300",
            &["km = 1e-300", "certificate", "alpha"][..],
        ),
    ] {
        let (code, reason) = refused(rig.command(command), what);
        assert_eq!(code, UNSAFE, "{what}: {reason}");
        for n in needles {
            assert!(reason.contains(n), "{what}: '{reason}' lacks '{n}'");
        }
        assert_eq!(rig.gains(), before, "{what}: a refusal changes nothing");
    }
    // The reason for km = 500, dm = 0.001 says which property fails, with its number.
    let (_, reason) = refused(rig.command(set(Some(500.0), Some(0.001), None, None)), "");
    assert!(
        reason.contains("unstable") || reason.contains("under-damped"),
        "{reason}"
    );
}

#[test]
fn table_i_stays_accepted_and_eta_is_held_to_the_heaviest_payload() {
    let mut rig = Rig::new(config());
    // Simulations (with the paper's eta = 0.001 and 0.005), experiments, experiments
    // with increased stiffness (eta = 0.001 in both experiment columns).
    for (km, dm, eta) in [
        (38.44, 12.40, 0.001),
        (38.44, 12.40, 0.005),
        (7.29, 5.40, 0.001),
        (200.0, 2.0, 0.001),
        (38.44, 12.40, 0.001),
    ] {
        rig.command(set(Some(km), Some(dm), Some(eta), Some(1.0)))
            .unwrap_or_else(|e| panic!("km = {km}, dm = {dm}, eta = {eta}: {e}"));
        assert_eq!(rig.gains(), (km, dm, eta, 1.0, 0.001));
    }
    // The unscaled law: eta = 1 once per steady-state period (Fig. 2's T_it).
    for t_it_s in [0.5, 1.0, 2.0, 3.0] {
        rig.command(Command::SetGains(GainsChange {
            eta: Some(1.0),
            t_it_s: Some(t_it_s),
            ..GainsChange::default()
        }))
        .unwrap_or_else(|e| panic!("eta = 1 every {t_it_s} s: {e}"));
    }
    // Fig. 4's fastest rate, eta = 0.025 every 1 ms, acts as an integral gain of 25 /s on
    // the spring's force: with the 0.61 kg the monitor's 6 N learned-force limit lets u
    // carry (0.22 kg of arm at its heaviest), the learning loop oscillates and grows.
    let fastest = Command::SetGains(GainsChange {
        eta: Some(0.025),
        t_it_s: Some(0.001),
        ..GainsChange::default()
    });
    let (code, reason) = refused(rig.command(fastest), "eta = 0.025 with 0.61 kg");
    assert_eq!(code, UNSAFE);
    assert!(reason.contains("the learning diverges"), "{reason}");
    // Bounded to the paper's payloads (u at most 2 N, 0.2 kg), it is accepted.
    let mut cfg = config();
    cfg.controller.git = cfg.controller.git.with_bound_n(Some(2.0)).unwrap();
    let mut light = Rig::new(cfg);
    light.command(fastest).unwrap();
}

#[test]
fn a_set_point_outside_the_workspace_box_is_refused() {
    let mut rig = Rig::new(config());
    let step = |target_m| Command::SetPoint {
        target_m,
        over_s: Some(2.0),
    };
    let (code, reason) = refused(
        rig.command(step(Vector3::new(0.2, 0.04, 0.0))),
        "setpoint 0.2,0.04,0",
    );
    assert_eq!(code, UNSAFE, "{reason}");
    assert!(
        reason.contains("x = 200.0 mm") && reason.contains("[-150.0, 150.0] mm"),
        "{reason}"
    );
    assert_eq!(
        rig.0.cycle.status().set_point_m,
        Vector3::new(0.01, 0.04, 0.0)
    );
    // Inside the box but within its 5 mm margin: refused too; just inside it: accepted.
    let (code, _) = refused(
        rig.command(step(Vector3::new(0.01, 0.147, 0.0))),
        "y = 147 mm",
    );
    assert_eq!(code, UNSAFE);
    rig.command(step(Vector3::new(0.01, 0.144, 0.0))).unwrap();
}

#[test]
fn a_move_too_fast_for_the_limits_is_refused_with_the_shortest_accepted_duration() {
    let mut rig = Rig::new(config());
    // 120 mm along x from the set-point [0.01, 0.04, 0].
    let to = Vector3::new(-0.11, 0.04, 0.0);
    let mv = |over_s| Command::SetPoint {
        target_m: to,
        over_s: Some(over_s),
    };
    let (code, reason) = refused(rig.command(mv(0.05)), "120 mm over 0.05 s");
    assert_eq!(code, UNSAFE, "{reason}");
    // The quintic peaks at 15/8 d / T = 4.5 m/s; half the 1 m/s limit may be used:
    // 1.875 * 0.12 / 0.5 = 0.45 s.
    assert!(reason.contains("4.500 m/s"), "{reason}");
    assert!(reason.contains("shortest accepted 0.450 s"), "{reason}");
    let (code, _) = refused(rig.command(mv(0.449)), "over 0.449 s");
    assert_eq!(code, UNSAFE);
    rig.command(mv(0.45)).unwrap();
    assert_eq!(rig.0.cycle.status().set_point_m, to);
    // A step of the same distance: the spring pulls 38.44 * 0.12 = 4.6 N at once, above
    // half the 8.5 N limit.
    let back = Command::SetPoint {
        target_m: Vector3::new(0.01, 0.04, 0.0),
        over_s: None,
    };
    let (code, reason) = refused(rig.command(back), "a 120 mm step");
    assert_eq!(code, UNSAFE);
    assert!(reason.contains("4.61 N"), "{reason}");
}

#[test]
fn a_square_beyond_the_box_is_refused() {
    let mut cfg = config();
    cfg.limits.max_track_radius_m = 0.1;
    let mut rig = Rig::new(cfg);
    // R = 0.08: y reaches 2 R = 160 mm, above the box's 150.
    let square = Command::Track {
        radius_m: 0.08,
        period_s: 20.0,
    };
    let (code, reason) = refused(rig.command(square), "R = 0.08");
    assert_eq!(code, UNSAFE);
    assert!(reason.contains("the square y"), "{reason}");
    let paper = ConcaveSquare::paper();
    rig.command(Command::Track {
        radius_m: paper.radius_m(),
        period_s: paper.period_s(),
    })
    .unwrap();
}

#[test]
fn safety_limits_above_the_phantom_ratings_are_refused() {
    let mut l = SafetyLimits::default();
    Combination::rated(&l).unwrap();
    l.torque.peak_nm = Vector3::repeat(100.0);
    let e = Combination::rated(&l).unwrap_err().to_string();
    assert!(
        e.contains("peak_torque_nm = 100") && e.contains("rating 1.72"),
        "{e}"
    );
    let l = SafetyLimits {
        force_max_n: 1e6,
        ..Default::default()
    };
    let e = Combination::rated(&l).unwrap_err().to_string();
    assert!(
        e.contains("force_max_n = 1000000") && e.contains("rating 8.5"),
        "{e}"
    );
}

#[test]
fn the_model_numbers_the_rules_use() {
    let cfg = config();
    let c = Combination::new(&cfg.model, &cfg.safety, &cfg.controller, &cfg.limits).unwrap();
    let (lo, hi) = c.mass_range_kg();
    println!(
        "effective mass {lo:.4}..{hi:.4} kg, payload {:.3} kg, alpha {:.3}",
        c.payload_kg(),
        c.alpha()
    );
    // At q = 0 the bare arm's is diag(0.0773, 0.0525, 0.0323) kg (the spec).
    assert!(lo <= 0.0323 + 1e-3 && hi >= 0.0773, "{lo} {hi}");
    // Table I has no bound: the monitor's 6 N learned-force limit is the payload.
    assert!((c.payload_kg() - 6.0 / 9.81).abs() < 1e-9);
}
