//! Motor heat: what limits how long a motor may carry more than its continuous
//! torque is its winding's temperature, not a clock. Each motor is two thermal nodes, the
//! winding and the housing, as the Maxon datasheet gives them: the winding heated by the
//! current's I^2 R and passing heat to the housing through R_th1, the housing passing it
//! to the air through R_th2, each with its thermal time constant. Pure and allocation
//! free: the torque sent and the time step in, the temperatures out.
//!
//! The loss is scaled from the motor's continuous rating, which the datasheet defines as
//! the current that holds the winding at its maximum temperature in 25 degC air: at that
//! torque the model's steady winding temperature is exactly the maximum. So only the
//! thermal data and the joints' continuous torques are needed, not the winding's
//! resistance (which changes with the winding and its temperature).

use nalgebra::Vector3;
use steady_model::validate::{InvalidValue, finite, positive};

/// One motor's thermal data: the PHANTOM Premium's Maxon RE 25 118743 (12 V), from its
/// datasheet as github.com/mahilab/Phantom's README quotes it (docs/reliability.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorThermal {
    /// R_th1, winding to housing.
    pub winding_to_housing_k_per_w: f64,
    /// R_th2, housing to ambient air.
    pub housing_to_ambient_k_per_w: f64,
    /// tau_w, the winding's thermal time constant.
    pub winding_time_constant_s: f64,
    /// tau_s, the motor's (housing's) thermal time constant.
    pub housing_time_constant_s: f64,
    pub max_winding_c: f64,
    /// The air the continuous rating is given for, and the model starts from.
    pub ambient_c: f64,
}

impl Default for MotorThermal {
    fn default() -> Self {
        Self {
            winding_to_housing_k_per_w: 3.1,
            housing_to_ambient_k_per_w: 14.0,
            winding_time_constant_s: 12.0,
            housing_time_constant_s: 612.0,
            max_winding_c: 100.0,
            ambient_c: 25.0,
        }
    }
}

impl MotorThermal {
    pub fn validate(&self) -> Result<(), InvalidValue> {
        positive(
            "winding_to_housing_k_per_w",
            self.winding_to_housing_k_per_w,
        )?;
        positive(
            "housing_to_ambient_k_per_w",
            self.housing_to_ambient_k_per_w,
        )?;
        positive("winding_time_constant_s", self.winding_time_constant_s)?;
        positive("housing_time_constant_s", self.housing_time_constant_s)?;
        finite("ambient_c", self.ambient_c)?;
        finite("max_winding_c", self.max_winding_c)?;
        if self.max_winding_c <= self.ambient_c {
            return Err(InvalidValue::OutOfRange {
                name: "max_winding_c",
                value: self.max_winding_c,
                reason: "must be above ambient_c",
            });
        }
        Ok(())
    }

    /// How far the winding may rise above the air.
    pub fn allowed_rise_k(&self) -> f64 {
        self.max_winding_c - self.ambient_c
    }

    /// The loss at the continuous torque: the one that holds the winding at its maximum.
    fn rated_loss_w(&self) -> f64 {
        self.allowed_rise_k() / (self.winding_to_housing_k_per_w + self.housing_to_ambient_k_per_w)
    }
}

/// The three motors' temperatures, as rises above the air, K.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorHeat {
    thermal: MotorThermal,
    continuous_nm: Vector3<f64>,
    /// The loss per joint torque squared, W / (N m)^2: the rated loss at the continuous
    /// torque. With the capacities below, worked out once, not each cycle.
    loss_w_per_nm2: Vector3<f64>,
    winding_capacity_j_per_k: f64,
    housing_capacity_j_per_k: f64,
    winding_rise_k: Vector3<f64>,
    housing_rise_k: Vector3<f64>,
}

impl MotorHeat {
    /// Cold motors (at the air's temperature) for joints of these continuous torques.
    pub fn cold(thermal: MotorThermal, continuous_nm: Vector3<f64>) -> Result<Self, InvalidValue> {
        thermal.validate()?;
        for c in continuous_nm.iter() {
            positive("continuous_torque_nm", *c)?;
        }
        Ok(Self {
            thermal,
            continuous_nm,
            loss_w_per_nm2: continuous_nm.map(|c| thermal.rated_loss_w() / (c * c)),
            winding_capacity_j_per_k: thermal.winding_time_constant_s
                / thermal.winding_to_housing_k_per_w,
            housing_capacity_j_per_k: thermal.housing_time_constant_s
                / thermal.housing_to_ambient_k_per_w,
            winding_rise_k: Vector3::zeros(),
            housing_rise_k: Vector3::zeros(),
        })
    }

    pub fn thermal(&self) -> &MotorThermal {
        &self.thermal
    }

    /// One step with `tau_nm` at the joints for `dt_s` (explicit Euler: the 1 ms period is
    /// four orders below the winding's 12 s).
    pub fn step(&mut self, tau_nm: &Vector3<f64>, dt_s: f64) {
        let t = &self.thermal;
        for j in 0..3 {
            let loss_w = tau_nm[j] * tau_nm[j] * self.loss_w_per_nm2[j];
            let loss_w = if loss_w.is_finite() { loss_w } else { 0.0 };
            let to_housing_w =
                (self.winding_rise_k[j] - self.housing_rise_k[j]) / t.winding_to_housing_k_per_w;
            let to_air_w = self.housing_rise_k[j] / t.housing_to_ambient_k_per_w;
            self.winding_rise_k[j] +=
                (loss_w - to_housing_w) / self.winding_capacity_j_per_k * dt_s;
            self.housing_rise_k[j] +=
                (to_housing_w - to_air_w) / self.housing_capacity_j_per_k * dt_s;
        }
    }

