//! One plant period: RK4 with 4 sub-steps of 0.25 ms (16 evaluations of the dynamics).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use steady_model::{JointFriction, JointState, PhantomModel, PlantExtras, PlantSimulator};

fn plant_step(c: &mut Criterion) {
    let model = PhantomModel::default().with_payload(0.125).unwrap();
    let start = JointState::at_rest(Vector3::new(0.02, 0.2, 0.1));
    for (name, extras) in [
        ("plant_step/ideal", PlantExtras::default()),
        (
            "plant_step/friction",
            PlantExtras {
                friction: Some(JointFriction::default()),
                rotor_inertia_kg_m2: None,
            },
        ),
    ] {
        let mut plant = PlantSimulator::new(model, extras, start, 4).unwrap();
        let tau = model.gravity(&start.q_rad);
        c.bench_function(name, |b| {
            b.iter(|| {
                plant
                    .step(0.001, black_box(&tau), black_box(&Vector3::zeros()))
                    .unwrap();
            })
        });
    }
}

criterion_group!(benches, plant_step);
criterion_main!(benches);
