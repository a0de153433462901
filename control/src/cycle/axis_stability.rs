//! One Cartesian axis of the held arm as a discrete-time linear system at the control
//! period, for judging gains before they run: a mass (the arm's effective Cartesian mass)
//! under the law's spring gamma Km and damper Dm, the damper acting on the velocity the
//! controller estimates (a backward difference through a low-pass, or the model-based
//! observer with a model that may not know the payload), the force held over the period
//! (zero-order hold) and applied one period late (a free-running plant takes the command
//! at its next tick), and the Git update (32) every T_it. Gravity is left out: it is a
//! constant the model and u carry, not a dynamic.

use nalgebra::{Complex, Matrix6, SMatrix, Schur};

type Matrix7 = SMatrix<f64, 7, 7>;

/// The velocity estimator on the axis, as the rules model it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum AxisEstimator {
    /// Backward difference through a first-order low-pass with this alpha.
    LowPass { alpha: f64 },
    /// The observer's correction gains [l_q, l_v, l_a] and the mass its model believes.
    Observer { gains: [f64; 3], model_mass_kg: f64 },
}

/// The axis and the law's numbers on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AxisLoop {
    pub mass_kg: f64,
    pub period_s: f64,
    pub estimator: AxisEstimator,
    /// gamma Km: the spring the arm feels.
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
    /// gamma eta Km: how much of the spring's force one iteration adds to u.
    pub learning_gain_n_per_m: f64,
    /// T_it in periods.
    pub samples_per_iteration: u64,
}

/// How the loop's poles sit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Poles {
    /// The largest |z|: below 1 is asymptotically stable.
    pub spectral_radius: f64,
    /// The smallest damping ratio of a pole, from s = ln(z) / Ts.
    pub min_damping_ratio: f64,
}

/// State [x, v, s1, s2, s3, F_applied, u]; x = 0 is the set-point. The estimator's
/// states s: for the low-pass [x_prev, v_filtered, unused], for the observer
/// [x_hat, v_hat, a_hat]. Row `v_est` gives the velocity estimate after this period's
/// reading as a combination of the state.
fn step_matrix(a: &AxisLoop, learning_gain: f64) -> Matrix7 {
    let (m, t, k, d) = (
        a.mass_kg,
        a.period_s,
        a.stiffness_n_per_m,
        a.damping_n_s_per_m,
    );
    let mut rows = Matrix7::zeros();
    // x' = x + T v + T^2 / (2 m) F_applied; v' = v + T / m F_applied
    rows[(0, 0)] = 1.0;
    rows[(0, 1)] = t;
    rows[(0, 5)] = t * t / (2.0 * m);
    rows[(1, 1)] = 1.0;
    rows[(1, 5)] = t / m;
    // The estimator's states after reading x (this period's sample).
    let mut v_est = nalgebra::RowSVector::<f64, 7>::zeros();
    match a.estimator {
        AxisEstimator::LowPass { alpha } => {
            // x_prev' = x; v_f' = (1 - alpha) v_f + alpha (x - x_prev) / T
            rows[(2, 0)] = 1.0;
            v_est[0] = alpha / t;
            v_est[2] = -alpha / t;
            v_est[3] = 1.0 - alpha;
        }
        AxisEstimator::Observer {
            gains: [lq, lv, la],
            model_mass_kg: mh,
        } => {
            // Predicted from the force last sent (F_applied) over the model's mass, then
            // corrected by the residual r = x - x_pred.
            let mut x_pred = nalgebra::RowSVector::<f64, 7>::zeros();
            x_pred[2] = 1.0;
            x_pred[3] = t;
            x_pred[4] = t * t / 2.0;
            x_pred[5] = t * t / (2.0 * mh);
            let mut v_pred = nalgebra::RowSVector::<f64, 7>::zeros();
            v_pred[3] = 1.0;
            v_pred[4] = t;
            v_pred[5] = t / mh;
            let mut residual = -x_pred;
            residual[0] += 1.0;
            let x_hat = x_pred + residual * lq;
            v_est = v_pred + residual * lv;
            let mut a_hat = residual * la;
            a_hat[4] += 1.0;
            rows.set_row(2, &x_hat);
            rows.set_row(4, &a_hat);
        }
    }
    rows.set_row(3, &v_est);
    // F_applied' = -K x - D v_est + u
    let mut force = -v_est * d;
    force[0] -= k;
    force[6] += 1.0;
    rows.set_row(5, &force);
    // u' = u + gamma eta Km (0 - x) when an iteration closes
    rows[(6, 0)] = -learning_gain;
    rows[(6, 6)] = 1.0;
    rows
}

