//! Criterion benchmark of the unloaded TCA: one mesh cycle at 200 roll positions, every
//! tooth pair in range solved (base-pair sweep included), for the default (Table 1,
//! synthesized) pinion; with and without the contact ellipses. Target: < 1 s. Also the
//! local synthesis itself (building the synthesized set: drive side; coast side, which
//! synthesizes the drive side first).

use criterion::{criterion_group, criterion_main, Criterion};
use hypoid_config as config;
use hypoid_tca as tca;

fn tca_cycle(c: &mut Criterion) {
    let map = config::default_map();
    let Ok(p) = config::tca_params(&map) else { return };
    let Ok(set) = tca::build(&p) else { return };
    let mut g = c.benchmark_group("tca_one_mesh_cycle_200_positions");
    g.sample_size(10);
    g.bench_function("contacts", |b| b.iter(|| set.run(200, 1, None, false)));
    g.bench_function("contacts_and_ellipses", |b| b.iter(|| set.run(200, 1, None, true)));
    g.finish();
    let mut g = c.benchmark_group("tca_local_synthesis");
    g.sample_size(10);
    g.bench_function("drive", |b| b.iter(|| tca::build(&p)));
    let coast = tca::TcaParams { flank: tca::TcaFlank::Coast, ..p.clone() };
    g.bench_function("coast", |b| b.iter(|| tca::build(&coast)));
    g.finish();
}

criterion_group!(benches, tca_cycle);
criterion_main!(benches);
