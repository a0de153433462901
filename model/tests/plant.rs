use nalgebra::Vector3;
use steady_model::{
    JointFriction, JointState, PhantomModel, PlantExtras, PlantSimulator, reflected_rotor_inertia,
};

const DT_S: f64 = 0.001;

fn free_swing(payload_kg: f64, extras: PlantExtras) -> (f64, f64, f64) {
    let model = PhantomModel::default().with_payload(payload_kg).unwrap();
    let start = JointState {
        q_rad: Vector3::new(0.3, 0.4, 0.6),
        qd_rad_per_s: Vector3::new(1.0, -0.8, 1.2),
    };
    let mut plant = PlantSimulator::new(model, extras, start, 4).unwrap();
    let e0 = plant.energy_j();
    let mut worst = 0.0_f64;
    let mut travel = 0.0_f64;
    for _ in 0..10_000 {
        let before = plant.state().q_rad;
        plant
            .step(DT_S, &Vector3::zeros(), &Vector3::zeros())
            .unwrap();
        travel += (plant.state().q_rad - before).norm();
        worst = worst.max((plant.energy_j() - e0).abs());
    }
    (e0, worst, travel)
}

#[test]
fn energy_is_conserved_over_ten_seconds_without_torque_or_friction() {
    // RK4 with 4 sub-steps of 0.25 ms. Measured drift: 2.0e-13 J for the bare arm
    // (E0 = 0.058 J) and 1.9e-9 J with 250 g (E0 = 0.354 J, the tip swings much faster);
    // the bounds leave a factor of five or more.
    for (payload, bound_j) in [(0.0, 1e-12), (0.25, 1e-8)] {
        let (e0, drift, travel) = free_swing(payload, PlantExtras::default());
        assert!(
            travel > 5.0,
            "the arm barely moved ({travel} rad): not a real test"
        );
        assert!(
            drift < bound_j,
            "payload {payload}: |E - E0| = {drift:e} J (E0 = {e0})"
        );
    }
    let rotor = reflected_rotor_inertia(1.08e-6, &Vector3::new(13.3, 11.2, 11.2)).unwrap();
    let extras = PlantExtras {
        friction: None,
        rotor_inertia_kg_m2: Some(rotor),
    };
    let (_, drift, _) = free_swing(0.0, extras);
    assert!(drift < 1e-12, "with rotor inertia: |E - E0| = {drift:e} J");
}

#[test]
fn the_plants_offset_trig_stays_within_ulps_of_the_exact_one() {
    // A fast swing with 250 g (joints at 1-3 rad/s: each step offsets the trig by
    // milliradians), compared each step with the position from libm's trig of the same q.
    let model = PhantomModel::default().with_payload(0.25).unwrap();
    let start = JointState {
        q_rad: Vector3::new(0.3, 0.4, 0.6),
        qd_rad_per_s: Vector3::new(1.0, -0.8, 1.2),
    };
    let mut plant = PlantSimulator::new(model, PlantExtras::default(), start, 2).unwrap();
    let mut worst_m = 0.0_f64;
    for _ in 0..5_000 {
        plant
            .step(DT_S, &Vector3::zeros(), &Vector3::zeros())
            .unwrap();
        let exact = model.forward_kinematics(&plant.state().q_rad);
        worst_m = worst_m.max((plant.end_effector_m() - exact).norm());
    }
    // A link is 0.2 m: 1e-15 m is a few ulps of it. Measured 4.5e-16 m; without the exact
    // trig every EXACT_TRIG_EVERY steps the offsets' rounding adds up (2.8e-15 m in 5 s).
    assert!(worst_m < 1e-15, "end effector off by {worst_m:e} m");
}

#[test]
fn friction_dissipates_energy() {
    let extras = PlantExtras {
        friction: Some(JointFriction::default()),
        rotor_inertia_kg_m2: None,
    };
    let model = PhantomModel::default();
    let start = JointState {
        q_rad: Vector3::new(0.0, 0.2, 0.3),
        qd_rad_per_s: Vector3::new(2.0, 0.0, 0.0),
    };
    let mut plant = PlantSimulator::new(model, extras, start, 4).unwrap();
    let mut last = plant.energy_j();
    for _ in 0..200 {
        plant
            .step(DT_S, &Vector3::zeros(), &Vector3::zeros())
            .unwrap();
        let e = plant.energy_j();
        assert!(
            e <= last + 1e-12,
            "energy rose from {last} to {e} with friction"
        );
        last = e;
    }
}

#[test]
fn gravity_torque_holds_the_arm_still() {
    let model = PhantomModel::default().with_payload(0.125).unwrap();
    let q0 = model
        .inverse_kinematics(&Vector3::new(0.01, 0.04, 0.0))
        .unwrap();
    let mut plant =
        PlantSimulator::new(model, PlantExtras::default(), JointState::at_rest(q0), 4).unwrap();
    let tau = model.gravity(&q0);
    for _ in 0..1000 {
        plant.step(DT_S, &tau, &Vector3::zeros()).unwrap();
    }
    let moved = (plant.state().q_rad - q0).norm();
    assert!(
        moved < 1e-9,
        "arm drifted {moved} rad under exact gravity compensation"
    );
}

#[test]
fn external_force_enters_through_the_jacobian_transpose() {
    // Holding the bare arm with G and pushing 1 N up must accelerate the tip upward with
    // the apparent mass: a_y = (Mx^-1 F)_y.
    let model = PhantomModel::default();
    let q0 = Vector3::zeros();
    let plant =
        PlantSimulator::new(model, PlantExtras::default(), JointState::at_rest(q0), 1).unwrap();
    let f = Vector3::new(0.0, 1.0, 0.0);
    let qdd = plant
        .acceleration(&q0, &Vector3::zeros(), &model.gravity(&q0), &f)
        .unwrap();
    let xdd = model.jacobian(&q0) * qdd;
    assert!((xdd.y - 1.0 / 0.052_46).abs() < 0.05, "a_y = {}", xdd.y);
    assert!(xdd.x.abs() < 1e-12 && xdd.z.abs() < 1e-12);
}

#[test]
fn rejects_zero_substeps_and_non_finite_start() {
    let model = PhantomModel::default();
    assert!(
        PlantSimulator::new(
            model,
            PlantExtras::default(),
            JointState::at_rest(Vector3::zeros()),
            0
        )
        .is_err()
    );
    let bad = JointState::at_rest(Vector3::new(f64::NAN, 0.0, 0.0));
    assert!(PlantSimulator::new(model, PlantExtras::default(), bad, 4).is_err());
}
