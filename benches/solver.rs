//! Criterion benchmark of the physics core, linear and nonlinear (separating) cases,
//! outputs sampled at 25.6 kHz. Each iteration simulates 0.25 s (0.2 s settling plus the
//! 0.05 s timed span of `run_case`), so simulated seconds per wall second = 0.25 s / the
//! reported time. `hypoid_dynamics bench` prints the ratio of the timed span alone.

use criterion::{criterion_group, criterion_main, Criterion};
use hypoid_dynamics::analysis::bench::{run_case, CASES};
use hypoid_dynamics::config;
use hypoid_dynamics::physics::dynamics::GearPair;

fn solver(c: &mut Criterion) {
    let map = config::default_map();
    let pair = match config::model_params(&map).ok().and_then(|p| GearPair::new(&p).ok()) {
        Some(p) => p,
        None => return,
    };
    let Ok(control) = config::step_control(&map) else { return };
    let mut g = c.benchmark_group("simulate_50ms_25k6Hz");
    g.sample_size(10);
    for case in &CASES {
        g.bench_function(case.name, |b| b.iter(|| run_case(&pair, case, control, 25600.0, 0.05)));
    }
    g.finish();
}

criterion_group!(benches, solver);
criterion_main!(benches);
