//! The NDOB and the De Luca-Panzieri baseline, closed loop against the true plant.

use crate::common::*;
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_control::deluca::{DeLucaConfig, DeLucaPanzieri};
use steady_control::momentum::MomentumObserver;
use steady_control::ndob::Ndob;
use steady_model::{JointState, PhantomModel, PlantExtras, PlantSimulator};

#[test]
fn ndob_estimate_converges_to_the_payloads_joint_torque() {
    let payload = 0.125;
    let mut lp = ClosedLoop::new(set_point_config(0.0), payload, set_point());
    let estimated = PhantomModel::default();
    let mut ndob = Ndob::new(0.05, PERIOD_S).unwrap();
    for _ in 0..8000 {
        let s = *lp.plant.state();
        ndob.update(&estimated, &s.q_rad, &s.qd_rad_per_s, &lp.tau_nm);
        lp.step(&Vector3::zeros());
    }
    let q = lp.plant.state().q_rad;
    let j = estimated.jacobian(&q);
    let want = -(j.transpose() * Vector3::new(0.0, payload * G, 0.0));
    let got = *ndob.disturbance_nm();
    assert!(
        (got - want).norm() < 0.01 * want.norm(),
        "d_hat = {got:?}, -J^T m g = {want:?}"
    );
    let force = ndob.compensating_force_n(&j);
    assert!(
        (force.y - payload * G).abs() < 0.01 * payload * G,
        "as a force: {force:?}"
    );
}

#[test]
fn ndob_is_stable_for_a_very_high_gain() {
    let estimated = PhantomModel::default();
    let mut ndob = Ndob::new(1e6, PERIOD_S).unwrap();
    let q = Vector3::new(0.1, 0.2, 0.3);
    let tau = Vector3::new(0.0, 0.01, -0.02);
    for _ in 0..100 {
        ndob.update(&estimated, &q, &Vector3::zeros(), &tau);
    }
    // At rest, tau_dist = G - tau exactly.
    let want = estimated.gravity(&q) - tau;
    assert!(
        (ndob.disturbance_nm() - want).norm() < 1e-6,
        "{:?}",
        ndob.disturbance_nm()
    );
}

#[test]
fn de_luca_panzieri_learns_the_payload_in_joint_space() {
    let payload = 0.125;
    let model = PhantomModel::default();
    let truth = model.with_payload(payload).unwrap();
    let q_d = model.inverse_kinematics(&paper_set_point()).unwrap();
    let config = DeLucaConfig::matching(&model, &q_d, &ImpedanceGains::default(), 1.0, 1.0, 1.0);
    let mut baseline = DeLucaPanzieri::new(config, PERIOD_S).unwrap();
    let mut plant =
        PlantSimulator::new(truth, PlantExtras::default(), JointState::at_rest(q_d), 4).unwrap();
    for _ in 0..30_000 {
        let s = *plant.state();
        let tau = baseline.step(&model, &s.q_rad, &s.qd_rad_per_s, &q_d);
        plant.step(PERIOD_S, &tau, &Vector3::zeros()).unwrap();
    }
    let want = truth.gravity(&q_d) - model.gravity(&q_d);
    let got = *baseline.learned_torque_nm();
    assert!(
        (got - want).norm() < 0.01 * want.norm(),
        "u = {got:?}, payload torque {want:?}"
    );
    let err = (truth.forward_kinematics(&plant.state().q_rad) - paper_set_point()).norm();
    assert!(err < 1e-4, "De Luca-Panzieri final error {err} m");
}

#[test]
fn momentum_observer_converges_to_the_payloads_joint_torque() {
    let payload = 0.125;
    let mut lp = ClosedLoop::new(set_point_config(0.0), payload, set_point());
    let estimated = PhantomModel::default();
    let mut gmo = MomentumObserver::new(50.0, PERIOD_S).unwrap();
    for _ in 0..8000 {
        let s = *lp.plant.state();
        gmo.update(&estimated, &s.q_rad, &s.qd_rad_per_s, &lp.tau_nm);
        lp.step(&Vector3::zeros());
    }
    let q = lp.plant.state().q_rad;
    let want = -(estimated.jacobian(&q).transpose() * Vector3::new(0.0, payload * G, 0.0));
    let got = *gmo.residual_nm();
    assert!(
        (got - want).norm() < 0.01 * want.norm(),
        "r = {got:?}, -J^T m g = {want:?}"
    );
    assert!(MomentumObserver::new(2000.0, PERIOD_S).is_err());
}
