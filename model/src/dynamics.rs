//! M(q), C(q, qd) and G(q) of the arm alone, from coefficients computed once.

use crate::kinematics::JointTrig;
use crate::params::PhantomParams;
use nalgebra::{Matrix3, Vector3};

/// The short-hands of the Cavusoglu model, folded into constants once per parameter set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmDynamics {
    m11_const: f64,
    /// A / 8, B / 8 and K of the spec.
    a8: f64,
    b8: f64,
    k: f64,
    m22: f64,
    m33: f64,
    /// G2 = g2 cos q2, G3 = g3 sin q3 (both negative: the arm is over-counterbalanced).
    g2: f64,
    g3: f64,
    params: PhantomParams,
}

impl ArmDynamics {
    pub fn new(p: &PhantomParams) -> Self {
        let (l1, l2, l3) = (p.l1_m, p.l2_m, p.l3_m);
        let (ma, mc) = (p.mass_a_kg, p.mass_c_kg);
        let (ia, ic, ibe, idf) = (p.inertia_a, p.inertia_c, p.inertia_be, p.inertia_df);
        let k = l1 * (l2 * ma + l3 * mc);
        let a = 4.0 * ibe.yy - 4.0 * ibe.zz + 4.0 * ic.yy - 4.0 * ic.zz + l1 * l1 * (4.0 * ma + mc);
        let b = -4.0 * ia.yy + 4.0 * ia.zz - 4.0 * idf.yy
            + 4.0 * idf.zz
            + l2 * l2 * ma
            + 4.0 * l3 * l3 * mc;
        let m11_const = (4.0 * ia.yy
            + 4.0 * ia.zz
            + 8.0 * p.inertia_base_yy
            + 4.0 * ibe.yy
            + 4.0 * ibe.zz
            + 4.0 * ic.yy
            + 4.0 * ic.zz
            + 4.0 * idf.yy
            + 4.0 * idf.zz
            + 4.0 * l1 * l1 * ma
            + l2 * l2 * ma
            + l1 * l1 * mc
            + 4.0 * l3 * l3 * mc)
            / 8.0;
        let g = p.gravity_mps2;
        Self {
            m11_const,
            a8: a / 8.0,
            b8: b / 8.0,
            k,
            m22: ibe.xx + ic.xx + l1 * l1 * ma + l1 * l1 * mc / 4.0,
            m33: ia.xx + idf.xx + l2 * l2 * ma / 4.0 + l3 * l3 * mc,
            g2: 0.5 * g * (2.0 * l1 * ma + 2.0 * p.l5_m * p.mass_be_kg + l1 * mc),
            g3: 0.5 * g * (l2 * ma + 2.0 * l3 * mc - 2.0 * p.l6_m * p.mass_df_kg),
            params: *p,
        }
    }

    pub fn params(&self) -> &PhantomParams {
        &self.params
    }

    #[inline]
    pub fn mass_matrix(&self, t: &JointTrig) -> Matrix3<f64> {
        // cos 2a = 1 - 2 sin^2 a: saves two trig calls on the hot path.
        let cos_2q2 = 1.0 - 2.0 * t.s2 * t.s2;
        let cos_2q3 = 1.0 - 2.0 * t.s3 * t.s3;
        let m11 = self.m11_const + self.a8 * cos_2q2 - self.b8 * cos_2q3 + self.k * t.c2 * t.s3;
        let m23 = -0.5 * self.k * t.s23;
        Matrix3::new(m11, 0.0, 0.0, 0.0, self.m22, m23, 0.0, m23, self.m33)
    }

    /// dM/dq_i for i = 1, 2, 3 (dM/dq1 is zero: nothing depends on the base angle).
    #[inline]
    pub fn mass_matrix_partials(&self, t: &JointTrig) -> [Matrix3<f64>; 3] {
        let sin_2q2 = 2.0 * t.s2 * t.c2;
        let sin_2q3 = 2.0 * t.s3 * t.c3;
        let dm11_dq2 = -2.0 * self.a8 * sin_2q2 - self.k * t.s2 * t.s3;
        let dm11_dq3 = 2.0 * self.b8 * sin_2q3 + self.k * t.c2 * t.c3;
        let dm23_dq2 = -0.5 * self.k * t.c23;
        let dm23_dq3 = 0.5 * self.k * t.c23;
        let d2 = Matrix3::new(dm11_dq2, 0.0, 0.0, 0.0, 0.0, dm23_dq2, 0.0, dm23_dq2, 0.0);
        let d3 = Matrix3::new(dm11_dq3, 0.0, 0.0, 0.0, 0.0, dm23_dq3, 0.0, dm23_dq3, 0.0);
        [Matrix3::zeros(), d2, d3]
    }

    /// Coriolis/centrifugal matrix from the Christoffel symbols of M, so that
    /// Mdot - 2C is skew-symmetric (the published C32 has the wrong sign).
    #[inline]
    pub fn coriolis_matrix(&self, t: &JointTrig, qd: &Vector3<f64>) -> Matrix3<f64> {
        christoffel(&self.mass_matrix_partials(t), qd)
    }

