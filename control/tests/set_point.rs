//! Closed loop, set-point [0.01, 0.04, 0] m, the paper's Table I simulation gains.

use crate::common::*;
use nalgebra::Vector3;
use steady_control::{ControllerConfig, GitConfig, GravityCompensation};

const PAYLOAD_KG: f64 = 0.125;

#[test]
fn pure_impedance_sags_by_m_g_over_km() {
    let mut lp = ClosedLoop::new(set_point_config(0.0), PAYLOAD_KG, set_point());
    let trace = lp.run(8.0);
    let offset = mean_offset(&trace, 1.0);
    let expected = -PAYLOAD_KG * G / 38.44;
    let rel = (offset.y - expected).abs() / expected.abs();
    assert!(
        rel < 0.02,
        "offset_y = {:.5} m, expected {expected:.5} m ({:.2} %)",
        offset.y,
        rel * 100.0
    );
    assert!(
        offset.x.abs() < 1e-4 && offset.z.abs() < 1e-4,
        "offset {offset:?}"
    );
    assert_eq!(
        lp.controller.learned_force_n(),
        &Vector3::zeros(),
        "eta = 0 learns nothing"
    );
}

#[test]
fn git_learns_the_payload_weight_and_removes_the_offset() {
    let mut lp = ClosedLoop::new(set_point_config(0.001), PAYLOAD_KG, set_point());
    let trace = lp.run(15.0);
    let u = lp.controller.learned_force_n();
    let mg = PAYLOAD_KG * G;
    let rel = (u.y - mg).abs() / mg;
    assert!(
        rel < 0.01,
        "u_y = {:.5} N, m g = {mg:.5} N ({:.3} %)",
        u.y,
        rel * 100.0
    );
    assert!(u.x.abs() < 0.01 * mg && u.z.abs() < 0.01 * mg, "u = {u:?}");
    let err = trace.last().unwrap().error_m.norm();
    assert!(err < 1e-4, "final |x_d - x| = {err:e} m");
    let est = lp.controller.payload_estimate_kg();
    assert!(
        (est - PAYLOAD_KG).abs() < 0.01 * PAYLOAD_KG,
        "payload estimate {est} kg"
    );
    // The controller's own x agrees with the plant's true pose (exact measurement path).
    assert!((trace.last().unwrap().x_m - lp.x_m()).norm() < 1e-6);
}

fn peak_overshoot(eta: f64) -> f64 {
    let mut lp = ClosedLoop::new(set_point_config(eta), PAYLOAD_KG, set_point());
    let trace = lp.run(15.0);
    let mg = PAYLOAD_KG * G;
    let peak = trace
        .iter()
        .map(|o| o.learned_force_n.y)
        .fold(f64::MIN, f64::max);
    let last = trace.last().unwrap().learned_force_n.y;
    assert!(
        (last - mg).abs() < 0.02 * mg,
        "eta {eta}: u_y ends at {last}, m g = {mg}"
    );
    (peak - mg) / mg
}

#[test]
fn a_higher_learning_rate_overshoots_more() {
    let slow = peak_overshoot(0.001);
    let fast = peak_overshoot(0.025);
    eprintln!(
        "overshoot {:.1} % at eta 0.025, {:.1} % at eta 0.001",
        fast * 100.0,
        slow * 100.0
    );
    assert!(
        fast > slow + 0.2,
        "overshoot {:.1} % at 0.025 vs {:.1} % at 0.001",
        fast * 100.0,
        slow * 100.0
    );
}

#[test]
fn scaled_per_sample_learning_matches_the_per_iteration_law() {
    // The steady-state scaling strategy (Fig. 2): eta = 1 every T_it against eta = Ts / T_it
    // every sample, 25 g. Measures: (a) the RMS difference of the two u_y curves over 20 s
    // relative to m g, which the staircase's zero-order hold alone makes grow with T_it
    // (measured 10.6 % at T_it = 0.5 s and 19.5 % at 1 s); (b) the time after which each
    // stays within 2 % of m g, which differ by less than one T_it.
    let mg = 0.025 * G;
    for t_it in [0.5, 1.0] {
        let run = |git: GitConfig| {
            let mut config = set_point_config(0.0);
            config.git = git;
            let mut lp = ClosedLoop::new(config, 0.025, set_point());
            lp.run(20.0)
                .iter()
                .map(|o| o.learned_force_n.y)
                .collect::<Vec<_>>()
        };
        let stepped = run(GitConfig::new(1.0, 1.0, t_it).unwrap());
        let scaled = run(GitConfig::scaled_per_sample(1.0, 1.0, t_it, PERIOD_S).unwrap());
        let rms = (stepped
            .iter()
            .zip(&scaled)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / stepped.len() as f64)
            .sqrt();
        let settle = |c: &[f64]| {
            let last_out = c.iter().rposition(|u| (u - mg).abs() > 0.02 * mg).unwrap();
            (last_out + 1) as f64 * PERIOD_S
        };
        let (settle_stepped, settle_scaled) = (settle(&stepped), settle(&scaled));
        eprintln!(
            "T_it = {t_it}: rms difference {:.2} % of m g; settled at {settle_stepped:.3} s and {settle_scaled:.3} s",
            rms / mg * 100.0
        );
        assert!(
            rms < 0.3 * t_it * mg,
            "T_it = {t_it}: rms difference {:.1} % of m g",
            rms / mg * 100.0
        );
        assert!(
            (settle_stepped - settle_scaled).abs() < t_it,
            "settle {settle_stepped} vs {settle_scaled}"
        );
        for (name, curve) in [("per-iteration", &stepped), ("per-sample", &scaled)] {
            let last = *curve.last().unwrap();
            assert!(
                (last - mg).abs() < 0.01 * mg,
                "{name} at T_it = {t_it} ends at {last}"
            );
        }
    }
}

