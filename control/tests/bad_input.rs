//! Every gain and parameter is validated; errors name the value and the reason.

use nalgebra::Vector3;
use proptest::prelude::*;
use steady_control::certificate::{GravityScope, WorkspaceRegion, certify};
use steady_control::ndob::Ndob;
use steady_control::{
    ConcaveSquare, ControlError, ControllerConfig, GitConfig, GitImpedanceController,
    ImpedanceGains, Measurement, ObserverBandwidths, SetPoint, Transition, VelocityEstimation,
    VelocityFilter,
};
use steady_model::PhantomModel;
use steady_model::validate::InvalidValue;

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-1.0),
        Just(1e-3),
        -1e3..1e3_f64,
        any::<f64>(),
    ]
}

proptest! {
    #[test]
    fn gains_accepted_exactly_when_finite_and_positive(km in any_f64(), dm in any_f64()) {
        let ok = km.is_finite() && km > 0.0 && dm.is_finite() && dm > 0.0;
        prop_assert_eq!(ImpedanceGains::isotropic(km, dm).is_ok(), ok);
    }

    #[test]
    fn git_config_is_validated(gamma in any_f64(), eta in any_f64(), t_it in any_f64()) {
        let ok = gamma.is_finite() && gamma > 0.0 && eta.is_finite() && eta >= 0.0
            && t_it.is_finite() && t_it > 0.0;
        prop_assert_eq!(GitConfig::new(gamma, eta, t_it).is_ok(), ok);
    }

    #[test]
    fn controller_config_is_validated_without_panic(
        period in any_f64(), t_it in any_f64(), startup in any_f64(), cutoff in any_f64()
    ) {
        let mut config = ControllerConfig::table_i_simulation(0.001).unwrap();
        config.period_s = period;
        config.startup_s = startup;
        config.velocity = VelocityEstimation::LowPass { cutoff_hz: cutoff };
        if let Ok(git) = GitConfig::new(1.0, 0.001, t_it) {
            config.git = git;
        }
        let result = GitImpedanceController::new(config, PhantomModel::default(), SetPoint(Vector3::zeros()));
        if result.is_ok() {
            prop_assert!(period > 0.0 && period.is_finite() && startup >= 0.0 && cutoff * period < 0.5);
        }
    }

    #[test]
    fn velocity_observer_parameters_are_validated_without_panic(
        quiet in any_f64(), hand in any_f64(), tracking in any_f64(), band in any_f64()
    ) {
        let mut config = ControllerConfig::table_i_simulation(0.001).unwrap();
        config.velocity = VelocityEstimation::Observer {
            bandwidths: ObserverBandwidths {
                quiet_hz: quiet,
                interaction_hz: hand,
                tracking_hz: tracking,
            },
            band_counts: band,
        };
        let ok = quiet > 0.0 && hand >= quiet && tracking >= hand
            && tracking * 0.001 < 0.5 && band > 0.0 && band.is_finite();
        let result = GitImpedanceController::new(config, PhantomModel::default(), SetPoint(Vector3::zeros()));
        prop_assert_eq!(result.is_ok(), ok);
    }

    #[test]
    fn the_step_never_panics_and_refuses_non_finite_measurements(
        a in any_f64(), b in any_f64(), c in any_f64()
    ) {
        let config = ControllerConfig::table_i_simulation(0.001).unwrap();
        let mut ctrl = GitImpedanceController::new(config, PhantomModel::default(), SetPoint(Vector3::new(0.01, 0.04, 0.0))).unwrap();
        let out = ctrl.step(&Measurement::angles(Vector3::new(a, b, c)));
        let finite = a.is_finite() && b.is_finite() && c.is_finite();
        prop_assert_eq!(out.flags.invalid_measurement, !finite);
        if !finite {
            prop_assert_eq!(out.tau_nm, Vector3::zeros());
            prop_assert_eq!(*ctrl.learned_force_n(), Vector3::zeros());
        }
    }

    #[test]
    fn references_are_validated(r in any_f64(), p in any_f64(), d in any_f64()) {
        prop_assert_eq!(ConcaveSquare::new(r, p, Vector3::zeros()).is_ok(),
            r.is_finite() && r > 0.0 && p.is_finite() && p > 0.0);
        prop_assert_eq!(Transition::new(Vector3::zeros(), Vector3::repeat(r), d).is_ok(),
            r.is_finite() && d.is_finite() && d > 0.0);
    }

    #[test]
    fn learned_force_load_is_validated(ux in any_f64(), bound in any_f64()) {
        let config = ControllerConfig::table_i_simulation(0.001).unwrap();
        let mut ctrl = GitImpedanceController::new(config, PhantomModel::default(), SetPoint(Vector3::zeros())).unwrap();
        if let Ok(git) = config.git.with_bound_n(Some(bound)) {
            ctrl.set_git_config(git).unwrap();
        }
        let before = *ctrl.learned_force_n();
        let bound_n = ctrl.config().git.bound_n();
        // |u| as the learner computes it (a norm of a tiny value underflows to 0).
        let magnitude = Vector3::new(ux, 0.0, 0.0).norm();
        let within = ux.is_finite() && bound_n.is_none_or(|b| magnitude <= b);
        match ctrl.learner_mut().set_learned_force_n(Vector3::new(ux, 0.0, 0.0)) {
            Err(_) => {
                prop_assert!(!within, "{ux} within bound {bound_n:?} refused");
                prop_assert_eq!(*ctrl.learned_force_n(), before, "a refused load changes nothing");
            }
            Ok(()) => {
                prop_assert!(within, "{ux} past bound {bound_n:?} accepted");
                prop_assert_eq!(ctrl.learned_force_n().x, ux);
            }
        }
    }
}

