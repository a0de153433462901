//! Which combinations of values may run: one set of rules, checked on the daemon's
//! configuration when it is read and on every command the cycle applies.
//!
//! - points (set-points, transition targets, the square's extent) inside the safety
//!   monitor's workspace box less `WORKSPACE_MARGIN_M`;
//! - moves whose peak speed and force, from the reference's own profile and the model,
//!   use at most `LIMIT_FRACTION` of the monitor's limits; a faster one is refused with
//!   the shortest duration that would be accepted (refused, not lengthened: the user
//!   chose the duration, and a move that silently takes longer is somewhere else when
//!   the user expects it to have arrived);
//! - gains for which the held arm, as a discrete-time loop at the control period over
//!   the arm's effective Cartesian mass (axis_stability.rs), is stable with a damping ratio
//!   of at least `MIN_DAMPING_RATIO`, whose spring gamma Km is within the stiffness limit,
//!   and whose Km meets the convergence certificate's stiffness condition for the
//!   heaviest payload the learned term may carry;
//! - learning parameters for which one iteration contracts on that loop (the property
//!   the certificate is a sufficient condition for) and whose force rate stays within the
//!   monitor's torque rate;
//! - safety limits no higher than the PHANTOM's ratings.

use super::axis_stability::{AxisEstimator, AxisLoop};
use super::limits::CommandLimits;
pub use super::refused_combination::Unsafe;
use crate::certificate::gravity_gradient_norm;
use crate::git::samples_per_iteration;
use crate::reference::{ConcaveSquare, Reference};
use crate::safety::SafetyLimits;
use crate::spectrum::{spectral_norm, symmetric_eigenvalue_range};
use crate::{
    ControlError, ControllerConfig, GitConfig, GravityCompensation, ImpedanceGains,
    VelocityEstimation,
};
use nalgebra::Vector3;
use steady_model::{JointLimits, PhantomModel, PoseTerms};

/// Points must stay this far inside the box: a hold's error and a transition's overshoot
/// of a few millimetres must not trip the workspace fault.
pub const WORKSPACE_MARGIN_M: f64 = 0.005;
/// A commanded motion may use half the speed and force limits: the other half is for
/// what the motion does not know of (the learned force, a hand, the tracking error).
pub const LIMIT_FRACTION: f64 = 0.5;
/// Table I's increased-stiffness gains (Km = 200, Dm = 2) are the least damped the paper
/// runs: about 0.09 with the heaviest payload the default learning bound allows. Below
/// 0.05 a hold rings for tens of periods of its own frequency after any bump.
pub const MIN_DAMPING_RATIO: f64 = 0.05;
/// Km at least this many times the certificate's alpha.
pub const STIFFNESS_MARGIN: f64 = 1.5;
/// The PHANTOM Premium 1.5A's marketed peak force, N (docs/references.md).
pub const RATED_FORCE_N: f64 = 8.5;
/// Grid points per axis over the box where the model is sampled.
const SAMPLES_PER_AXIS: usize = 7;

/// The model's numbers the rules need, found once over the workspace box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combination {
    safety: SafetyLimits,
    max_stiffness_n_per_m: f64,
    period_s: f64,
    /// The model-based observer's quiet, interaction and tracking gains, where it is the
    /// estimator.
    observer_gains: Option<[[f64; 3]; 3]>,
    /// How far the velocity estimate lags: 1 / (2 pi f) of the low-pass or the observer,
    /// half the longest window of FOAW.
    velocity_lag_s: f64,
    /// The bare arm's lightest effective Cartesian mass and the heaviest with the payload.
    mass_min_kg: f64,
    mass_max_kg: f64,
    /// The heaviest payload: the weight the learned term may carry.
    payload_kg: f64,
    /// The certificate's alpha for that payload, and the largest sigma(J), over the box.
    alpha: f64,
    jacobian_norm_max_m: f64,
}

/// At the pose of `pose` (`model`'s at one q: J and M from one set of trig).
fn effective_mass_range(model: &PhantomModel, pose: &PoseTerms) -> Option<(f64, f64)> {
    let j_inv = pose.jacobian.try_inverse()?;
    let lambda = j_inv.transpose() * model.mass_matrix_at(pose) * j_inv;
    Some(symmetric_eigenvalue_range(&lambda))
}

