use crate::common::*;
use nalgebra::Vector3;
use steady_control::certificate::{GravityScope, WorkspaceRegion, certify};
use steady_control::{ConcaveSquare, ImpedanceGains, Reference, StandardReference};
use steady_model::PhantomModel;

fn rms_last_period(payload: f64, eta: f64) -> (f64, Vector3<f64>) {
    let square = ConcaveSquare::paper();
    let mut lp = ClosedLoop::new(
        set_point_config(eta),
        payload,
        StandardReference::ConcaveSquare(square),
    );
    let trace = lp.run(4.0 * square.period_s());
    let n = (square.period_s() / PERIOD_S) as usize;
    let tail = &trace[trace.len() - n..];
    let rms = (tail.iter().map(|o| o.error_m.norm_squared()).sum::<f64>() / n as f64).sqrt();
    let mean = tail.iter().map(|o| -o.error_m).sum::<Vector3<f64>>() / n as f64;
    (rms, mean)
}

#[test]
fn git_tracks_the_concave_square_with_a_payload() {
    let (rms, _) = rms_last_period(0.125, 0.001);
    assert!(rms < 5e-4, "RMSE over the last period {rms:e} m");
}

#[test]
fn pure_impedance_tracking_is_shifted_down_by_m_g_over_km() {
    let (_, mean) = rms_last_period(0.125, 0.0);
    let expected = -0.125 * G / 38.44;
    assert!(
        (mean.y - expected).abs() < 0.05 * expected.abs(),
        "mean offset {mean:?}, want y {expected}"
    );
    let (rms0, _) = rms_last_period(0.0, 0.0);
    assert!(rms0 < 1e-5, "ideal model, no payload: RMSE {rms0:e} m");
}

#[test]
fn concave_square_velocity_and_acceleration_are_the_derivatives() {
    let sq = ConcaveSquare::new(0.02, 3.0, Vector3::new(0.0, 0.01, 0.0)).unwrap();
    let h = 1e-5;
    for i in 0..50 {
        let t = i as f64 * 0.07;
        let (a, b, c) = (sq.sample(t - h), sq.sample(t), sq.sample(t + h));
        assert!(((c.x_m - a.x_m) / (2.0 * h) - b.v_m_per_s).norm() < 1e-7);
        assert!(((c.v_m_per_s - a.v_m_per_s) / (2.0 * h) - b.a_m_per_s2).norm() < 1e-6);
    }
    let s0 = ConcaveSquare::paper().sample(0.0);
    assert!((s0.x_m - Vector3::new(0.02, 0.02, 0.0)).norm() < 1e-15);
}

#[test]
fn certificate_reports_both_conditions_with_margins() {
    let model = PhantomModel::default();
    let region = WorkspaceRegion::default();
    let payload = GravityScope::PayloadOnly { payload_kg: 0.125 };
    let cert = certify(&model, payload, &ImpedanceGains::default(), 1.0, &region).unwrap();
    assert_eq!(cert.points, 343);
    // For the payload alone dG/dq = m g diag(0, -l1 sin q2, l2 cos q3): near q = 0 its norm
    // is m g l2 = 0.2085 N m/rad, far below lambda_min(Km) = 38.44.
    let mgl2 = 0.125 * G * 0.17;
    assert!(
        cert.alpha <= mgl2 + 1e-6 && cert.alpha > 0.95 * mgl2,
        "alpha {}",
        cert.alpha
    );
    assert!(cert.stiffness_condition_holds());
    // b = 1 / sigma_min(J)^2 is about 35 near q = 0, so gamma = 1 misses gamma >= 2b:
    // the paper's condition is sufficient only, and the closed loop converges anyway.
    assert!(cert.b > 30.0 && cert.b < 60.0, "b = {}", cert.b);
    assert!(!cert.gamma_condition_holds() && !cert.holds());
    assert!((cert.gamma_margin - (1.0 - 2.0 * cert.b)).abs() < 1e-12);
    let stiff_gamma = certify(
        &model,
        payload,
        &ImpedanceGains::default(),
        2.0 * cert.b + 1.0,
        &region,
    )
    .unwrap();
    assert!(stiff_gamma.holds());
    let all = certify(
        &model,
        GravityScope::AllGravity { payload_kg: 0.125 },
        &ImpedanceGains::default(),
        1.0,
        &region,
    )
    .unwrap();
    // The over-counterbalanced arm (G3 = -0.0738 sin q3) offsets part of the payload's slope.
    assert!(
        all.alpha < cert.alpha && all.alpha > 0.5 * cert.alpha,
        "alpha all {} vs payload {}",
        all.alpha,
        cert.alpha
    );
    let soft = ImpedanceGains::isotropic(0.01, 1.0).unwrap();
    assert!(
        !certify(&model, payload, &soft, 200.0, &region)
            .unwrap()
            .stiffness_condition_holds()
    );
}
