use crate::common::*;
use nalgebra::{Matrix3, Vector3};
use steady_model::{ModelError, PhantomModel};

#[test]
fn jacobian_equals_finite_differences_of_forward_kinematics() {
    let model = PhantomModel::default();
    for q in workspace_grid() {
        let h = 1e-6;
        let fd = Matrix3::from_fn(|r, c| {
            let mut dq = Vector3::zeros();
            dq[c] = h;
            (model.forward_kinematics(&(q + dq))[r] - model.forward_kinematics(&(q - dq))[r])
                / (2.0 * h)
        });
        let err = max_abs(&(model.jacobian(&q) - fd));
        assert!(err < 1e-9, "|J - J_fd| = {err} at {q:?}");
    }
}

#[test]
fn jacobian_dot_equals_the_time_derivative_of_the_jacobian() {
    let model = PhantomModel::default();
    let qd = Vector3::new(1.1, -0.7, 0.5);
    for q in workspace_grid() {
        let h = 1e-6;
        let fd = (model.jacobian(&(q + qd * h)) - model.jacobian(&(q - qd * h))) / (2.0 * h);
        let err = max_abs(&(model.jacobian_dot(&q, &qd) - fd));
        assert!(err < 1e-8, "|Jdot - fd| = {err} at {q:?}");
        let jdqd = model.jacobian_dot_qdot(&q, &qd);
        assert!((jdqd - fd * qd).norm() < 1e-8);
    }
}

#[test]
fn jacobian_at_zero_and_its_determinant() {
    let model = PhantomModel::default();
    let j0 = model.jacobian(&Vector3::zeros());
    assert!(max_abs(&(j0 - Matrix3::from_diagonal(&Vector3::new(0.215, 0.215, 0.170)))) < 1e-15);
    let (l1, l2) = (0.215, 0.170);
    for q in workspace_grid() {
        let r = l1 * q.y.cos() + l2 * q.z.sin();
        let want = l1 * l2 * r * (q.y - q.z).cos();
        assert!((model.jacobian(&q).determinant() - want).abs() < 1e-12);
    }
}

#[test]
fn forward_kinematics_puts_the_origin_at_q_zero() {
    let x = PhantomModel::default().forward_kinematics(&Vector3::zeros());
    assert!(x.norm() < 1e-15, "x(0) = {x:?}");
}

#[test]
fn inverse_kinematics_inverts_forward_kinematics() {
    let model = PhantomModel::default();
    let mut checked = 0;
    for q in workspace_grid() {
        if model.singularity_measure(&q) < 0.05 {
            continue;
        }
        let x = model.forward_kinematics(&q);
        let back = model.inverse_kinematics(&x).unwrap();
        assert!((back - q).norm() < 1e-9, "IK(FK({q:?})) = {back:?}");
        checked += 1;
    }
    assert!(checked > 200, "only {checked} points checked");
}

#[test]
fn inverse_kinematics_reaches_the_papers_set_point() {
    let model = PhantomModel::default();
    let x = Vector3::new(0.01, 0.04, 0.0);
    let q = model.inverse_kinematics(&x).unwrap();
    assert!((model.forward_kinematics(&q) - x).norm() < 1e-12);
    assert!(model.singularity_measure(&q) > 0.3);
}

#[test]
fn inverse_kinematics_refuses_unreachable_points() {
    let model = PhantomModel::default();
    for x in [
        Vector3::new(0.0, 0.0, 0.5),
        Vector3::new(0.0, 0.17, -0.215),
        Vector3::new(f64::NAN, 0.0, 0.0),
        Vector3::new(0.0, f64::INFINITY, 0.0),
    ] {
        match model.inverse_kinematics(&x) {
            Err(ModelError::Unreachable { .. }) => {}
            other => panic!("IK({x:?}) = {other:?}, expected Unreachable"),
        }
    }
    let msg = model
        .inverse_kinematics(&Vector3::new(0.0, 0.0, 0.5))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("0.5000") && msg.contains("out of reach"),
        "{msg}"
    );
}

#[test]
fn singularity_measure_vanishes_at_the_singularities() {
    let model = PhantomModel::default();
    let w0 = model.singularity_measure(&Vector3::zeros());
    assert!((w0 - 0.215 / 0.385).abs() < 1e-12, "w(0) = {w0}");
    // Elbow folded to a right angle: q2 - q3 = pi/2.
    let elbow = Vector3::new(0.0, 0.5, 0.5 - std::f64::consts::FRAC_PI_2);
    assert!(model.singularity_measure(&elbow) < 1e-12);
    // End effector on the base axis: r = l1 cos q2 + l2 sin q3 = 0.
    let q3 = -(0.215_f64 / 0.170 * 1.2_f64.cos()).asin();
    let on_axis = Vector3::new(0.3, 1.2, q3);
    assert!(model.singularity_measure(&on_axis) < 1e-12);
}

#[test]
fn offset_trig_agrees_with_direct_evaluation() {
    use steady_model::JointTrig;
    let mut worst = 0.0_f64;
    for q in workspace_grid().iter().step_by(3) {
        let base = JointTrig::new(q);
        for k in 0..40 {
            // Increments from 1e-9 rad up to 0.2 rad (past the Taylor branch).
            let d = Vector3::new(
                1e-9 * 3f64.powi(k / 2),
                -2e-9 * 2f64.powi(k / 2),
                0.7e-9 * 2.5f64.powi(k / 2),
            );
            let d = d.map(|x| x.clamp(-0.2, 0.2));
            let a = base.offset_by(&d);
            let b = JointTrig::new(&(q + d));
            for (x, y) in [
                (a.s1, b.s1),
                (a.c1, b.c1),
                (a.s2, b.s2),
                (a.c2, b.c2),
                (a.s3, b.s3),
                (a.c3, b.c3),
                (a.s23, b.s23),
                (a.c23, b.c23),
            ] {
                worst = worst.max((x - y).abs());
            }
        }
    }
    assert!(worst < 1e-15, "largest difference {worst:e}");
}
