//! The control step, the observers and the plant step allocate nothing.

use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use steady_control::deluca::{DeLucaConfig, DeLucaPanzieri};
use steady_control::ndob::Ndob;
use steady_control::{
    ConcaveSquare, ControllerConfig, GitImpedanceController, ImpedanceGains, Measurement, SetPoint,
    StandardReference, VelocityEstimation,
};
use steady_model::{JointState, PhantomModel, PlantExtras, PlantSimulator};

struct Counting;

// Per thread: the test harness's own threads may allocate while the loop runs.
thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_closed_loop_of_controller_observers_and_plant_allocates_nothing() {
    let period = 0.001;
    let model = PhantomModel::default();
    let config = ControllerConfig::table_i_simulation(period).unwrap();
    let reference = StandardReference::ConcaveSquare(ConcaveSquare::paper());
    let mut ctrl = GitImpedanceController::new(config, model, reference).unwrap();
    let mut ndob = Ndob::new(0.05, period).unwrap();
    let q_d = model
        .inverse_kinematics(&Vector3::new(0.01, 0.04, 0.0))
        .unwrap();
    let dl = DeLucaConfig::matching(&model, &q_d, &ImpedanceGains::default(), 1.0, 1.0, 1.0);
    let mut deluca = DeLucaPanzieri::new(dl, period).unwrap();
    let truth = model.with_payload(0.125).unwrap();
    let mut plant = PlantSimulator::new(
        truth,
        PlantExtras::default(),
        JointState::at_rest(Vector3::zeros()),
        4,
    )
    .unwrap();

    let before = allocations();
    let mut tau = Vector3::zeros();
    for k in 0..5000 {
        let s = *plant.state();
        if k == 2500 {
            ctrl.set_phri_enabled(true);
        }
        let out = ctrl.step(&Measurement {
            tau_applied_nm: tau,
            ..Measurement::angles(s.q_rad)
        });
        ndob.update(&model, &s.q_rad, &out.qd_rad_per_s, &tau);
        deluca.step(&model, &s.q_rad, &s.qd_rad_per_s, &q_d);
        tau = out.tau_nm;
        plant.step(period, &tau, &Vector3::zeros()).unwrap();
    }
    let after = allocations();
    assert_eq!(
        after - before,
        0,
        "{} allocations in 5000 cycles",
        after - before
    );
    assert!(
        ctrl.learned_force_n().norm() > 0.1,
        "the loop really ran and learned"
    );
}

/// Each velocity estimator on the hot path, the 32-sample window included.
#[test]
fn every_velocity_estimator_allocates_nothing() {
    let period = 0.001;
    let model = PhantomModel::default();
    for velocity in [
        VelocityEstimation::low_pass(),
        VelocityEstimation::adaptive_window(),
        VelocityEstimation::observer(),
    ] {
        let config = ControllerConfig {
            velocity,
            ..ControllerConfig::table_i_simulation(period).unwrap()
        };
        let reference = StandardReference::SetPoint(SetPoint(Vector3::new(0.01, 0.04, 0.0)));
        let mut ctrl = GitImpedanceController::new(config, model, reference).unwrap();
        let mut plant = PlantSimulator::new(
            model,
            PlantExtras::default(),
            JointState::at_rest(Vector3::zeros()),
            2,
        )
        .unwrap();
        let before = allocations();
        let mut tau = Vector3::zeros();
        for _ in 0..2000 {
            let q = plant.state().q_rad;
            let out = ctrl.step(&Measurement {
                tau_applied_nm: tau,
                ..Measurement::angles(q)
            });
            tau = out.tau_nm;
            plant.step(period, &tau, &Vector3::zeros()).unwrap();
        }
        assert_eq!(allocations() - before, 0, "{}", velocity.name());
        assert!(ctrl.samples() == 2000);
    }
}