/// How far each estimator's velocity lags a motion, s.
fn velocity_lag_s(velocity: &VelocityEstimation, period_s: f64) -> f64 {
    match *velocity {
        VelocityEstimation::LowPass { cutoff_hz } => 1.0 / (std::f64::consts::TAU * cutoff_hz),
        VelocityEstimation::Observer { bandwidths, .. } => {
            1.0 / (std::f64::consts::TAU * bandwidths.quiet_hz)
        }
        VelocityEstimation::AdaptiveWindow { max_window, .. } => max_window as f64 * period_s / 2.0,
    }
}

impl Combination {
    /// Samples the model over the monitor's box (within the default box: the paper
    /// figures' far limits are not a region of the arm) at the reachable, non-singular
    /// points inside the joint limits.
    pub fn new(
        model: &PhantomModel,
        safety: &SafetyLimits,
        controller: &ControllerConfig,
        limits: &CommandLimits,
    ) -> Result<Self, ControlError> {
        let rated = SafetyLimits::default();
        let lo = safety.workspace_min_m.sup(&rated.workspace_min_m);
        let hi = safety.workspace_max_m.inf(&rated.workspace_max_m);
        let g = model.gravity_mps2();
        let carried_n = controller
            .git
            .bound_n()
            .unwrap_or(safety.learned_force_max_n)
            .min(safety.learned_force_max_n)
            .min(safety.force_max_n)
            .min(RATED_FORCE_N);
        let payload_kg = carried_n / g;
        let bare = model.with_payload(0.0)?;
        let loaded = model.with_payload(payload_kg)?;
        let arm_too = controller.git.compensation() == GravityCompensation::LearnedOnly;
        let joints = JointLimits::default();
        let (mut mass_min, mut mass_max) = (f64::INFINITY, 0.0_f64);
        let (mut alpha, mut j_max) = (0.0_f64, 0.0_f64);
        let n = SAMPLES_PER_AXIS;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let t = |idx: usize| idx as f64 / (n - 1) as f64;
                    let x = lo + (hi - lo).component_mul(&Vector3::new(t(i), t(j), t(k)));
                    let Ok(q) = bare.inverse_kinematics(&x) else {
                        continue;
                    };
                    if !joints.contains(&q) {
                        continue;
                    }
                    // The singularity measure, J and M at q from one set of trig calls.
                    let pose = bare.pose_terms(&q);
                    if pose.singularity_measure < crate::workspace::MIN_SINGULARITY_MEASURE {
                        continue;
                    }
                    let Some((m_lo, m_hi)) = effective_mass_range(&bare, &pose) else {
                        continue;
                    };
                    mass_min = mass_min.min(m_lo);
                    mass_max = mass_max.max(m_hi);
                    alpha = alpha.max(gravity_gradient_norm(&loaded, &bare, arm_too, &pose.trig));
                    let sigma = spectral_norm(&pose.jacobian);
                    j_max = j_max.max(sigma);
                }
            }
        }
        if !mass_min.is_finite() {
            return Err(ControlError::Workspace(
                "the workspace box holds no reachable point away from the joint limits and singularities"
                    .into(),
            ));
        }
        Ok(Self {
            safety: *safety,
            max_stiffness_n_per_m: limits.max_stiffness_n_per_m,
            period_s: controller.period_s,
            observer_gains: match controller.velocity {
                VelocityEstimation::Observer { bandwidths, .. } => {
                    Some(bandwidths.gains(controller.period_s)?)
                }
                _ => None,
            },
            velocity_lag_s: velocity_lag_s(&controller.velocity, controller.period_s),
            mass_min_kg: mass_min,
            mass_max_kg: mass_max + payload_kg,
            payload_kg,
            alpha,
            jacobian_norm_max_m: j_max,
        })
    }

    /// The lightest and heaviest effective Cartesian mass, kg.
    pub fn mass_range_kg(&self) -> (f64, f64) {
        (self.mass_min_kg, self.mass_max_kg)
    }

    /// The heaviest payload the rules assume, kg, and the certificate's alpha for it.
    pub fn payload_kg(&self) -> f64 {
        self.payload_kg
    }

    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// A point the arm may be sent to: inside the box less the margin.
    pub fn point(&self, name: &'static str, x_m: &Vector3<f64>) -> Result<(), Unsafe> {
        for axis in 0..3 {
            let (min_m, max_m) = (
                self.safety.workspace_min_m[axis],
                self.safety.workspace_max_m[axis],
            );
            let v = x_m[axis];
            if !(v >= min_m + WORKSPACE_MARGIN_M && v <= max_m - WORKSPACE_MARGIN_M) {
                return Err(Unsafe::OutsideBox {
                    name,
                    axis,
                    value_m: v,
                    min_m,
                    max_m,
                    margin_m: WORKSPACE_MARGIN_M,
                });
            }
        }
        Ok(())
    }

    /// The peak force a motion with these peaks asks of the law: the inertia of the
    /// heaviest effective mass, the damper acting on the velocity estimate's lag, and the
    /// spring on the position the arm lags by the same time.
    fn motion_force_n(&self, gains: &ImpedanceGains, gamma: f64, v: f64, a: f64) -> f64 {
        let dm = gains.damping_n_s_per_m().max();
        let k = gamma * gains.stiffness_n_per_m().max();
        a * (self.mass_max_kg + dm * self.velocity_lag_s) + k * v * self.velocity_lag_s
    }

    /// A move to `to_m` from `from_m` over `over_s` (0: a step of the set-point).
    pub fn transition(
        &self,
        from_m: &Vector3<f64>,
        to_m: &Vector3<f64>,
        over_s: f64,
        gains: &ImpedanceGains,
        gamma: f64,
    ) -> Result<(), Unsafe> {
        self.point("set-point", to_m)?;
        let d = (to_m - from_m).norm();
        let f = LIMIT_FRACTION;
        let (v_max, f_max) = (
            f * self.safety.speed_max_m_per_s,
            f * self.safety.force_max_n,
        );
        let k = gamma * gains.stiffness_n_per_m().max();
        let dm = gains.damping_n_s_per_m().min();
        // The quintic's peaks: 15/8 d / T at the middle, 10 / sqrt(3) d / T^2 at a quarter.
        const PEAK_V: f64 = 1.875;
        let peak_a = 10.0 / 3.0_f64.sqrt();
        let (speed, force) = if over_s > 0.0 {
            let v = PEAK_V * d / over_s;
            let a = peak_a * d / (over_s * over_s);
            (v, self.motion_force_n(gains, gamma, v, a))
        } else {
            // A step: the spring takes the whole distance at once; the speed it reaches is
            // bounded by the energy (d sqrt(K / m)) and by the damper (K d / Dm).
            let v = (d * (k / self.mass_min_kg).sqrt()).min(k * d / dm);
            (v, k * d)
        };
        if speed <= v_max && force <= f_max {
            return Ok(());
        }
        // The shortest quintic: speed alone gives T_v; the force is A / T^2 + B / T.
        let t_v = PEAK_V * d / v_max;
        let dm_max = gains.damping_n_s_per_m().max();
        let a_coef = peak_a * d * (self.mass_max_kg + dm_max * self.velocity_lag_s);
        let b_coef = PEAK_V * d * k * self.velocity_lag_s;
        let t_f = (b_coef + (b_coef * b_coef + 4.0 * f_max * a_coef).sqrt()) / (2.0 * f_max);
        let shortest_s = (t_v.max(t_f) * 1e3).ceil() / 1e3;
        Err(Unsafe::Motion {
            name: if over_s > 0.0 {
                "a move"
            } else {
                "a set-point step"
            },
            distance_m: d,
            over_s,
            peak_speed_m_per_s: speed,
            speed_max_m_per_s: self.safety.speed_max_m_per_s,
            peak_force_n: force,
            force_max_n: self.safety.force_max_n,
            fraction: f,
            shortest_s,
        })
    }

    /// A learned force replaced in a hold: `change_n` is new minus running. The spring
    /// takes the change at once, as it takes a set-point step of |change| / (gamma Km),
    /// so the change is held to that step's bounds (a 5 N load at Table I's 38.44 N/m is
    /// a 130 mm step, refused as that step is).
    pub fn learned_force_step(
        &self,
        change_n: &Vector3<f64>,
        gains: &ImpedanceGains,
        gamma: f64,
    ) -> Result<(), Unsafe> {
        let force = change_n.norm();
        let k = gamma * gains.stiffness_n_per_m().min();
        let dm = gains.damping_n_s_per_m().min();
        let d = force / k;
        let v = (d * (k / self.mass_min_kg).sqrt()).min(k * d / dm);
        let f = LIMIT_FRACTION;
        let (v_max, f_max) = (
            f * self.safety.speed_max_m_per_s,
            f * self.safety.force_max_n,
        );
        if v <= v_max && force <= f_max {
            return Ok(());
        }
        Err(Unsafe::LearnedForceStep {
            change_n: force,
            distance_m: d,
            peak_speed_m_per_s: v,
            speed_max_m_per_s: self.safety.speed_max_m_per_s,
            force_max_n: self.safety.force_max_n,
            fraction: f,
        })
    }

    /// The concave square: its extent inside the box, its peaks within the fraction.
    pub fn square(
        &self,
        square: &ConcaveSquare,
        gains: &ImpedanceGains,
        gamma: f64,
    ) -> Result<(), Unsafe> {
        const SAMPLES: usize = 64;
        let (mut v, mut a) = (0.0_f64, 0.0_f64);
        for k in 0..SAMPLES {
            let s = square.sample(square.period_s() * k as f64 / SAMPLES as f64);
            self.point("the square", &s.x_m)?;
            v = v.max(s.v_m_per_s.norm());
            a = a.max(s.a_m_per_s2.norm());
        }
        let force = self.motion_force_n(gains, gamma, v, a);
        let f = LIMIT_FRACTION;
        if v <= f * self.safety.speed_max_m_per_s && force <= f * self.safety.force_max_n {
            return Ok(());
        }
        // Speed scales as 1 / period, force at most as 1 / period (the spring's lag term)
        // plus 1 / period^2: scale the period until both fit.
        let scale = (v / (f * self.safety.speed_max_m_per_s))
            .max((force / (f * self.safety.force_max_n)).sqrt())
            .max(force / (f * self.safety.force_max_n));
        Err(Unsafe::Motion {
            name: "the square",
            distance_m: 2.0 * square.radius_m(),
            over_s: square.period_s(),
            peak_speed_m_per_s: v,
            speed_max_m_per_s: self.safety.speed_max_m_per_s,
            peak_force_n: force,
            force_max_n: self.safety.force_max_n,
            fraction: f,
            shortest_s: (square.period_s() * scale * 1e3).ceil() / 1e3,
        })
    }

    /// Gains and learning parameters that may run together.
    pub fn gains(&self, gains: &ImpedanceGains, git: &GitConfig) -> Result<(), Unsafe> {
        let gamma = git.gamma();
        for axis in 0..3 {
            let km = gains.stiffness_n_per_m()[axis];
            let dm = gains.damping_n_s_per_m()[axis];
            if gamma * km > self.max_stiffness_n_per_m {
                return Err(Unsafe::EffectiveStiffness {
                    gamma,
                    stiffness_n_per_m: km,
                    limit_n_per_m: self.max_stiffness_n_per_m,
                });
            }
            let min_km = STIFFNESS_MARGIN * self.alpha;
            if km.is_nan() || km < min_km {
                return Err(Unsafe::TooSoft {
                    stiffness_n_per_m: km,
                    min_n_per_m: min_km,
                    alpha: self.alpha,
                    payload_kg: self.payload_kg,
                });
            }
            for mass_kg in [self.mass_min_kg, self.mass_max_kg] {
                let (estimators, n) = self.axis_estimators(mass_kg);
                for estimator in &estimators[..n] {
                    self.axis(mass_kg, *estimator, km, dm, git)?;
                }
            }
        }
        let n = samples_per_iteration(git.t_it_s(), self.period_s).unwrap_or(1);
        let t_it_s = n as f64 * self.period_s;
        let rate_n_per_s = git.eta() / t_it_s * self.safety.force_max_n;
        let limit_n_per_s = self.safety.torque_rate_max_nm_per_s / self.jacobian_norm_max_m;
        // NaN-safe: a rate that is not a number is refused too.
        let within = rate_n_per_s <= limit_n_per_s;
        if !within {
            return Err(Unsafe::LearningRate {
                eta: git.eta(),
                t_it_s: git.t_it_s(),
                rate_n_per_s,
                limit_n_per_s,
            });
        }
        Ok(())
    }

    /// The estimator as the axis model has it: the linear systems that must each pass.
    /// FOAW's window is not linear: it is taken at its longest, as the low-pass whose time
    /// constant is half that window (the same lag). The observer's model carries the
    /// payload Git has learned, so on a hold both its quiet and its tracking gains see the
    /// right mass; a tool not yet learned is a model wrong by the whole payload, whose
    /// readings leave the quiet band within a few periods (an unknown 0.6 kg accelerates
    /// the arm by metres per second squared): that case is checked at the tracking gains.
    fn axis_estimators(&self, mass_kg: f64) -> ([AxisEstimator; 4], usize) {
        match self.observer_gains {
            None => {
                let low_pass = AxisEstimator::LowPass {
                    alpha: 1.0 - (-self.period_s / self.velocity_lag_s).exp(),
                };
                ([low_pass; 4], 1)
            }
            Some([quiet, interaction, tracking]) => {
                let observer = |gains, model_mass_kg| AxisEstimator::Observer {
                    gains,
                    model_mass_kg,
                };
                let unlearned_kg = (mass_kg - self.payload_kg).max(self.mass_min_kg);
                let n = if mass_kg >= self.mass_max_kg { 4 } else { 3 };
                (
                    [
                        observer(quiet, mass_kg),
                        observer(interaction, mass_kg),
                        observer(tracking, mass_kg),
                        observer(tracking, unlearned_kg),
                    ],
                    n,
                )
            }
        }
    }

    fn axis(
        &self,
        mass_kg: f64,
        estimator: AxisEstimator,
        km: f64,
        dm: f64,
        git: &GitConfig,
    ) -> Result<(), Unsafe> {
        let gamma = git.gamma();
        let axis = AxisLoop {
            mass_kg,
            period_s: self.period_s,
            estimator,
            stiffness_n_per_m: gamma * km,
            damping_n_s_per_m: dm,
            learning_gain_n_per_m: gamma * git.eta() * km,
            samples_per_iteration: samples_per_iteration(git.t_it_s(), self.period_s).unwrap_or(1),
        };
        let unstable = |spectral_radius| Unsafe::Unstable {
            stiffness_n_per_m: km,
            damping_n_s_per_m: dm,
            gamma,
            mass_kg,
            spectral_radius,
        };
        let poles = axis.mechanical().ok_or(unstable(f64::INFINITY))?;
        let stable = poles.spectral_radius < 1.0;
        if !stable {
            return Err(unstable(poles.spectral_radius));
        }
        let damped = poles.min_damping_ratio >= MIN_DAMPING_RATIO;
        if !damped {
            return Err(Unsafe::Underdamped {
                stiffness_n_per_m: km,
                damping_n_s_per_m: dm,
                gamma,
                mass_kg,
                damping_ratio: poles.min_damping_ratio,
                min_damping_ratio: MIN_DAMPING_RATIO,
            });
        }
        if git.eta() > 0.0 {
            let r = axis.learning_radius().unwrap_or(f64::INFINITY);
            let contracts = r < 1.0;
            if !contracts {
                return Err(Unsafe::LearningDiverges {
                    eta: git.eta(),
                    gamma,
                    t_it_s: git.t_it_s(),
                    mass_kg,
                    spectral_radius: r,
                });
            }
        }
        Ok(())
    }

    /// Safety limits no higher than the PHANTOM's ratings (SafetyLimits::default: the
    /// motors' torques through the capstans, the marketed 8.5 N, and the monitor's own
    /// ceilings for the box, the speed and the torque rate; the motors' thermal data as
    /// the datasheet gives them): a site may
    /// tighten them, never loosen them.
    pub fn rated(limits: &SafetyLimits) -> Result<(), Unsafe> {
        let r = SafetyLimits::default();
        let above = |name, value: f64, rating: f64| {
            if value <= rating {
                Ok(())
            } else {
                Err(Unsafe::AboveRating {
                    name,
                    value,
                    rating,
                })
            }
        };
        for j in 0..3 {
            above(
                "continuous_torque_nm",
                limits.torque.continuous_nm[j],
                r.torque.continuous_nm[j],
            )?;
            above(
                "peak_torque_nm",
                limits.torque.peak_nm[j],
                r.torque.peak_nm[j],
            )?;
            if limits.workspace_min_m[j] < r.workspace_min_m[j] {
                return Err(Unsafe::BoxBeyondRating {
                    name: "workspace_min_m",
                    axis: j,
                    value_m: limits.workspace_min_m[j],
                    rating_m: r.workspace_min_m[j],
                });
            }
            if limits.workspace_max_m[j] > r.workspace_max_m[j] {
                return Err(Unsafe::BoxBeyondRating {
                    name: "workspace_max_m",
                    axis: j,
                    value_m: limits.workspace_max_m[j],
                    rating_m: r.workspace_max_m[j],
                });
            }
        }
        if limits.thermal != r.thermal {
            return Err(Unsafe::AboveRating {
                name: "motor thermal data",
                value: limits.thermal.max_winding_c,
                rating: r.thermal.max_winding_c,
            });
        }
        above("force_max_n", limits.force_max_n, RATED_FORCE_N)?;
        above(
            "speed_max_m_per_s",
            limits.speed_max_m_per_s,
            r.speed_max_m_per_s,
        )?;
        // u is a force the motors must produce: no more than the force limit.
        above(
            "learned_force_max_n",
            limits.learned_force_max_n,
            limits.force_max_n,
        )?;
        above(
            "torque_rate_max_nm_per_s",
            limits.torque_rate_max_nm_per_s,
            r.torque_rate_max_nm_per_s,
        )?;
        Ok(())
    }
}
