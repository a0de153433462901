//! A model-based velocity observer: each period it predicts the arm's motion from the
//! model and the torque the motors were sent, then corrects angle, velocity and an
//! unmodelled acceleration (a tool's weight, friction, a hand) by how far the encoder
//! reading lies from the prediction. A count's step then moves the velocity by a small
//! gain instead of by a whole count per period, and a commanded motion is seen without
//! waiting for the counts to pile up.
//!
//! Per joint the error dynamics are those of an alpha-beta-gamma tracker with a triple
//! pole at z = exp(-2 pi f Ts); the model only feeds the prediction forward, so an
//! error in it is carried by the acceleration state and never biases the velocity in a
//! steady state. Two bandwidths: the part of a reading's residual within `band_rad` of the
//! prediction is quantisation and corrects at the quiet one; what lies beyond, the model
//! is missing (a tool just attached, a hand), and it corrects at the tracking one, which
//! catches up within a few periods. The rules (combination.rs) check the loop at both.

use super::VelocityInput;
use crate::error::ControlError;
use nalgebra::{Matrix3, Vector3};
use steady_model::JointTrig;
#[cfg(test)]
use steady_model::PhantomModel;
use steady_model::validate::{InvalidValue, positive};

/// Past this many periods (the stale fault has latched long before) nothing is
/// predicted: the estimate starts again from the reading, with the mean velocity since
/// the last one.
const MAX_PREDICTED_PERIODS: u32 = 64;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelObserver {
    period_s: f64,
    /// Correction gains for angle, velocity and unmodelled acceleration: within the band
    /// on a hold and with pHRI on, and beyond the band.
    hold_gains: [f64; 3],
    interaction_gains: [f64; 3],
    tracking_gains: [f64; 3],
    /// pHRI is on: the hand is the unmodelled force, and the band corrects faster.
    interacting: bool,
    band_rad: Vector3<f64>,
    /// None until the first reading.
    state: Option<ObserverState>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct ObserverState {
    q_rad: Vector3<f64>,
    qd_rad_per_s: Vector3<f64>,
    unmodelled_rad_per_s2: Vector3<f64>,
}

/// The gains [l_q, l_v, l_a] that put the three poles of the corrected error dynamics
/// (I - L C) A at z = `pole` (Ackermann's formula for the pair (A, C A)).
fn triple_pole_gains(pole: f64, period_s: f64) -> Option<[f64; 3]> {
    let t = period_s;
    #[rustfmt::skip]
    let a = Matrix3::new(
        1.0, t, t * t / 2.0,
        0.0, 1.0, t,
        0.0, 0.0, 1.0,
    );
    let c = nalgebra::RowVector3::new(1.0, 0.0, 0.0);
    let ca = c * a;
    let observability = Matrix3::from_rows(&[ca, ca * a, ca * a * a]);
    let shifted = a - Matrix3::identity() * pole;
    let l = shifted * shifted * shifted * observability.try_inverse()? * Vector3::z();
    Some([l.x, l.y, l.z])
}

/// The gains for three poles at `bandwidth_hz`, or why not.
pub(crate) fn gains_at(
    name: &'static str,
    bandwidth_hz: f64,
    period_s: f64,
) -> Result<[f64; 3], ControlError> {
    positive(name, bandwidth_hz)?;
    positive("period_s", period_s)?;
    let out_of_range = InvalidValue::OutOfRange {
        name,
        value: bandwidth_hz,
        reason: "must be below the Nyquist frequency 1 / (2 period_s)",
    };
    if bandwidth_hz * period_s >= 0.5 {
        return Err(out_of_range.into());
    }
    let pole = (-std::f64::consts::TAU * bandwidth_hz * period_s).exp();
    Ok(triple_pole_gains(pole, period_s).ok_or(out_of_range)?)
}

/// The observer's three bandwidths, Hz: within the band on a hold (`quiet`) and with
/// pHRI on (`interaction`), and beyond the band (`tracking`), in that order or equal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObserverBandwidths {
    pub quiet_hz: f64,
    pub interaction_hz: f64,
    pub tracking_hz: f64,
}