#[test]
fn learning_all_gravity_converges_to_the_whole_weight() {
    let mut config = set_point_config(0.001);
    config.git = config
        .git
        .with_compensation(GravityCompensation::LearnedOnly);
    let mut lp = ClosedLoop::new(config, PAYLOAD_KG, set_point());
    let trace = lp.run(20.0);
    let q = lp.plant.state().q_rad;
    let model = steady_model::PhantomModel::default()
        .with_payload(PAYLOAD_KG)
        .unwrap();
    let want = model.jacobian(&q).transpose().try_inverse().unwrap() * model.gravity(&q);
    let u = lp.controller.learned_force_n();
    assert!(
        (u - want).norm() < 0.01 * want.norm(),
        "u = {u:?}, J^-T G = {want:?}"
    );
    assert!(trace.last().unwrap().error_m.norm() < 1e-4);
}

#[test]
fn start_up_begins_at_the_measured_pose_without_an_impulse() {
    let config = ControllerConfig::table_i_simulation(PERIOD_S).unwrap();
    let mut lp = ClosedLoop::new(config, 0.0, set_point());
    let first = lp.step(&Vector3::zeros());
    assert!(first.flags.startup_active);
    assert!(
        first.error_m.norm() < 1e-15,
        "x_d starts at x0: error {:?}",
        first.error_m
    );
    let g0 = steady_model::PhantomModel::default().gravity(&Vector3::zeros());
    assert!(
        (first.tau_nm - g0).norm() < 1e-12,
        "first torque {:?} is gravity only",
        first.tau_nm
    );
    let trace = lp.run(1.0);
    let mid = &trace[trace.len() - 1];
    // Half-way through t1 = 2 s the desired point is half-way to the set-point.
    assert!(
        (mid.desired.x_m - paper_set_point() * 0.5).norm() < 1e-4,
        "{:?}",
        mid.desired.x_m
    );
    let trace = lp.run(6.0);
    assert!(!trace.last().unwrap().flags.startup_active);
    assert!(trace.last().unwrap().error_m.norm() < 1e-5);
}

#[test]
fn learning_off_freezes_and_reset_clears_the_learned_force() {
    let mut lp = ClosedLoop::new(set_point_config(0.001), PAYLOAD_KG, set_point());
    lp.run(3.0);
    lp.controller.learner_mut().set_enabled(false);
    let frozen = *lp.controller.learned_force_n();
    assert!(frozen.y > 0.1, "something was learned: {frozen:?}");
    lp.run(2.0);
    assert_eq!(*lp.controller.learned_force_n(), frozen);
    lp.controller.learner_mut().reset();
    assert_eq!(*lp.controller.learned_force_n(), Vector3::zeros());
}

#[test]
fn encoder_quantisation_and_the_velocity_filter_still_learn_the_payload() {
    let mut lp = ClosedLoop::new(set_point_config(0.001), PAYLOAD_KG, set_point());
    lp.encoder = Some(steady_model::Calibration::default());
    let trace = lp.run(15.0);
    let mg = PAYLOAD_KG * G;
    let u = lp.controller.learned_force_n();
    assert!(
        (u.y - mg).abs() < 0.01 * mg,
        "u_y = {} with encoder path, m g = {mg}",
        u.y
    );
    // One encoder count at the tip is about 20 um; hold within a few counts.
    let err = (lp.x_m() - paper_set_point()).norm();
    assert!(err < 1e-4, "true error {err:e} m");
    let tail_speed = trace[trace.len() - 500..]
        .iter()
        .map(|o| o.qd_rad_per_s.norm())
        .fold(0.0, f64::max);
    assert!(
        tail_speed < 0.2,
        "estimated velocity chatters: {tail_speed} rad/s"
    );
}
