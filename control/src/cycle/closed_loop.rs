//! One Cartesian axis of the held arm as a discrete-time linear system at the control
//! period, for judging gains before they run: a mass (the arm's effective Cartesian mass)
//! under the law's spring gamma Km and damper Dm, the damper acting on the velocity the
//! controller estimates (backward difference + the first-order low-pass), the force held
//! over the period (zero-order hold) and applied one period late (a free-running plant
//! takes the command at its next tick), and the Git update (32) every T_it. Gravity is
//! left out: it is a constant the model and u carry, not a dynamic.

use nalgebra::{Complex, Matrix5, Matrix6, Schur};

/// The axis and the law's numbers on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct AxisLoop {
    pub mass_kg: f64,
    pub period_s: f64,
    /// The velocity filter's alpha = 1 - exp(-2 pi fc Ts).
    pub filter_alpha: f64,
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

/// State [x, v, x_prev, v_filtered, F_applied, u]; x = 0 is the set-point.
fn step_matrix(a: &AxisLoop, learning_gain: f64) -> Matrix6<f64> {
    let (m, t, al, k, d) = (
        a.mass_kg,
        a.period_s,
        a.filter_alpha,
        a.stiffness_n_per_m,
        a.damping_n_s_per_m,
    );
    #[rustfmt::skip]
    let rows = Matrix6::new(
        // x' = x + T v + T^2 / (2 m) F_applied
        1.0, t, 0.0, 0.0, t * t / (2.0 * m), 0.0,
        // v' = v + T / m F_applied
        0.0, 1.0, 0.0, 0.0, t / m, 0.0,
        // x_prev' = x
        1.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        // v_f' = (1 - alpha) v_f + alpha (x - x_prev) / T
        al / t, 0.0, -al / t, 1.0 - al, 0.0, 0.0,
        // F_applied' = -K x - D v_f' + u
        -k - d * al / t, 0.0, d * al / t, -d * (1.0 - al), 0.0, 1.0,
        // u' = u + gamma eta Km (0 - x) when an iteration closes
        -learning_gain, 0.0, 0.0, 0.0, 0.0, 1.0,
    );
    rows
}

/// Eigenvalues of a small matrix, or None if the iteration did not converge (a matrix
/// with non-finite entries never reaches here).
fn eigenvalues5(m: Matrix5<f64>) -> Option<[Complex<f64>; 5]> {
    let schur = Schur::try_new(m, 1e-14, 10_000)?;
    let e = schur.complex_eigenvalues();
    Some([e[0], e[1], e[2], e[3], e[4]])
}

fn eigenvalues6(m: Matrix6<f64>) -> Option<[Complex<f64>; 6]> {
    let schur = Schur::try_new(m, 1e-14, 10_000)?;
    let e = schur.complex_eigenvalues();
    Some([e[0], e[1], e[2], e[3], e[4], e[5]])
}

fn finite<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}

impl AxisLoop {
    /// The arm under the spring and damper alone (u held): the mechanical poles.
    pub fn mechanical(&self) -> Option<Poles> {
        let a = step_matrix(self, 0.0).fixed_view::<5, 5>(0, 0).into_owned();
        if !finite(&a) {
            return None;
        }
        let eig = eigenvalues5(a)?;
        let mut poles = Poles {
            spectral_radius: 0.0,
            min_damping_ratio: 1.0,
        };
        for z in eig {
            let r = z.norm();
            poles.spectral_radius = poles.spectral_radius.max(r);
            // z = 0 (the delay, the backward difference) is dead-beat: nothing to ring.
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
        let mut power = Matrix6::identity();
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
        let eig = eigenvalues6(one_iteration)?;
        Some(eig.iter().map(|z| z.norm()).fold(0.0, f64::max))
    }
}
