//! Every request a foreign process can send, through the whole path a command takes:
//! decoded and checked on the service side, then applied by the control cycle. Random
//! fields and random bytes never panic, a wrong version is always refused, a refused
//! command changes nothing, and whatever is accepted leaves the loop within its limits.

use nalgebra::Vector3;
use proptest::prelude::*;
use steady_control::cycle::{
    CommandLimits, ControlCycle, CycleConfig, CycleInput, PlantFlags, PlantSample, Reading,
};
use steady_control::{ControllerConfig, Reference, SetPoint, StandardReference};
use steady_daemon::request::command;
use steady_ipc::Command;
use steady_ipc::GainsChange;
use steady_ipc::{DaemonRequest, PROTOCOL_VERSION, result_code};
use steady_model::PhantomModel;

fn running_cycle() -> ControlCycle {
    let mut controller = ControllerConfig::table_i_simulation(0.001).unwrap();
    // steadyd's default bound.
    controller.git = controller.git.with_bound_n(Some(5.0)).unwrap();
    let mut c = ControlCycle::new(CycleConfig::steadyd(controller, true)).unwrap();
    c.step(&CycleInput {
        now_ns: 0,
        sample: Some(PlantSample {
            seq: 1,
            plant_time_ns: 0,
            reading: Reading::Angles {
                q_rad: Vector3::zeros(),
                qd_rad_per_s: None,
            },
            flags: PlantFlags {
                lockstep: true,
                ..PlantFlags::default()
            },
            calibration_id: 0,
            applied_command_seq: 0,
            command_latency_ns: 0,
        }),
        command: None,
        stop: false,
    });
    c
}

/// What a command may change, compared before and after.
fn observable(c: &ControlCycle) -> String {
    let k = c.controller();
    format!(
        "{:?} {:?} {:?} {:?} {:?}",
        k.config(),
        k.reference(),
        k.learned_force_n(),
        k.phri_enabled(),
        c.status().set_point_m
    )
}

fn reachable(x: &Vector3<f64>) -> bool {
    steady_control::workspace::check_set_point(&PhantomModel::default(), x).is_ok()
}

fn within_limits(c: &ControlCycle) -> Result<(), TestCaseError> {
    let limits = CommandLimits::default();
    let k = c.controller();
    let cfg = k.config();
    prop_assert!(
        cfg.gains
            .stiffness_n_per_m()
            .iter()
            .all(|v| *v > 0.0 && *v <= limits.max_stiffness_n_per_m)
    );
    prop_assert!(
        cfg.gains
            .damping_n_s_per_m()
            .iter()
            .all(|v| *v > 0.0 && *v <= limits.max_damping_n_s_per_m)
    );
    prop_assert!(
        cfg.git.eta().is_finite() && cfg.git.gamma().is_finite() && cfg.git.t_it_s() > 0.0
    );
    prop_assert_eq!(
        cfg.git.bound_n(),
        Some(5.0),
        "a gain change never touches the learning bound"
    );
    prop_assert!(k.learned_force_n().norm() <= 5.0 + 1e-12);
    match k.reference() {
        StandardReference::SetPoint(SetPoint(x)) => prop_assert!(reachable(x)),
        StandardReference::Transition(t) => prop_assert!(reachable(&t.target_m())),
        StandardReference::ConcaveSquare(square) => {
            prop_assert!(square.radius_m() <= limits.max_track_radius_m);
            prop_assert!(square.period_s() >= limits.min_track_period_s);
            // Densely, not only at the points the service side checks.
            for i in 0..256 {
                let x = square.sample(square.period_s() * i as f64 / 256.0).x_m;
                prop_assert!(reachable(&x), "square point {i} at {x:?} out of reach");
            }
        }
    }
    Ok(())
}