impl ObserverBandwidths {
    /// The gains of each, checked in order.
    pub(crate) fn gains(&self, period_s: f64) -> Result<[[f64; 3]; 3], ControlError> {
        let quiet = gains_at("observer_quiet_hz", self.quiet_hz, period_s)?;
        let interaction = gains_at("observer_interaction_hz", self.interaction_hz, period_s)?;
        let tracking = gains_at("observer_tracking_hz", self.tracking_hz, period_s)?;
        for (name, value, reason, below) in [
            (
                "observer_interaction_hz",
                self.interaction_hz,
                "must be at least observer_quiet_hz",
                self.interaction_hz < self.quiet_hz,
            ),
            (
                "observer_tracking_hz",
                self.tracking_hz,
                "must be at least observer_interaction_hz",
                self.tracking_hz < self.interaction_hz,
            ),
        ] {
            if below {
                return Err(InvalidValue::OutOfRange {
                    name,
                    value,
                    reason,
                }
                .into());
            }
        }
        Ok([quiet, interaction, tracking])
    }
}

impl ModelObserver {
    /// `band_rad` per joint: how far from the prediction a reading may lie and still be
    /// taken as quantisation (a few counts).
    pub fn new(
        bandwidths: ObserverBandwidths,
        band_rad: Vector3<f64>,
        period_s: f64,
    ) -> Result<Self, ControlError> {
        let [hold_gains, interaction_gains, tracking_gains] = bandwidths.gains(period_s)?;
        for b in band_rad.iter() {
            positive("observer_band_rad", *b)?;
        }
        Ok(Self {
            period_s,
            hold_gains,
            interaction_gains,
            tracking_gains,
            interacting: false,
            band_rad,
            state: None,
        })
    }

    /// pHRI on or off: within the band the hand, not quantisation, is what the readings
    /// mostly show, and a slow correction would let the estimate run past the arm as the
    /// hand eases off (more damping, more effort for the surgeon). Bumpless: the state is
    /// kept, only the gains change.
    pub fn set_interaction(&mut self, interacting: bool) {
        self.interacting = interacting;
    }

    /// One reading. The learned tool's mass enters the prediction, its weight does not:
    /// the learned force moves with every tracking error, and a weight that moved with it
    /// would be an acceleration the model invents; the tool's real, constant weight the
    /// acceleration state carries exactly.
    #[inline]
    pub fn update(&mut self, input: &VelocityInput) -> Vector3<f64> {
        let VelocityInput {
            q_rad,
            periods,
            tau_applied_nm,
            model,
            carried_kg,
        } = *input;
        let Some(s) = self.state.as_mut() else {
            self.state = Some(ObserverState {
                q_rad: *q_rad,
                qd_rad_per_s: Vector3::zeros(),
                unmodelled_rad_per_s2: Vector3::zeros(),
            });
            return Vector3::zeros();
        };
        if periods > MAX_PREDICTED_PERIODS {
            let mean = (q_rad - s.q_rad) / (periods as f64 * self.period_s);
            *s = ObserverState {
                q_rad: *q_rad,
                qd_rad_per_s: mean,
                unmodelled_rad_per_s2: Vector3::zeros(),
            };
            return mean;
        }
        let trig = JointTrig::new(&s.q_rad);
        let mut with_tool = *model;
        if with_tool
            .set_payload_kg(model.payload_kg() + carried_kg.max(0.0))
            .is_err()
        {
            with_tool = *model;
        }
        let terms = with_tool.forward_dynamics_terms_at(&trig, &s.qd_rad_per_s);
        let tool_weight_nm = with_tool.gravity_at(&trig) - model.gravity_at(&trig);
        // A model that cannot be solved at this pose predicts no acceleration of its own;
        // the unmodelled term still follows the readings.
        let modelled = terms
            .mass
            .solve(&(tau_applied_nm - (terms.bias - tool_weight_nm)))
            .filter(|a| a.iter().all(|v| v.is_finite()))
            .unwrap_or_default();
        let t = self.period_s;
        for _ in 0..periods.max(1) {
            let accel = modelled + s.unmodelled_rad_per_s2;
            s.q_rad += s.qd_rad_per_s * t + accel * (t * t / 2.0);
            s.qd_rad_per_s += accel * t;
        }
        let residual = q_rad - s.q_rad;
        for joint in 0..3 {
            // The residual within the band corrects at the quiet gains, only what lies
            // beyond it at the tracking gains: the correction grows continuously with the
            // residual. A switch of all of it at the band's edge made a kick of tens of
            // mN m each time a reading crossed it, and the arm a relay that buzzed.
            let r = residual[joint];
            let band = self.band_rad[joint];
            let within = r.clamp(-band, band);
            let beyond = r - within;
            let quiet = if self.interacting {
                &self.interaction_gains
            } else {
                &self.hold_gains
            };
            let gain = |k: usize| within * quiet[k] + beyond * self.tracking_gains[k];
            s.q_rad[joint] += gain(0);
            s.qd_rad_per_s[joint] += gain(1);
            s.unmodelled_rad_per_s2[joint] += gain(2);
        }
        s.qd_rad_per_s
    }

