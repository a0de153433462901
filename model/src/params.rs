//! Geometric and inertial parameters of the PHANTOM Premium 1.5A (Cavusoglu et al. 2002).

use crate::error::ModelError;
use crate::validate::{InvalidValue, finite, non_negative, positive};

/// Principal inertias of one body about its centre of mass, kg m^2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    pub xx: f64,
    pub yy: f64,
    pub zz: f64,
}

/// Every number the kinematic and dynamic model needs.
///
/// `Default` is the Cavusoglu set as the spec transcribes it; [`PhantomParams::with_error`]
/// builds the "estimated" model a controller might carry, with masses and inertias off by
/// a fraction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhantomParams {
    pub l1_m: f64,
    pub l2_m: f64,
    pub l3_m: f64,
    /// Centre-of-mass offset of the upper arm (body be).
    pub l5_m: f64,
    /// Centre-of-mass offset of parts d and f (body df).
    pub l6_m: f64,
    pub mass_a_kg: f64,
    pub mass_c_kg: f64,
    pub mass_be_kg: f64,
    pub mass_df_kg: f64,
    pub inertia_a: Inertia,
    pub inertia_c: Inertia,
    pub inertia_be: Inertia,
    pub inertia_df: Inertia,
    pub inertia_base_yy: f64,
    pub gravity_mps2: f64,
}

impl Default for PhantomParams {
    fn default() -> Self {
        Self {
            l1_m: 0.215,
            l2_m: 0.170,
            l3_m: 0.0325,
            l5_m: -0.0368,
            l6_m: 0.0527,
            mass_a_kg: 0.0202,
            mass_c_kg: 0.0249,
            mass_be_kg: 0.2359,
            mass_df_kg: 0.1906,
            inertia_a: Inertia {
                xx: 0.4864e-4,
                yy: 0.001843e-4,
                zz: 0.4864e-4,
            },
            inertia_c: Inertia {
                xx: 0.959e-4,
                yy: 0.959e-4,
                zz: 0.0051e-4,
            },
            inertia_be: Inertia {
                xx: 11.09e-4,
                yy: 10.06e-4,
                zz: 0.591e-4,
            },
            inertia_df: Inertia {
                xx: 7.11e-4,
                yy: 0.629e-4,
                zz: 6.246e-4,
            },
            inertia_base_yy: 11.87e-4,
            gravity_mps2: 9.81,
        }
    }
}

impl PhantomParams {
    /// The Cavusoglu set with every mass and inertia scaled by `1 + fraction`
    /// (fraction = 0.1 is a model that believes the arm 10 % heavier than it is).
    /// Lengths stay exact: kinematics are known far better than inertias.
    pub fn with_error(fraction: f64) -> Result<Self, ModelError> {
        finite("model_error_fraction", fraction)?;
        if fraction <= -1.0 {
            return Err(InvalidValue::OutOfRange {
                name: "model_error_fraction",
                value: fraction,
                reason: "must be greater than -1 so that masses stay positive",
            }
            .into());
        }
        let s = 1.0 + fraction;
        let d = Self::default();
        let scale = |i: Inertia| Inertia {
            xx: i.xx * s,
            yy: i.yy * s,
            zz: i.zz * s,
        };
        Ok(Self {
            mass_a_kg: d.mass_a_kg * s,
            mass_c_kg: d.mass_c_kg * s,
            mass_be_kg: d.mass_be_kg * s,
            mass_df_kg: d.mass_df_kg * s,
            inertia_a: scale(d.inertia_a),
            inertia_c: scale(d.inertia_c),
            inertia_be: scale(d.inertia_be),
            inertia_df: scale(d.inertia_df),
            inertia_base_yy: d.inertia_base_yy * s,
            ..d
        })
    }

    /// Checks every field: lengths, masses and g positive; offsets and inertias finite,
    /// inertias non-negative.
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("l1_m", self.l1_m)?;
        positive("l2_m", self.l2_m)?;
        positive("l3_m", self.l3_m)?;
        finite("l5_m", self.l5_m)?;
        finite("l6_m", self.l6_m)?;
        positive("mass_a_kg", self.mass_a_kg)?;
        positive("mass_c_kg", self.mass_c_kg)?;
        positive("mass_be_kg", self.mass_be_kg)?;
        positive("mass_df_kg", self.mass_df_kg)?;
        for (name, i) in [
            ("inertia_a", self.inertia_a),
            ("inertia_c", self.inertia_c),
            ("inertia_be", self.inertia_be),
            ("inertia_df", self.inertia_df),
        ] {
            non_negative(name, i.xx)?;
            non_negative(name, i.yy)?;
            non_negative(name, i.zz)?;
        }
        non_negative("inertia_base_yy", self.inertia_base_yy)?;
        positive("gravity_mps2", self.gravity_mps2)?;
        Ok(())
    }
}
