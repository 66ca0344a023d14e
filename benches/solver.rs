//! Criterion benchmark of the physics core, linear and nonlinear (separating) cases,
//! outputs sampled at 25.6 kHz. Each iteration simulates 0.25 s (0.2 s settling plus the
//! 0.05 s timed span of `run_case`), so simulated seconds per wall second = 0.25 s / the
//! reported time. `hypoid_dynamics bench` prints the ratio of the timed span alone.

use criterion::{criterion_group, criterion_main, Criterion};
use hypoid_analysis::bench::{run_case, CASES};
use hypoid_config as config;
use hypoid_model::dynamics::GearPair;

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

/// The sensor chain of issue 15's speed target: 8 sensors × 6 inputs × 20 modes at
/// 25.6 kHz, with noise, ADC, A-weighting and 4 tracked orders each. One iteration is
/// 25 600 samples, one second of signal: the reported time is the fraction of a core
/// the chain takes (20 ms = 2 %), and time / 25 600 the cost per sample.
fn sensor_chain(c: &mut Criterion) {
    use hypoid_sensors::chain::ChainSpec;
    use hypoid_sensors::modal::ModalPath;
    use hypoid_sensors::orders::OrderSpec;
    use hypoid_sensors::{SensorBank, SensorKind, SensorSpec, TransferPath};
    let specs: Vec<SensorSpec> = (0..8)
        .map(|i| SensorSpec {
            name: format!("s{i}"),
            kind: if i % 4 == 3 { SensorKind::Microphone } else { SensorKind::Accelerometer },
            path: TransferPath::Modal(ModalPath {
                frequency_hz: (0..20).map(|k| 120.0 * 1.24f64.powi(k) + 7.0 * i as f64).collect(),
                damping_ratio: vec![0.02; 20],
                input_participation: (0..20)
                    .map(|k| std::array::from_fn(|j| 0.05 + 0.01 * ((k + j + i) % 5) as f64))
                    .collect(),
                output_participation: (0..20).map(|k| 0.1 + 0.02 * ((k + i) % 3) as f64).collect(),
            }),
            chain: ChainSpec { noise_rms: 0.003, adc_bits: 24, sensitivity: 0.0102, ..ChainSpec::default() },
            orders: OrderSpec::default(),
            a_weighting: None,
        })
        .collect();
    let Ok(mut bank) = SensorBank::new(&specs, 25600.0, 10) else { return };
    let mut out = [0.0; 8];
    let mut g = c.benchmark_group("sensor_bank_8x6x20_1s_25k6Hz");
    g.sample_size(20);
    g.bench_function("step", |b| {
        b.iter(|| {
            for n in 0..25600 {
                let t = n as f64 / 25600.0;
                let phase = std::f64::consts::TAU * 333.3 * t;
                let f = 1000.0 + 200.0 * phase.sin();
                bank.step(&[f, -f, 0.5 * f, f, 0.3 * f, -0.2 * f], phase, &mut out);
            }
            out[0]
        })
    });
    // The node's way: the samples of one 1 ms tick (25 or 26) at a time.
    let mut forces = vec![[0.0; 6]; 26];
    let mut phases = vec![0.0; 26];
    let mut outs = vec![0.0; 8 * 26];
    g.bench_function("step_block_tick", |b| {
        b.iter(|| {
            let (mut n, mut tick) = (0, 0);
            while n < 25600 {
                tick += 1;
                let len = tick * 128 / 5 - n;
                tick_input(n, &mut forces[..len], &mut phases[..len]);
                bank.step_block(&forces[..len], &phases[..len], &mut outs[..8 * len]);
                n += len;
            }
            outs[0]
        })
    });
    // The node's ticks run the bank after the model and beside other threads, so its
    // data arrive from further out in the cache hierarchy than in the loop above: the
    // same ticks with 8 MiB of other memory written between them, only the bank timed.
    // Hot and cold seconds interleaved in one process (a probe, 3 runs of 19 pairs):
    // fastest 13.6-14.2 against 16.1-16.8 ms per second of signal, +18-20 %; the node's
    // bank took 24-29 ms (README, Virtual sensors).
    let cold: usize = 8 << 20;
    let mut junk = vec![0u8; cold];
    g.bench_function("step_block_tick_cold_cache", |b| {
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            for _ in 0..iters {
                let (mut n, mut tick) = (0, 0);
                while n < 25600 {
                    tick += 1;
                    let len = tick * 128 / 5 - n;
                    tick_input(n, &mut forces[..len], &mut phases[..len]);
                    for x in junk.iter_mut().step_by(64) {
                        *x = x.wrapping_add(1);
                    }
                    let t0 = std::time::Instant::now();
                    bank.step_block(&forces[..len], &phases[..len], &mut outs[..8 * len]);
                    total += t0.elapsed();
                    n += len;
                }
            }
            std::hint::black_box(&junk);
            total
        })
    });
    g.finish();
}

/// Samples n, n + 1, … of the bearing forces (N) and mesh phase (rad) the sensor cases
/// step: a 333.3 Hz mesh tone on a static load.
fn tick_input(n: usize, forces: &mut [[f64; 6]], phases: &mut [f64]) {
    for (k, (f6, ph)) in forces.iter_mut().zip(phases.iter_mut()).enumerate() {
        let t = (n + k) as f64 / 25600.0;
        let phase = std::f64::consts::TAU * 333.3 * t;
        let f = 1000.0 + 200.0 * phase.sin();
        *f6 = [f, -f, 0.5 * f, f, 0.3 * f, -0.2 * f];
        *ph = phase;
    }
}

criterion_group!(benches, solver, sensor_chain);
criterion_main!(benches);