    pub fn reset(&mut self) {
        self.state = None;
    }

    pub fn velocity(&self) -> Vector3<f64> {
        self.state.map_or_else(Vector3::zeros, |s| s.qd_rad_per_s)
    }

    /// The acceleration the model did not predict, rad/s^2 per joint.
    pub fn unmodelled_rad_per_s2(&self) -> Vector3<f64> {
        self.state
            .map_or_else(Vector3::zeros, |s| s.unmodelled_rad_per_s2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bands(quiet_hz: f64, tracking_hz: f64) -> ObserverBandwidths {
        ObserverBandwidths {
            quiet_hz,
            interaction_hz: quiet_hz,
            tracking_hz,
        }
    }

    fn input<'a>(
        model: &'a PhantomModel,
        q_rad: &'a Vector3<f64>,
        tau_applied_nm: &'a Vector3<f64>,
    ) -> VelocityInput<'a> {
        VelocityInput {
            q_rad,
            periods: 1,
            tau_applied_nm,
            model,
            carried_kg: 0.0,
        }
    }

    /// The corrected error dynamics have their three poles where asked: the
    /// characteristic polynomial of (I - L C) A is (z - p)^3.
    #[test]
    fn the_gains_place_a_triple_pole() {
        let (t, p) = (0.001, 0.9);
        let [lq, lv, la] = triple_pole_gains(p, t).unwrap();
        #[rustfmt::skip]
        let a = Matrix3::new(1.0, t, t * t / 2.0, 0.0, 1.0, t, 0.0, 0.0, 1.0);
        let l = Vector3::new(lq, lv, la);
        let closed = (Matrix3::identity() - l * nalgebra::RowVector3::new(1.0, 0.0, 0.0)) * a;
        // For a 3x3 matrix: z^3 - tr z^2 + (sum of principal minors) z - det.
        let tr = closed.trace();
        let minors = closed[(0, 0)] * closed[(1, 1)] - closed[(0, 1)] * closed[(1, 0)]
            + closed[(0, 0)] * closed[(2, 2)]
            - closed[(0, 2)] * closed[(2, 0)]
            + closed[(1, 1)] * closed[(2, 2)]
            - closed[(1, 2)] * closed[(2, 1)];
        assert!((tr - 3.0 * p).abs() < 1e-9, "trace {tr}");
        assert!((minors - 3.0 * p * p).abs() < 1e-9, "minors {minors}");
        assert!((closed.determinant() - p * p * p).abs() < 1e-9);
    }

    /// A steady unmodelled torque (a tool the model does not know) leaves no velocity
    /// error once settled: the acceleration state carries it.
    #[test]
    fn an_unmodelled_constant_load_leaves_no_velocity_bias() {
        let model = PhantomModel::default();
        let mut obs = ModelObserver::new(bands(8.0, 40.0), Vector3::repeat(2.3e-4), 0.001).unwrap();
        let q = Vector3::new(0.0, 0.3, 0.4);
        // The arm held still by a torque the observer is told is zero beyond gravity: the
        // hold's own torque is unmodelled force.
        let tau = model.gravity(&q) + Vector3::new(0.0, 0.2, -0.1);
        let mut v = Vector3::zeros();
        for _ in 0..2000 {
            v = obs.update(&input(&model, &q, &tau));
        }
        assert!(v.norm() < 1e-9, "{v}");
        assert!(obs.unmodelled_rad_per_s2().norm() > 1.0);
    }

    /// A ramp in angle read exactly: the estimate converges on its rate.
    #[test]
    fn a_ramp_is_tracked_without_lag_once_settled() {
        let model = PhantomModel::default();
        let mut obs = ModelObserver::new(bands(8.0, 40.0), Vector3::repeat(2.3e-4), 0.001).unwrap();
        let rate = Vector3::new(0.2, -0.1, 0.3);
        let q0 = Vector3::new(0.0, 0.3, 0.4);
        let mut v = Vector3::zeros();
        for k in 0..3000 {
            let q = q0 + rate * (k as f64 * 0.001);
            v = obs.update(&input(&model, &q, &model.gravity(&q)));
        }
        assert!((v - rate).norm() < 1e-3, "{v}");
    }

