use crate::common::*;
use nalgebra::{Matrix3, Vector3};
use steady_model::{PhantomModel, payload_force_n};

#[test]
fn mass_matrix_is_symmetric_positive_definite_over_the_workspace() {
    let grid = workspace_grid();
    assert!(grid.len() > 300, "grid has {} points", grid.len());
    for payload in payloads() {
        let model = model_with(payload);
        for q in &grid {
            let m = model.mass_matrix(q);
            assert!(
                max_abs(&(m - m.transpose())) < 1e-15,
                "M not symmetric at {q:?}"
            );
            let eig = m.symmetric_eigen().eigenvalues;
            let min = eig.min();
            // The smallest inertia of the bare arm is about 8e-4 kg m^2 (joint 3).
            assert!(
                min > 5e-4,
                "lambda_min(M) = {min} at q = {q:?}, payload {payload}"
            );
        }
    }
}

#[test]
fn mass_matrix_at_zero_matches_the_reference_numbers() {
    let model = PhantomModel::default();
    let m = model.mass_matrix(&Vector3::zeros());
    let expected = [3.5735e-3, 2.4264e-3, 9.3189e-4];
    for i in 0..3 {
        let rel = (m[(i, i)] - expected[i]).abs() / expected[i];
        assert!(
            rel < 1e-4,
            "M{i}{i}(0) = {:.6e}, expected {:.4e}",
            m[(i, i)],
            expected[i]
        );
    }
    assert_eq!(m[(0, 1)], 0.0);
    assert_eq!(m[(0, 2)], 0.0);
    assert!(m[(1, 2)].abs() < 1e-12, "M23(0) = {}", m[(1, 2)]);

    // Apparent end-effector mass J^-T M J^-1 at q = 0; the spec rounds to three digits.
    let j_inv = model.jacobian(&Vector3::zeros()).try_inverse().unwrap();
    let mx = j_inv.transpose() * m * j_inv;
    for (i, want) in [0.0773, 0.0525, 0.0323].into_iter().enumerate() {
        let rel = (mx[(i, i)] - want).abs() / want;
        assert!(rel < 3e-3, "Mx{i}{i} = {:.5}, want {want}", mx[(i, i)]);
    }
}

#[test]
fn coupling_inertia_never_exceeds_its_bound() {
    let model = PhantomModel::default();
    let mut peak = 0.0_f64;
    for q in workspace_grid() {
        peak = peak.max(model.mass_matrix(&q)[(1, 2)].abs());
    }
    // At q2 - q3 = +-pi/2 (outside the joint range) |M23| reaches 4.5615e-4.
    assert!(peak <= 4.5615e-4 + 1e-9, "|M23| = {peak}");
    let at_quarter_turn = model.mass_matrix(&Vector3::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2));
    assert!((at_quarter_turn[(1, 2)].abs() - 4.5615e-4).abs() < 1e-8);
}

#[test]
fn mdot_minus_two_c_is_skew_symmetric_with_and_without_payload() {
    let velocities = [
        Vector3::new(0.7, -1.3, 2.1),
        Vector3::new(-2.0, 0.4, -0.9),
        Vector3::new(0.0, 3.0, 3.0),
    ];
    for payload in payloads() {
        let model = model_with(payload);
        for q in workspace_grid() {
            for qd in &velocities {
                let n = mass_matrix_rate(&model, &q, qd) - 2.0 * model.coriolis_matrix(&q, qd);
                let asym = max_abs(&(n + n.transpose()));
                assert!(
                    asym < 1e-9,
                    "|N + N^T| = {asym} at q = {q:?}, payload {payload}"
                );
            }
        }
    }
}