/// Eigenvalues of a small matrix, or None if the iteration did not converge (a matrix
/// with non-finite entries never reaches here).
fn eigenvalues6(m: Matrix6<f64>) -> Option<[Complex<f64>; 6]> {
    let schur = Schur::try_new(m, 1e-14, 10_000)?;
    let e = schur.complex_eigenvalues();
    Some(std::array::from_fn(|i| e[i]))
}

fn eigenvalues7(m: Matrix7) -> Option<[Complex<f64>; 7]> {
    let schur = Schur::try_new(m, 1e-14, 10_000)?;
    let e = schur.complex_eigenvalues();
    Some(std::array::from_fn(|i| e[i]))
}

fn finite<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

impl AxisLoop {
    /// The arm under the spring and damper alone (u held): the mechanical poles.
    pub fn mechanical(&self) -> Option<Poles> {
        let a: Matrix6<f64> = step_matrix(self, 0.0).fixed_view::<6, 6>(0, 0).into_owned();
        if !finite(&a) {
            return None;
        }
        let eig = eigenvalues6(a)?;
        let mut poles = Poles {
            spectral_radius: 0.0,
            min_damping_ratio: 1.0,
        };
        for z in eig {
            let r = z.norm();
            poles.spectral_radius = poles.spectral_radius.max(r);
            // z = 0 (the delay, the backward difference, an unused state) is dead-beat:
            // nothing to ring.
            if r < 1e-12 {
                continue;
            }
            let (re, im) = (r.ln(), z.im.atan2(z.re));
            let s_norm = (re * re + im * im).sqrt();
            if s_norm > 0.0 {
                poles.min_damping_ratio = poles.min_damping_ratio.min(-re / s_norm);
            }
        }
        Some(poles)
    }

    /// The spectral radius of one whole learning iteration: T_it - 1 periods with u held,
    /// then the period that updates it. Below 1, u and the error contract from one
    /// iteration to the next: what the paper's certificate is a sufficient condition for.
    pub fn learning_radius(&self) -> Option<f64> {
        let hold = step_matrix(self, 0.0);
        let update = step_matrix(self, self.learning_gain_n_per_m);
        if !finite(&update) {
            return None;
        }
        // hold^(n - 1) by squaring: T_it may be many periods.
        let mut n = self.samples_per_iteration.saturating_sub(1);
        let mut power = Matrix7::identity();
        let mut base = hold;
        while n > 0 {
            if n & 1 == 1 {
                power = base * power;
            }
            base = base * base;
            n >>= 1;
        }
        let one_iteration = update * power;
        if !finite(&one_iteration) {
            return None;
        }
        let eig = eigenvalues7(one_iteration)?;
        Some(eig.iter().map(|z| z.norm()).fold(0.0, f64::max))
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    fn observer_axis(hz: f64, mass_kg: f64, model_mass_kg: f64) -> Poles {
        let gains = crate::velocity::observer_gains_at("observer_hz", hz, 0.001).unwrap();
        AxisLoop {
            mass_kg,
            period_s: 0.001,
            estimator: AxisEstimator::Observer {
                gains,
                model_mass_kg,
            },
            stiffness_n_per_m: 200.0,
            damping_n_s_per_m: 2.0,
            learning_gain_n_per_m: 0.0,
            samples_per_iteration: 1,
        }
        .mechanical()
        .unwrap()
    }

    /// Table I's least damped gains (Km = 200, Dm = 2) on the heaviest mass the rules
    /// assume (0.84 kg). With the model right, the observer's bandwidth hardly moves the
    /// arm's poles (separation); with the 0.6 kg tool unknown to it, the quiet 8 Hz
    /// leaves the hold under-damped, which is why the rules check that case at the
    /// tracking gains.
    #[test]
    fn with_the_model_right_the_observers_bandwidth_leaves_the_arms_damping() {
        let (quiet, tracking) = (
            observer_axis(8.0, 0.8368, 0.8368),
            observer_axis(40.0, 0.8368, 0.8368),
        );
        assert!((quiet.min_damping_ratio - tracking.min_damping_ratio).abs() < 0.001);
        assert!(quiet.min_damping_ratio > 0.065, "{quiet:?}");
        let unknown_tool = observer_axis(8.0, 0.8368, 0.237);
        assert!(unknown_tool.spectral_radius < 1.0);
        assert!(unknown_tool.min_damping_ratio < 0.035, "{unknown_tool:?}");
        assert!(observer_axis(40.0, 0.8368, 0.237).min_damping_ratio > 0.06);
    }
}
