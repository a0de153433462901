//! Eigenvalues of a symmetric 3x3 matrix in closed form, and the singular values they
//! give. The rules of `cycle::combination` and the certificate sample the model at a
//! few hundred poses; nalgebra's iterative decompositions there were a quarter of a
//! one-second lab run, for numbers a closed form gives to within rounding.

use nalgebra::Matrix3;

/// The smallest and largest eigenvalue of the symmetric `m` (its upper triangle is
/// read), by the trigonometric solution of the characteristic cubic (O. K. Smith,
/// "Eigenvalues of a symmetric 3x3 matrix", Comm. ACM 4(4), 1961). Absolute error of a
/// few ulps of the largest eigenvalue's magnitude.
pub fn symmetric_eigenvalue_range(m: &Matrix3<f64>) -> (f64, f64) {
    let (a00, a11, a22) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let (a01, a02, a12) = (m[(0, 1)], m[(0, 2)], m[(1, 2)]);
    let off = a01 * a01 + a02 * a02 + a12 * a12;
    if off == 0.0 {
        // Diagonal: its entries, exactly. This also covers a multiple of I, whose spread
        // below is 0 and would make the angle 0/0.
        return (a00.min(a11).min(a22), a00.max(a11).max(a22));
    }
    let mean = (a00 + a11 + a22) / 3.0;
    let (d0, d1, d2) = (a00 - mean, a11 - mean, a22 - mean);
    let spread = ((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * off) / 6.0).sqrt();
    // det((m - mean I) / spread) / 2 is the cosine of three times the angle.
    let det =
        d0 * (d1 * d2 - a12 * a12) - a01 * (a01 * d2 - a12 * a02) + a02 * (a01 * a12 - d1 * a02);
    let half_det = (det / (2.0 * spread * spread * spread)).clamp(-1.0, 1.0);
    let angle = half_det.acos() / 3.0;
    let largest = mean + 2.0 * spread * angle.cos();
    let smallest = mean + 2.0 * spread * (angle + std::f64::consts::TAU / 3.0).cos();
    (smallest, largest)
}

/// The smallest and largest singular value of `m`: the square roots of the range of
/// mᵀm's eigenvalues (rounding can take the smallest a hair below zero: clamped).
pub fn singular_value_range(m: &Matrix3<f64>) -> (f64, f64) {
    let (lo, hi) = symmetric_eigenvalue_range(&(m.transpose() * m));
    (lo.max(0.0).sqrt(), hi.max(0.0).sqrt())
}

/// The spectral norm ||m||_2, the largest singular value.
pub fn spectral_norm(m: &Matrix3<f64>) -> f64 {
    singular_value_range(m).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn matrix(entries: [f64; 9]) -> Matrix3<f64> {
        Matrix3::from_row_slice(&entries)
    }

    fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
    }

    #[test]
    fn diagonal_and_repeated_eigenvalues() {
        let d = Matrix3::from_diagonal(&nalgebra::Vector3::new(3.0, -1.0, 2.0));
        assert_eq!(symmetric_eigenvalue_range(&d), (-1.0, 3.0));
        assert_eq!(
            symmetric_eigenvalue_range(&(2.5 * Matrix3::identity())),
            (2.5, 2.5)
        );
        // Two equal eigenvalues (1, 1, 4): the cubic's double root.
        let m = matrix([2.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 2.0]);
        let (lo, hi) = symmetric_eigenvalue_range(&m);
        assert!(
            (lo - 1.0).abs() < 1e-14 && (hi - 4.0).abs() < 1e-14,
            "{lo} {hi}"
        );
    }

    #[test]
    fn a_singular_matrix_has_a_zero_singular_value() {
        let m = matrix([1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0]);
        let (lo, hi) = singular_value_range(&m);
        let svd = m.svd(false, false).singular_values;
        assert!(lo < 1e-7, "{lo}");
        assert!((hi - svd.max()).abs() < 1e-12 * svd.max(), "{hi}");
    }

    proptest! {
        #[test]
        fn matches_nalgebras_decompositions(
            entries in prop::array::uniform9(-10.0f64..10.0),
            scale in prop::sample::select(vec![1e-3, 1.0, 1e3]),
        ) {
            let m = matrix(entries) * scale;
            let sym = (m + m.transpose()) * 0.5;
            let (lo, hi) = symmetric_eigenvalue_range(&sym);
            let (e_lo, e_hi) = range_of(sym.symmetric_eigenvalues().iter().copied());
            let tol = 1e-12 * e_lo.abs().max(e_hi.abs()).max(f64::MIN_POSITIVE);
            prop_assert!((lo - e_lo).abs() <= tol, "smallest {} vs {}", lo, e_lo);
            prop_assert!((hi - e_hi).abs() <= tol, "largest {} vs {}", hi, e_hi);

            let (s_lo, s_hi) = singular_value_range(&m);
            let (v_lo, v_hi) = range_of(m.svd(false, false).singular_values.iter().copied());
            // Through mᵀm the smallest is exact to eps ||m||^2 / sigma_min, not eps ||m||.
            prop_assert!((s_hi - v_hi).abs() <= 1e-12 * v_hi, "largest {} vs {}", s_hi, v_hi);
            let lo_tol = 1e-7 * v_hi;
            prop_assert!((s_lo - v_lo).abs() <= lo_tol, "smallest {} vs {}", s_lo, v_lo);
        }
    }
}