#[test]
fn coriolis_has_the_christoffel_sign_of_c32() {
    // C32 = -(1/2) K cos(q2 - q3) qd2: the published transcriptions have + here.
    let model = PhantomModel::default();
    let p = model.params();
    let k = p.l1_m * (p.l2_m * p.mass_a_kg + p.l3_m * p.mass_c_kg);
    let q = Vector3::new(0.1, 0.3, 0.5);
    let qd = Vector3::new(0.0, 1.0, 0.0);
    let c = model.coriolis_matrix(&q, &qd);
    let want = -0.5 * k * (q.y - q.z).cos();
    assert!(
        (c[(2, 1)] - want).abs() < 1e-15,
        "C32 = {}, want {want}",
        c[(2, 1)]
    );
}

#[test]
fn coriolis_torque_matches_lagrange_equations_by_finite_differences() {
    // C qd = Mdot qd - 1/2 d/dq (qd^T M qd): the definition, independent of Christoffel.
    for payload in payloads() {
        let model = model_with(payload);
        let qd = Vector3::new(0.9, -0.6, 1.4);
        for q in workspace_grid().iter().step_by(7) {
            let h = 1e-6;
            let grad_t = Vector3::from_fn(|i, _| {
                let mut dq = Vector3::zeros();
                dq[i] = h;
                (model.kinetic_energy(&(q + dq), &qd) - model.kinetic_energy(&(q - dq), &qd))
                    / (2.0 * h)
            });
            let want = mass_matrix_rate(&model, q, &qd) * qd - grad_t;
            let got = model.coriolis_matrix(q, &qd) * qd;
            assert!((got - want).norm() < 1e-9, "C qd = {got:?}, want {want:?}");
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential_energy() {
    for payload in payloads() {
        let model = model_with(payload);
        for q in workspace_grid() {
            let h = 1e-6;
            let grad = Vector3::from_fn(|i, _| {
                let mut dq = Vector3::zeros();
                dq[i] = h;
                (model.potential_energy(&(q + dq)) - model.potential_energy(&(q - dq))) / (2.0 * h)
            });
            let g = model.gravity(&q);
            assert!(
                (g - grad).norm() < 1e-9,
                "G = {g:?}, grad V = {grad:?} at {q:?}"
            );
        }
    }
}

#[test]
fn gravity_gradient_is_the_derivative_of_gravity_and_diagonal() {
    for payload in payloads() {
        let model = model_with(payload);
        for q in workspace_grid() {
            let h = 1e-6;
            let numeric = Matrix3::from_fn(|r, c| {
                let mut dq = Vector3::zeros();
                dq[c] = h;
                (model.gravity(&(q + dq))[r] - model.gravity(&(q - dq))[r]) / (2.0 * h)
            });
            let diagonal = model.gravity_gradient_at(&steady_model::JointTrig::new(&q));
            let analytic = Matrix3::from_diagonal(&diagonal);
            assert!(
                max_abs(&(analytic - numeric)) < 1e-8,
                "dG/dq = {diagonal:?}, central difference {numeric:?} at {q:?}"
            );
        }
    }
}

#[test]
fn arm_gravity_coefficients_match_the_spec() {
    let model = PhantomModel::default();
    let g = model.gravity(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    assert!((g.y - -0.0163).abs() < 5e-5, "G2 coefficient {}", g.y);
    assert!((g.z - -0.0738).abs() < 5e-5, "G3 coefficient {}", g.z);
}

#[test]
fn payload_adds_m_jt_j_to_inertia_and_its_weight_to_gravity() {
    let m_p = 0.125;
    let bare = PhantomModel::default();
    let loaded = model_with(m_p);
    for q in workspace_grid().iter().step_by(5) {
        let j = bare.jacobian(q);
        let dm = loaded.mass_matrix(q) - bare.mass_matrix(q);
        assert!(max_abs(&(dm - m_p * j.transpose() * j)) < 1e-15);
        // The torque that holds the payload is J^T [0, m g, 0].
        let dg = loaded.gravity(q) - bare.gravity(q);
        let want = j.transpose() * payload_force_n(m_p, 9.81);
        assert!(
            (dg - want).norm() < 1e-14,
            "payload gravity {dg:?}, want {want:?}"
        );
    }
    let f = payload_force_n(0.025, 9.81);
    assert!((f.y - 0.24525).abs() < 1e-12);
}

#[test]
fn payload_can_be_attached_and_detached_at_run_time() {
    let mut model = PhantomModel::default();
    let q = Vector3::new(0.2, 0.1, 0.3);
    let bare: Matrix3<f64> = model.mass_matrix(&q);
    model.set_payload_kg(0.25).unwrap();
    assert!(max_abs(&(model.mass_matrix(&q) - bare)) > 1e-3);
    model.set_payload_kg(0.0).unwrap();
    assert_eq!(model.mass_matrix(&q), bare);
}

#[test]
fn closed_form_forward_dynamics_terms_match_the_full_model() {
    let qd = Vector3::new(1.3, -0.4, 2.2);
    for payload in payloads() {
        let model = model_with(payload);
        for q in workspace_grid() {
            let full = model.terms(&q, &qd);
            let f = model.forward_dynamics_terms(&q, &qd);
            assert!(max_abs(&(f.mass.to_matrix() - full.mass)) < 1e-16);
            let want = full.coriolis * qd + full.gravity;
            assert!(
                (f.bias - want).norm() < 1e-14,
                "bias {:?} vs {want:?}",
                f.bias
            );
        }
    }
}

#[test]
fn decoupled_solve_matches_cholesky_and_refuses_singular_matrices() {
    let rhs = Vector3::new(0.3, -1.1, 0.7);
    for q in workspace_grid() {
        let m = model_with(0.25).mass_matrix(&q);
        // The base is decoupled: what DecoupledInertia leaves out is zero (to the rounding
        // of the full model's m JᵀJ).
        assert!(
            m[(0, 1)].abs() < 1e-15 && m[(0, 2)].abs() < 1e-15,
            "{m} at {q:?}"
        );
        let packed = steady_model::DecoupledInertia {
            m00: m[(0, 0)],
            m11: m[(1, 1)],
            m12: m[(1, 2)],
            m22: m[(2, 2)],
        };
        assert!(max_abs(&(packed.to_matrix() - m)) < 1e-15);
        let fast = packed.solve(&rhs).unwrap();
        let chol = m.cholesky().unwrap().solve(&rhs);
        assert!(
            (fast - chol).norm() < 1e-10 * chol.norm(),
            "{fast:?} vs {chol:?}"
        );
    }
    let zero = steady_model::DecoupledInertia {
        m00: 0.0,
        m11: 0.0,
        m12: 0.0,
        m22: 0.0,
    };
    assert!(zero.solve(&rhs).is_none());
    let identity = steady_model::DecoupledInertia {
        m00: 1.0,
        m11: 1.0,
        m22: 1.0,
        ..zero
    };
    assert_eq!(identity.solve(&rhs), Some(rhs));
    for bad in [f64::NAN, f64::INFINITY, -1.0] {
        for which in 0..4 {
            let mut m = identity;
            *[&mut m.m00, &mut m.m11, &mut m.m12, &mut m.m22][which] = bad;
            // An off-diagonal -1 leaves det = 0: singular, refused as well.
            assert!(m.solve(&rhs).is_none(), "entry {which} = {bad} accepted");
        }
    }
}

#[test]
fn closed_form_feed_forward_equals_m_a_plus_c_v() {
    let qd = Vector3::new(0.8, -1.1, 0.6);
    let v = Vector3::new(-0.3, 0.9, 1.7);
    let a = Vector3::new(2.0, -1.0, 0.5);
    for payload in payloads() {
        let model = model_with(payload);
        for q in workspace_grid() {
            let full = model.terms(&q, &qd);
            let pose = model.pose_terms(&q);
            let jdot_v = full.jacobian_dot * v;
            let got = model.mass_coriolis_product(&pose, &qd, &v, &a, &jdot_v);
            let want = full.mass * a + full.coriolis * v;
            assert!((got - want).norm() < 1e-14, "{got:?} vs {want:?} at {q:?}");
        }
    }
}
