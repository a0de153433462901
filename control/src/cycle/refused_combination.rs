//! Why a combination of values was refused: each names the values, the limit and the
//! reason. Copy, and displays without allocating, so the RT thread can reply with it.

/// A combination of values that would fault the arm, or hold it badly, if it ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unsafe {
    /// A point (set-point, transition target, the square's extent) outside the safety
    /// monitor's workspace box less the margin.
    OutsideBox {
        name: &'static str,
        axis: usize,
        value_m: f64,
        min_m: f64,
        max_m: f64,
        margin_m: f64,
    },
    /// A move whose peak speed or force would use more than `fraction` of the safety
    /// limits; `shortest_s` is the shortest duration that would be accepted.
    Motion {
        name: &'static str,
        distance_m: f64,
        over_s: f64,
        peak_speed_m_per_s: f64,
        speed_max_m_per_s: f64,
        peak_force_n: f64,
        force_max_n: f64,
        fraction: f64,
        shortest_s: f64,
    },
    /// gamma Km, the spring the arm feels, above `[limits] max_stiffness_n_per_m`.
    EffectiveStiffness {
        gamma: f64,
        stiffness_n_per_m: f64,
        limit_n_per_m: f64,
    },
    /// Km below the certificate's stiffness condition for the heaviest payload.
    TooSoft {
        stiffness_n_per_m: f64,
        min_n_per_m: f64,
        alpha: f64,
        payload_kg: f64,
    },
    /// The held arm's discrete-time loop is not stable at the control period.
    Unstable {
        stiffness_n_per_m: f64,
        damping_n_s_per_m: f64,
        gamma: f64,
        mass_kg: f64,
        spectral_radius: f64,
    },
    Underdamped {
        stiffness_n_per_m: f64,
        damping_n_s_per_m: f64,
        gamma: f64,
        mass_kg: f64,
        damping_ratio: f64,
        min_damping_ratio: f64,
    },
    /// One learning iteration does not contract.
    LearningDiverges {
        eta: f64,
        gamma: f64,
        t_it_s: f64,
        mass_kg: f64,
        spectral_radius: f64,
    },
    /// eta / T_it times the force limit: faster than the torque rate the monitor allows.
    LearningRate {
        eta: f64,
        t_it_s: f64,
        rate_n_per_s: f64,
        limit_n_per_s: f64,
    },
    /// A safety limit above the PHANTOM's rating (or the monitor's ceiling).
    AboveRating {
        name: &'static str,
        value: f64,
        rating: f64,
    },
    /// A change of the learned force in a hold: the spring takes the difference at once,
    /// as it takes a set-point step of `distance_m` = |change| / (gamma Km), and it is
    /// bounded as that step is.
    LearnedForceStep {
        change_n: f64,
        distance_m: f64,
        peak_speed_m_per_s: f64,
        speed_max_m_per_s: f64,
        force_max_n: f64,
        fraction: f64,
    },
    /// A workspace box edge outside the largest box steadyd allows.
    BoxBeyondRating {
        name: &'static str,
        axis: usize,
        value_m: f64,
        rating_m: f64,
    },
}

const AXES: [char; 3] = ['x', 'y', 'z'];

/// A user's number as they would write it: 1e-300, not 302 digits.
struct Num(f64);