    /// C(q, qd) qd in closed form, without building C: Mdot qd - 1/2 d/dq (qd^T M qd).
    /// Only M11(q2, q3) and M23(q2 - q3) vary, which makes this a handful of products.
    #[inline]
    pub fn coriolis_torque(&self, t: &JointTrig, qd: &Vector3<f64>) -> Vector3<f64> {
        let sin_2q2 = 2.0 * t.s2 * t.c2;
        let sin_2q3 = 2.0 * t.s3 * t.c3;
        let dm11_dq2 = -2.0 * self.a8 * sin_2q2 - self.k * t.s2 * t.s3;
        let dm11_dq3 = 2.0 * self.b8 * sin_2q3 + self.k * t.c2 * t.c3;
        // dM23/dq2 = -dM23/dq3 = -K/2 cos(q2 - q3).
        let dm23 = -0.5 * self.k * t.c23;
        let (w1, w2, w3) = (qd.x, qd.y, qd.z);
        let m11_dot = dm11_dq2 * w2 + dm11_dq3 * w3;
        let m23_dot = dm23 * (w2 - w3);
        Vector3::new(
            m11_dot * w1,
            m23_dot * w3 - 0.5 * dm11_dq2 * w1 * w1 - dm23 * w2 * w3,
            m23_dot * w2 - 0.5 * dm11_dq3 * w1 * w1 + dm23 * w2 * w3,
        )
    }

    /// C(q, qd) v in closed form, for any v (the feed-forward C qd_d of a moving
    /// reference): with the Christoffel C, C v = 1/2 [Mdot(qd) v + Mdot(v) qd - w] where
    /// w_k = qd^T (dM/dq_k) v, and Mdot(x) = sum_i dM/dq_i x_i.
    #[inline]
    pub fn coriolis_product(
        &self,
        t: &JointTrig,
        qd: &Vector3<f64>,
        v: &Vector3<f64>,
    ) -> Vector3<f64> {
        let sin_2q2 = 2.0 * t.s2 * t.c2;
        let sin_2q3 = 2.0 * t.s3 * t.c3;
        let a2 = -2.0 * self.a8 * sin_2q2 - self.k * t.s2 * t.s3;
        let a3 = 2.0 * self.b8 * sin_2q3 + self.k * t.c2 * t.c3;
        let d = -0.5 * self.k * t.c23;
        // Mdot(x) has entries (1,1) = a2 x2 + a3 x3 and (2,3) = (3,2) = d (x2 - x3).
        let m11_dot_qd = a2 * qd.y + a3 * qd.z;
        let m11_dot_v = a2 * v.y + a3 * v.z;
        let m23_dot_qd = d * (qd.y - qd.z);
        let m23_dot_v = d * (v.y - v.z);
        let cross = d * (qd.y * v.z + qd.z * v.y);
        Vector3::new(
            0.5 * (m11_dot_qd * v.x + m11_dot_v * qd.x),
            0.5 * (m23_dot_qd * v.z + m23_dot_v * qd.z - a2 * qd.x * v.x - cross),
            0.5 * (m23_dot_qd * v.y + m23_dot_v * qd.y - a3 * qd.x * v.x + cross),
        )
    }

    #[inline]
    pub fn gravity(&self, t: &JointTrig) -> Vector3<f64> {
        Vector3::new(0.0, self.g2 * t.c2, self.g3 * t.s3)
    }

    /// dG/dq: diagonal, since each of G's terms depends on its own joint only.
    pub fn gravity_gradient(&self, t: &JointTrig) -> Vector3<f64> {
        Vector3::new(0.0, -self.g2 * t.s2, self.g3 * t.c3)
    }

    /// Potential energy from each body's centre-of-mass height, written independently of
    /// [`ArmDynamics::gravity`] so that tests can check one against the other.
    pub fn potential_energy(&self, t: &JointTrig) -> f64 {
        let p = &self.params;
        let height_a = p.l1_m * t.s2 - 0.5 * p.l2_m * t.c3;
        let height_c = 0.5 * p.l1_m * t.s2 - p.l3_m * t.c3;
        let height_be = p.l5_m * t.s2;
        let height_df = p.l6_m * t.c3;
        p.gravity_mps2
            * (p.mass_a_kg * height_a
                + p.mass_c_kg * height_c
                + p.mass_be_kg * height_be
                + p.mass_df_kg * height_df)
    }
}

/// C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i.
#[inline]
pub fn christoffel(dm: &[Matrix3<f64>; 3], qd: &Vector3<f64>) -> Matrix3<f64> {
    let mut c = Matrix3::zeros();
    for k in 0..3 {
        for j in 0..3 {
            let mut sum = 0.0;
            for i in 0..3 {
                sum += 0.5 * (dm[i][(k, j)] + dm[j][(k, i)] - dm[k][(i, j)]) * qd[i];
            }
            c[(k, j)] = sum;
        }
    }
    c
}
