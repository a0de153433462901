//! Joint velocity from quantised joint angles: the plant speaks encoder counts and has no
//! tachometer. Three estimators, chosen by measurement (docs/control.md, "Velocity from
//! encoder counts"): a low-pass backward difference, first-order adaptive windowing and
//! a model-based observer.

mod foaw;
mod low_pass;
mod observer;

pub use foaw::AdaptiveWindow;
pub use low_pass::{DEFAULT_VELOCITY_CUTOFF_HZ, VelocityFilter};
#[cfg(test)]
pub(crate) use observer::gains_at as observer_gains_at;
pub use observer::{ModelObserver, ObserverBandwidths};

use crate::error::ControlError;
use nalgebra::Vector3;
use steady_model::PhantomModel;
use steady_model::validate::positive;

/// The observer's bandwidths and band by default: docs/control.md has the comparison
/// behind them. Within two counts of the prediction a reading is quantisation.
pub const DEFAULT_OBSERVER_QUIET_HZ: f64 = 8.0;
pub const DEFAULT_OBSERVER_INTERACTION_HZ: f64 = 30.0;
pub const DEFAULT_OBSERVER_TRACKING_HZ: f64 = 120.0;
pub const DEFAULT_OBSERVER_BAND_COUNTS: f64 = 2.0;
/// FOAW's longest window by default, samples, and its band: one count, since the true
/// angle is anywhere within a count and two readings' errors differ by up to one.
pub const DEFAULT_FOAW_WINDOW: usize = 32;
pub const DEFAULT_FOAW_BAND_COUNTS: f64 = 1.0;

/// What one reading gives an estimator.
#[derive(Debug, Clone, Copy)]
pub struct VelocityInput<'a> {
    pub q_rad: &'a Vector3<f64>,
    /// Periods since the previous reading (1 unless samples were missed).
    pub periods: u32,
    /// The torque the motors held meanwhile: the observer predicts the motion from it.
    pub tau_applied_nm: &'a Vector3<f64>,
    /// What the controller believes of the arm, and the tool Git has learned (u_y / g).
    pub model: &'a PhantomModel,
    pub carried_kg: f64,
}

/// Which estimator, with its parameters. Bands are in encoder counts: the controller
/// turns them into angles with its encoders' resolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VelocityEstimation {
    /// Backward difference through a first-order low-pass at `cutoff_hz`.
    LowPass { cutoff_hz: f64 },
    /// FOAW over at most `max_window` samples, each within `band_counts` of the line.
    AdaptiveWindow { max_window: usize, band_counts: f64 },
    /// The model-based observer: the residual within `band_counts` of its prediction
    /// corrects with poles at the quiet bandwidth (the interaction one with pHRI on),
    /// what lies beyond at the tracking one.
    Observer {
        bandwidths: ObserverBandwidths,
        band_counts: f64,
    },
}

impl Default for VelocityEstimation {
    /// What steadyd and the lab run: the comparison in docs/control.md chose it.
    fn default() -> Self {
        Self::observer()
    }
}

impl VelocityEstimation {
    pub fn low_pass() -> Self {
        Self::LowPass {
            cutoff_hz: DEFAULT_VELOCITY_CUTOFF_HZ,
        }
    }

    pub fn adaptive_window() -> Self {
        Self::adaptive_window_of(DEFAULT_FOAW_WINDOW)
    }

    pub fn adaptive_window_of(max_window: usize) -> Self {
        Self::AdaptiveWindow {
            max_window,
            band_counts: DEFAULT_FOAW_BAND_COUNTS,
        }
    }

    pub fn observer() -> Self {
        Self::Observer {
            bandwidths: ObserverBandwidths {
                quiet_hz: DEFAULT_OBSERVER_QUIET_HZ,
                interaction_hz: DEFAULT_OBSERVER_INTERACTION_HZ,
                tracking_hz: DEFAULT_OBSERVER_TRACKING_HZ,
            },
            band_counts: DEFAULT_OBSERVER_BAND_COUNTS,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Self::LowPass { .. } => "low-pass",
            Self::AdaptiveWindow { .. } => "foaw",
            Self::Observer { .. } => "observer",
        }
    }

    pub fn validate(
        &self,
        period_s: f64,
        encoder_resolution_rad: &Vector3<f64>,
    ) -> Result<(), ControlError> {
        VelocityEstimator::new(self, period_s, encoder_resolution_rad).map(|_| ())
    }
}

/// The estimator running in the controller. Held inline (the window's ring is 1.5 KiB):
/// the controller lives once, and a box would be an allocation on every clone.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum VelocityEstimator {
    LowPass(VelocityFilter),
    AdaptiveWindow(AdaptiveWindow),
    Observer(ModelObserver),
}

impl VelocityEstimator {
    pub fn new(
        estimation: &VelocityEstimation,
        period_s: f64,
        encoder_resolution_rad: &Vector3<f64>,
    ) -> Result<Self, ControlError> {
        for r in encoder_resolution_rad.iter() {
            positive("encoder_resolution_rad", *r)?;
        }
        Ok(match *estimation {
            VelocityEstimation::LowPass { cutoff_hz } => {
                Self::LowPass(VelocityFilter::new(cutoff_hz, period_s)?)
            }
            VelocityEstimation::AdaptiveWindow {
                max_window,
                band_counts,
            } => {
                positive("foaw_band_counts", band_counts)?;
                Self::AdaptiveWindow(AdaptiveWindow::new(
                    max_window,
                    encoder_resolution_rad * band_counts,
                    period_s,
                )?)
            }
            VelocityEstimation::Observer {
                bandwidths,
                band_counts,
            } => {
                positive("observer_band_counts", band_counts)?;
                Self::Observer(ModelObserver::new(
                    bandwidths,
                    encoder_resolution_rad * band_counts,
                    period_s,
                )?)
            }
        })
    }

    #[inline]
    pub fn update(&mut self, input: &VelocityInput) -> Vector3<f64> {
        match self {
            Self::LowPass(f) => f.update(input.q_rad, input.periods),
            Self::AdaptiveWindow(w) => w.update(input.q_rad, input.periods),
            Self::Observer(o) => o.update(input),
        }
    }

    /// pHRI on or off (only the observer's gains depend on it).
    pub fn set_interaction(&mut self, interacting: bool) {
        if let Self::Observer(o) = self {
            o.set_interaction(interacting);
        }
    }

    pub fn reset(&mut self) {
        match self {
            Self::LowPass(f) => f.reset(),
            Self::AdaptiveWindow(w) => w.reset(),
            Self::Observer(o) => o.reset(),
        }
    }

    pub fn velocity(&self) -> Vector3<f64> {
        match self {
            Self::LowPass(f) => *f.velocity(),
            Self::AdaptiveWindow(w) => *w.velocity(),
            Self::Observer(o) => o.velocity(),
        }
    }
}
