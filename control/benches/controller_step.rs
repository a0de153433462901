//! One full controller step: impedance law + Git update + velocity estimate, on the
//! tracking reference (the feed-forward path with J^-1) and on a set-point, with the
//! default estimator (the model-based observer) and, on the set-point, the others.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use steady_control::{
    ConcaveSquare, ControllerConfig, GitImpedanceController, Measurement, SetPoint,
    StandardReference, VelocityEstimation,
};
use steady_model::PhantomModel;

fn controller_step(c: &mut Criterion) {
    let default = ControllerConfig::table_i_simulation(0.001).unwrap();
    let with = |velocity| ControllerConfig {
        velocity,
        ..default
    };
    let model = PhantomModel::default();
    let set_point = StandardReference::SetPoint(SetPoint(Vector3::new(0.01, 0.04, 0.0)));
    for (name, config, reference) in [
        (
            "controller_step/tracking",
            default,
            StandardReference::ConcaveSquare(ConcaveSquare::paper()),
        ),
        ("controller_step/set_point", default, set_point),
        (
            "controller_step/set_point_low_pass",
            with(VelocityEstimation::low_pass()),
            set_point,
        ),
        (
            "controller_step/set_point_foaw",
            with(VelocityEstimation::adaptive_window()),
            set_point,
        ),
    ] {
        let mut ctrl = GitImpedanceController::new(config, model, reference).unwrap();
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                // A slowly moving measurement keeps the filter and the law on real data.
                let phase = k as f64 * 1e-3;
                let q = Vector3::new(0.05 * phase.sin(), 0.2 + 0.05 * phase.cos(), 0.1);
                black_box(ctrl.step(black_box(&Measurement::angles(q))))
            })
        });
    }
}

criterion_group!(benches, controller_step);
criterion_main!(benches);