    /// A count's step (quantisation) moves the velocity by the quiet gain; of a reading
    /// ten counts off the prediction (a tool just attached), the eight beyond the band
    /// move it by the tracking gain. Across the band's edge the correction is continuous:
    /// no kick when a reading crosses it.
    #[test]
    fn the_residual_beyond_the_band_corrects_at_the_tracking_bandwidth() {
        let (count, period_s) = (1.153e-4, 0.001);
        let model = PhantomModel::default();
        let q = Vector3::new(0.0, 0.3, 0.4);
        let correction = |counts: f64| {
            let mut obs =
                ModelObserver::new(bands(8.0, 40.0), Vector3::repeat(2.0 * count), period_s)
                    .unwrap();
            let hold = model.gravity(&q);
            obs.update(&input(&model, &q, &hold));
            obs.update(&input(
                &model,
                &(q + Vector3::repeat(counts * count)),
                &hold,
            ))
            .x
        };
        let quiet = gains_at("q", 8.0, period_s).unwrap()[1];
        let tracking = gains_at("t", 40.0, period_s).unwrap()[1];
        assert!(tracking > 10.0 * quiet, "{tracking} against {quiet}");
        let near = |got: f64, want: f64| (got - want).abs() < 1e-9 * want.abs().max(1.0);
        assert!(near(correction(1.0), quiet * count), "{}", correction(1.0));
        let ten = (2.0 * quiet + 8.0 * tracking) * count;
        assert!(
            near(correction(10.0), ten),
            "{} against {ten}",
            correction(10.0)
        );
        let (inside, outside) = (correction(1.999), correction(2.001));
        assert!(
            (outside - inside).abs() < 0.01 * tracking * count,
            "a kick of {} rad/s at the band's edge",
            outside - inside
        );
    }

    #[test]
    fn bandwidths_past_nyquist_or_out_of_order_are_refused_with_the_value() {
        let band = Vector3::repeat(2.3e-4);
        let e = ModelObserver::new(bands(8.0, 600.0), band, 0.001).unwrap_err();
        assert!(e.to_string().contains("600"), "{e}");
        assert!(ModelObserver::new(bands(0.0, 40.0), band, 0.001).is_err());
        let e = ModelObserver::new(bands(20.0, 10.0), band, 0.001).unwrap_err();
        assert!(e.to_string().contains("observer_tracking_hz"), "{e}");
        let slower_hand = ObserverBandwidths {
            interaction_hz: 4.0,
            ..bands(8.0, 40.0)
        };
        let e = ModelObserver::new(slower_hand, band, 0.001).unwrap_err();
        assert!(e.to_string().contains("observer_interaction_hz = 4"), "{e}");
        assert!(
            ModelObserver::new(bands(8.0, 40.0), Vector3::new(1e-4, 0.0, 1e-4), 0.001).is_err()
        );
    }

    /// With pHRI on, the band corrects at the interaction bandwidth; off, at the quiet
    /// one again.
    #[test]
    fn phri_corrects_within_the_band_at_the_interaction_bandwidth() {
        let (count, period_s) = (1.153e-4, 0.001);
        let model = PhantomModel::default();
        let q = Vector3::new(0.0, 0.3, 0.4);
        let hold = model.gravity(&q);
        let bandwidths = ObserverBandwidths {
            quiet_hz: 8.0,
            interaction_hz: 30.0,
            tracking_hz: 120.0,
        };
        let one_count = |interacting: bool| {
            let mut obs =
                ModelObserver::new(bandwidths, Vector3::repeat(2.0 * count), period_s).unwrap();
            obs.set_interaction(true);
            obs.set_interaction(interacting);
            obs.update(&input(&model, &q, &hold));
            obs.update(&input(&model, &(q + Vector3::repeat(count)), &hold))
                .x
                / count
        };
        let quiet = gains_at("q", 8.0, period_s).unwrap()[1];
        let hand = gains_at("h", 30.0, period_s).unwrap()[1];
        assert!((one_count(false) - quiet).abs() < 1e-6 * quiet);
        assert!((one_count(true) - hand).abs() < 1e-6 * hand);
    }
}