    /// Each winding's temperature, degC.
    pub fn winding_c(&self) -> Vector3<f64> {
        self.winding_rise_k.add_scalar(self.thermal.ambient_c)
    }

    /// Each winding's rise as a fraction of the rise its maximum allows: 1 is the maximum.
    pub fn winding_fraction(&self) -> Vector3<f64> {
        self.winding_rise_k / self.thermal.allowed_rise_k()
    }

    /// The hottest winding: (joint, fraction).
    pub fn hottest(&self) -> (usize, f64) {
        let f = self.winding_fraction();
        (0..3).fold(
            (0, f[0]),
            |best, j| if f[j] > best.1 { (j, f[j]) } else { best },
        )
    }

    /// How long `tau_nm`, held from this state, takes to bring a winding to its maximum;
    /// None if it never does (each joint at or under its continuous torque).
    pub fn time_to_limit_s(&self, tau_nm: &Vector3<f64>) -> Option<f64> {
        let never = (0..3).all(|j| tau_nm[j].abs() <= self.continuous_nm[j]);
        if never {
            return None;
        }
        let mut ahead = *self;
        const DT_S: f64 = 0.01;
        let mut t_s = 0.0;
        // Above the rating the steady state is past the limit: it is reached, within a
        // few housing time constants.
        while ahead.hottest().1 < 1.0 {
            ahead.step(tau_nm, DT_S);
            t_s += DT_S;
            if t_s > 100.0 * self.thermal.housing_time_constant_s {
                return None;
            }
        }
        Some(t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn heat() -> MotorHeat {
        MotorHeat::cold(MotorThermal::default(), Vector3::new(0.38, 0.32, 0.32)).unwrap()
    }

    fn run(heat: &mut MotorHeat, tau: Vector3<f64>, seconds: f64) {
        for _ in 0..(seconds * 1000.0).round() as usize {
            heat.step(&tau, 1e-3);
        }
    }

    /// The continuous torque, held for ever, is the maximum winding temperature.
    #[test]
    fn the_continuous_torque_settles_at_the_maximum_winding_temperature() {
        let mut h = heat();
        run(&mut h, Vector3::new(0.38, 0.32, 0.16), 10.0 * 612.0);
        let c = h.winding_c();
        assert!((c[0] - 100.0).abs() < 0.05, "{c}");
        assert!((c[1] - 100.0).abs() < 0.05, "{c}");
        // Half the torque: a quarter of the loss, a quarter of the 75 K.
        assert!((c[2] - (25.0 + 18.75)).abs() < 0.05, "{c}");
    }

    /// Against the datasheet's time constants: with the housing held near the air (its
    /// 612 s is fifty times the winding's), the winding reaches 1 - 1/e of its rise over
    /// the housing after about 12 s; the housing takes minutes.
    #[test]
    fn a_step_rises_with_the_datasheets_time_constants() {
        let mut h = heat();
        let tau = Vector3::new(0.0, 0.32, 0.0);
        // The winding's own rise over the housing at this loss: P R_th1.
        let t = MotorThermal::default();
        let over_housing_k = t.rated_loss_w() * t.winding_to_housing_k_per_w;
        run(&mut h, tau, 12.0);
        let rise = h.winding_rise_k[1] - h.housing_rise_k[1];
        let expected = over_housing_k * (1.0 - (-1.0f64).exp());
        assert!(
            (rise - expected).abs() < 0.06 * expected,
            "{rise:.2} K over the housing after 12 s, {expected:.2} expected"
        );
        // The housing after 612 s: near 1 - 1/e of its own steady rise, P R_th2 (a little
        // less: the winding had to warm first).
        run(&mut h, tau, 612.0 - 12.0);
        let housing_steady_k = t.rated_loss_w() * t.housing_to_ambient_k_per_w;
        let fraction = h.housing_rise_k[1] / housing_steady_k;
        assert!(
            (0.55..0.66).contains(&fraction),
            "{fraction:.3} of the housing's rise"
        );
        // Nothing heats a joint that carries nothing.
        assert_eq!(h.winding_rise_k[0], 0.0);
    }

    /// 190 g at the pose needs about 0.50 N m on joint 2, 1.56 times its
    /// continuous torque: minutes from cold, not the 2 s budget it had.
    #[test]
    fn a_tool_half_again_over_the_rating_is_held_for_minutes_from_cold() {
        let h = heat();
        let t = h.time_to_limit_s(&Vector3::new(0.1, 0.50, 0.1)).unwrap();
        assert!((120.0..600.0).contains(&t), "{t:.0} s");
        // A hot motor has less left; at or under the rating, for ever.
        let mut hot = h;
        run(&mut hot, Vector3::new(0.1, 0.50, 0.1), 60.0);
        assert!(hot.time_to_limit_s(&Vector3::new(0.1, 0.50, 0.1)).unwrap() < t - 59.0);
        assert_eq!(h.time_to_limit_s(&Vector3::new(0.38, 0.32, -0.32)), None);
        // The peak torque (1.45 N m) is seconds.
        let peak = h.time_to_limit_s(&Vector3::new(0.0, 1.45, 0.0)).unwrap();
        assert!((3.0..30.0).contains(&peak), "{peak:.1} s at the peak");
    }

    #[test]
    fn bad_thermal_data_is_refused_by_name() {
        let bad = MotorThermal {
            max_winding_c: 20.0,
            ..MotorThermal::default()
        };
        assert!(matches!(
            MotorHeat::cold(bad, Vector3::repeat(0.3)),
            Err(InvalidValue::OutOfRange {
                name: "max_winding_c",
                ..
            })
        ));
        let zero = MotorThermal {
            winding_time_constant_s: 0.0,
            ..MotorThermal::default()
        };
        assert!(MotorHeat::cold(zero, Vector3::repeat(0.3)).is_err());
    }
}