impl core::fmt::Display for Num {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let v = self.0;
        if v != 0.0 && v.is_finite() && !(1e-3..1e7).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

impl core::fmt::Display for Unsafe {
    /// One line that fits a reply's 120 bytes, the values and the limit first.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Self::OutsideBox {
                name,
                axis,
                value_m,
                min_m,
                max_m,
                margin_m,
            } => write!(
                f,
                "{name} {} = {:.1} mm is outside the workspace box [{:.1}, {:.1}] mm less {:.0} mm",
                AXES[axis.min(2)],
                value_m * 1e3,
                min_m * 1e3,
                max_m * 1e3,
                margin_m * 1e3
            ),
            Self::Motion {
                name,
                distance_m,
                over_s,
                peak_speed_m_per_s,
                speed_max_m_per_s,
                peak_force_n,
                force_max_n,
                fraction,
                shortest_s,
            } => write!(
                f,
                "{name} of {:.1} mm over {} s: shortest accepted {shortest_s:.3} s ({peak_speed_m_per_s:.3} m/s, \
                 {peak_force_n:.2} N; {:.0} % of {speed_max_m_per_s}, {force_max_n})",
                distance_m * 1e3,
                Num(over_s),
                fraction * 100.0
            ),
            Self::LearnedForceStep {
                change_n,
                distance_m,
                peak_speed_m_per_s,
                speed_max_m_per_s,
                force_max_n,
                fraction,
            } => write!(
                f,
                "learned force change {change_n:.2} N = a {:.1} mm set-point step ({peak_speed_m_per_s:.3} m/s; \
                 {:.0} % of {speed_max_m_per_s} m/s, {force_max_n} N): change it in smaller steps",
                distance_m * 1e3,
                fraction * 100.0
            ),
            Self::EffectiveStiffness {
                gamma,
                stiffness_n_per_m,
                limit_n_per_m,
            } => write!(
                f,
                "gamma = {} times km = {} is {} N/m, above max_stiffness_n_per_m = {limit_n_per_m}",
                Num(gamma),
                Num(stiffness_n_per_m),
                Num(gamma * stiffness_n_per_m)
            ),
            Self::TooSoft {
                stiffness_n_per_m,
                min_n_per_m,
                alpha,
                payload_kg,
            } => write!(
                f,
                "km = {} is below {min_n_per_m:.3} N/m, the certificate's 1.5 alpha = 1.5 x {alpha:.3} for {payload_kg:.3} kg",
                Num(stiffness_n_per_m)
            ),
            Self::Unstable {
                stiffness_n_per_m,
                damping_n_s_per_m,
                gamma,
                mass_kg,
                spectral_radius,
            } => write!(
                f,
                "km = {}, dm = {}, gamma = {}: the hold is unstable (pole radius {spectral_radius:.4} >= 1 at {mass_kg:.4} kg)",
                Num(stiffness_n_per_m),
                Num(damping_n_s_per_m),
                Num(gamma)
            ),
            Self::Underdamped {
                stiffness_n_per_m,
                damping_n_s_per_m,
                gamma,
                mass_kg,
                damping_ratio,
                min_damping_ratio,
            } => write!(
                f,
                "km = {}, dm = {}, gamma = {}: the hold is under-damped (ratio {} < {min_damping_ratio} at {mass_kg:.4} kg)",
                Num(stiffness_n_per_m),
                Num(damping_n_s_per_m),
                Num(gamma),
                Num(damping_ratio)
            ),
            Self::LearningDiverges {
                eta,
                gamma,
                t_it_s,
                mass_kg,
                spectral_radius,
            } => write!(
                f,
                "eta = {}, gamma = {}, t_it_s = {}: the learning diverges (radius {spectral_radius:.4} >= 1 at {mass_kg:.4} kg)",
                Num(eta),
                Num(gamma),
                Num(t_it_s)
            ),
            Self::LearningRate {
                eta,
                t_it_s,
                rate_n_per_s,
                limit_n_per_s,
            } => write!(
                f,
                "eta = {} every t_it_s = {}: u changes up to {rate_n_per_s:.0} N/s, above the torque rate's {limit_n_per_s:.0} N/s",
                Num(eta),
                Num(t_it_s)
            ),
            Self::AboveRating {
                name,
                value,
                rating,
            } => write!(
                f,
                "{name} = {} is above the PHANTOM's rating {rating}: a limit may be lowered, not raised",
                Num(value)
            ),
            Self::BoxBeyondRating {
                name,
                axis,
                value_m,
                rating_m,
            } => write!(
                f,
                "{name} {} = {} m is outside the largest workspace box ({rating_m} m)",
                AXES[axis.min(2)],
                Num(value_m)
            ),
        }
    }
}