/// The whole path: refused with a reason, changing nothing, or applied within limits.
fn take(r: &DaemonRequest) -> Result<(), TestCaseError> {
    let mut c = running_cycle();
    let before = observable(&c);
    match command(r, &PhantomModel::default()) {
        Err(refused) => {
            prop_assert!(!refused.reason.is_empty() && refused.code != result_code::OK);
        }
        Ok(cmd) => {
            prop_assert_eq!(r.protocol_version, PROTOCOL_VERSION);
            let out = c.step(&CycleInput {
                now_ns: 1_000_000,
                sample: None,
                command: Some(cmd),
                stop: false,
            });
            match out.reply {
                Some(Ok(())) => within_limits(&c)?,
                Some(Err(refusal)) => {
                    prop_assert!(!refusal.to_string().is_empty());
                    prop_assert_eq!(before, observable(&c), "refused {:?} changed the loop", cmd);
                }
                None => prop_assert!(false, "a command without a reply"),
            }
        }
    }
    Ok(())
}

/// Adversarial floats first, then anything at all.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        prop::sample::select(vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -0.0,
            0.0,
            f64::MIN_POSITIVE / 2.0,
            f64::MAX,
            f64::MIN,
            1e-300,
            0.01,
            0.02,
            0.04,
            0.05,
            2.0,
            4.0,
            60.0,
            60.000001,
            500.0,
        ]),
        -1.0f64..1.0,
        any::<u64>().prop_map(f64::from_bits),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_fields_are_refused_or_leave_the_loop_within_limits(
        version in prop_oneof![Just(PROTOCOL_VERSION), any::<u32>()],
        kind in prop_oneof![0u32..16, any::<u32>()],
        given in prop_oneof![0u32..64, any::<u32>()],
        values in prop::array::uniform6(any_f64()),
    ) {
        take(&DaemonRequest { protocol_version: version, kind, given, reserved: 0, values })?;
    }

    /// Squares near the limits: whatever is accepted is within reach all the way round.
    #[test]
    fn an_accepted_square_is_within_reach_all_the_way_round(
        radius_m in 0.0f64..0.07,
        period_s in 1.0f64..10.0,
    ) {
        take(&DaemonRequest::encode(&Command::Track { radius_m, period_s }))?;
    }

    /// Set-points anywhere near the workspace, with transitions up to and past the limit.
    #[test]
    fn an_accepted_set_point_is_reachable(
        x in -0.2f64..0.2, y in -0.2f64..0.2, z in -0.2f64..0.2, over_s in -1.0f64..70.0,
    ) {
        take(&DaemonRequest::encode(&Command::SetPoint { target_m: Vector3::new(x, y, z), over_s: Some(over_s) }))?;
    }

    /// A foreign sender's bytes, whatever they are, read as a request.
    #[test]
    fn random_bytes_are_refused_or_leave_the_loop_within_limits(
        bytes in prop::array::uniform32(any::<u8>()),
        more in prop::array::uniform32(any::<u8>()),
    ) {
        let mut raw = [0u8; 64];
        raw[..32].copy_from_slice(&bytes);
        raw[32..].copy_from_slice(&more);
        take(&DaemonRequest::from_bytes(&raw))?;
    }
}

#[test]
fn a_wrong_version_is_refused_whatever_it_carries() {
    for version in [0, PROTOCOL_VERSION + 1, u32::MAX] {
        let mut r = DaemonRequest::encode(&Command::Status);
        r.protocol_version = version;
        let e = command(&r, &PhantomModel::default()).unwrap_err();
        assert_eq!(e.code, result_code::PROTOCOL);
        assert!(
            e.reason.contains(&format!(
                "protocol_version {version} is not {PROTOCOL_VERSION}"
            )),
            "{e}"
        );
    }
}

#[test]
fn the_path_accepts_what_a_client_may_send() {
    // Not only refusals: each kind with good values is taken and applied.
    for r in [
        Command::SetPoint {
            target_m: Vector3::new(0.02, 0.02, 0.0),
            over_s: Some(1.5),
        },
        Command::Track {
            radius_m: 0.02,
            period_s: 4.0,
        },
        Command::LearnLoad(Vector3::new(0.0, -0.5, 0.0)),
        Command::SetGains(GainsChange {
            stiffness_n_per_m: Some(100.0),
            ..GainsChange::default()
        }),
    ] {
        let mut c = running_cycle();
        let cmd = command(&DaemonRequest::encode(&r), &PhantomModel::default()).unwrap();
        let out = c.step(&CycleInput {
            now_ns: 1_000_000,
            sample: None,
            command: Some(cmd),
            stop: false,
        });
        assert_eq!(out.reply, Some(Ok(())), "{r:?}");
    }
}