#[test]
fn t_it_must_be_a_whole_number_of_periods() {
    let config = GitConfig::new(1.0, 1.0, 0.0015).unwrap();
    let mut c = ControllerConfig::table_i_simulation(0.001).unwrap();
    c.git = config;
    let err = c.validate().unwrap_err();
    assert_eq!(
        err.to_string(),
        "t_it_s = 0.0015 is out of range: must be a whole number (at least 1) of control periods"
    );
}

#[test]
fn error_messages_name_the_value_and_the_reason() {
    assert_eq!(
        ImpedanceGains::isotropic(-3.0, 1.0).unwrap_err(),
        ControlError::Invalid(InvalidValue::NotPositive {
            name: "stiffness_n_per_m",
            value: -3.0
        })
    );
    assert_eq!(
        GitConfig::new(1.0, f64::NAN, 1.0).unwrap_err().to_string(),
        "eta = NaN is not a finite number"
    );
    assert!(
        VelocityFilter::new(600.0, 0.001)
            .unwrap_err()
            .to_string()
            .contains("Nyquist")
    );
    assert!(Ndob::new(0.0, 0.001).is_err());
    let region = WorkspaceRegion {
        samples_per_axis: 1,
        ..WorkspaceRegion::default()
    };
    let err = certify(
        &PhantomModel::default(),
        GravityScope::PayloadOnly { payload_kg: 0.1 },
        &ImpedanceGains::default(),
        1.0,
        &region,
    )
    .unwrap_err();
    assert!(err.to_string().contains("samples_per_axis"), "{err}");
    let far = WorkspaceRegion {
        min_m: Vector3::repeat(1.0),
        max_m: Vector3::repeat(2.0),
        samples_per_axis: 2,
    };
    let err = certify(
        &PhantomModel::default(),
        GravityScope::PayloadOnly { payload_kg: 0.1 },
        &ImpedanceGains::default(),
        1.0,
        &far,
    )
    .unwrap_err();
    assert!(err.to_string().contains("out of reach"), "{err}");
}
