//! steady-lab throughput: wall time to simulate one second (1000 control periods) of a
//! scenario with the default 2 RK4 sub-steps. Real-time factor = 1 s / measured time.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use steady_lab::scenario::{Scenario, Task};
use steady_lab::sim::run;

fn throughput(c: &mut Criterion) {
    let one_second = |task, encoder| Scenario {
        task,
        encoder,
        duration_s: 1.0,
        payload_events: vec![(0.0, 0.125)],
        ..Scenario::default()
    };
    let mut group = c.benchmark_group("lab_one_simulated_second");
    group.sample_size(50);
    for (name, scenario) in [
        ("setpoint", one_second(Task::SetPoint, false)),
        ("track", one_second(Task::Track, false)),
        ("track_encoder", one_second(Task::Track, true)),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| black_box(run(black_box(&scenario)).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
