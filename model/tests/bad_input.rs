use nalgebra::Vector3;
use proptest::prelude::*;
use steady_model::validate::InvalidValue;
use steady_model::{JointFriction, ModelError, PhantomModel, PhantomParams};

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        -1e6..1e6_f64,
        any::<f64>(),
    ]
}

proptest! {
    #[test]
    fn payload_is_accepted_exactly_when_finite_and_non_negative(m in any_f64()) {
        let mut model = PhantomModel::default();
        let result = model.set_payload_kg(m);
        prop_assert_eq!(result.is_ok(), m.is_finite() && m >= 0.0);
        if result.is_err() {
            prop_assert_eq!(model.payload_kg(), 0.0, "a refused payload must change nothing");
        }
    }

    #[test]
    fn model_error_fraction_is_validated(f in any_f64()) {
        let result = PhantomParams::with_error(f);
        prop_assert_eq!(result.is_ok(), f.is_finite() && f > -1.0);
        if let Ok(p) = result {
            prop_assert!(PhantomModel::new(p).is_ok());
        }
    }

    #[test]
    fn any_parameter_set_is_validated_without_panic(l1 in any_f64(), mass in any_f64(), ixx in any_f64()) {
        let p = PhantomParams {
            l1_m: l1,
            mass_be_kg: mass,
            inertia_df: steady_model::Inertia { xx: ixx, yy: 1e-4, zz: 1e-4 },
            ..PhantomParams::default()
        };
        let ok = l1.is_finite() && l1 > 0.0 && mass.is_finite() && mass > 0.0 && ixx.is_finite() && ixx >= 0.0;
        prop_assert_eq!(PhantomModel::new(p).is_ok(), ok);
    }

    #[test]
    fn inverse_kinematics_never_panics(x in any_f64(), y in any_f64(), z in any_f64()) {
        let model = PhantomModel::default();
        if let Ok(q) = model.inverse_kinematics(&Vector3::new(x, y, z)) {
            prop_assert!(q.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn friction_is_validated(v in any_f64(), c in any_f64(), s in any_f64()) {
        let r = JointFriction::new(Vector3::repeat(v), Vector3::repeat(c), s);
        let ok = v.is_finite() && v >= 0.0 && c.is_finite() && c >= 0.0 && s.is_finite() && s > 0.0;
        prop_assert_eq!(r.is_ok(), ok);
    }
}

#[test]
fn errors_name_the_value_and_the_reason() {
    let err = PhantomModel::default().with_payload(-0.1).unwrap_err();
    assert_eq!(
        err,
        ModelError::Invalid(InvalidValue::Negative {
            name: "payload_kg",
            value: -0.1
        })
    );
    assert_eq!(err.to_string(), "payload_kg = -0.1 must not be negative");
    let err = PhantomParams::with_error(-1.5).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("model_error_fraction = -1.5 is out of range"),
        "{err}"
    );
}
