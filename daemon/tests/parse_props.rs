//! Every request a foreign process can send, decoded and validated: random field values
//! and random bytes never panic, a wrong version is always refused, and whatever is
//! accepted is finite and inside its range. (The RT thread only ever receives accepted
//! commands, so a refused one cannot change its state.)

use nalgebra::Vector3;
use proptest::prelude::*;
use steady_daemon::command::Command;
use steady_daemon::service::parse;
use steady_ipc::{DaemonRequest, DaemonStatus, PROTOCOL_VERSION};

fn snapshot() -> DaemonStatus {
    DaemonStatus {
        stiffness_n_per_m: 38.44,
        damping_n_s_per_m: 12.40,
        eta: 0.001,
        gamma: 1.0,
        t_it_s: 0.001,
        ..DaemonStatus::default()
    }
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
            0.04,
            2.0,
            60.0,
            60.000001,
        ]),
        -1.0f64..1.0,
        any::<u64>().prop_map(f64::from_bits),
    ]
}

fn accepted_is_in_range(c: &Command) -> Result<(), TestCaseError> {
    match *c {
        Command::SetPoint { target_m, over_s } => {
            prop_assert!(target_m.iter().all(|v| v.is_finite()));
            prop_assert!(steady_daemon::validate::set_point(&target_m).is_ok());
            prop_assert!((0.0..=60.0).contains(&over_s));
        }
        Command::LearnLoad(u) => {
            prop_assert!(u.iter().all(|v| v.is_finite()) && u.norm() <= 5.0);
        }
        Command::SetGains { gains, git } => {
            let k = gains.stiffness_n_per_m();
            let d = gains.damping_n_s_per_m();
            prop_assert!(k.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 500.0));
            prop_assert!(d.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 50.0));
            prop_assert!(git.eta().is_finite() && git.gamma().is_finite());
            prop_assert!(git.t_it_s().is_finite() && git.t_it_s() > 0.0);
        }
        Command::Track(square) => {
            let x: Vector3<f64> = steady_control::Reference::sample(&square, 0.0).x_m;
            prop_assert!(x.iter().all(|v| v.is_finite()));
        }
        _ => {}
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_fields_never_panic_and_what_passes_is_in_range(
        version in prop_oneof![Just(PROTOCOL_VERSION), any::<u32>()],
        kind in prop_oneof![0u32..16, any::<u32>()],
        values in prop::array::uniform6(any_f64()),
    ) {
        let r = DaemonRequest { protocol_version: version, kind, values };
        match parse(&r, &snapshot()) {
            Ok(c) => {
                prop_assert_eq!(version, PROTOCOL_VERSION);
                accepted_is_in_range(&c)?;
            }
            Err(reason) => prop_assert!(!reason.is_empty()),
        }
    }

    /// A foreign sender's bytes, whatever they are, read as a request.
    #[test]
    fn random_bytes_never_panic(bytes in prop::array::uniform32(any::<u8>()), more in prop::array::uniform24(any::<u8>())) {
        let mut raw = [0u8; 56];
        raw[..32].copy_from_slice(&bytes);
        raw[32..].copy_from_slice(&more);
        let r = steady_daemon::service::request_from_bytes(&raw);
        if let Ok(c) = parse(&r, &snapshot()) {
            accepted_is_in_range(&c)?;
        }
    }
}

#[test]
fn a_wrong_version_is_refused_whatever_it_carries() {
    for version in [0, PROTOCOL_VERSION + 1, u32::MAX] {
        let r = DaemonRequest {
            protocol_version: version,
            kind: 1,
            values: [0.0; 6],
        };
        let e = parse(&r, &snapshot()).unwrap_err();
        assert!(
            e.contains(&format!(
                "protocol_version {version} is not {PROTOCOL_VERSION}"
            )),
            "{e}"
        );
    }
}
