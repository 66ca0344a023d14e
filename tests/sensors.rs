//! Virtual NVH sensors (issue 15): transfer paths against their H(f), superposition,
//! FRF files written by PyPI pyuff, malformed files, order levels against an FFT, and
//! the offline CLI.
//!
//! The references are independent of the code under test: H(f) of a modal model is
//! its closed form, coded again here; the UFF file is written by pyuff from numpy's
//! evaluation of the same closed form; the order levels are compared with rustfft.

mod common;

use std::f64::consts::TAU;
use std::path::PathBuf;
use std::process::Command;

use hypoid_config as config;
use hypoid_sensors::chain::ChainSpec;
use hypoid_sensors::frf::{self, UffNodes};
use hypoid_sensors::modal::ModalPath;
use hypoid_sensors::orders::OrderSpec;
use hypoid_sensors::{FrfPath, SensorBank, SensorKind, SensorSpec, TransferPath};
use rustfft::num_complex::Complex64;

const FS: f64 = 25600.0;

// A counting allocator, counting only on a thread that asks (the harness allocates on
// its own threads): `SensorBank::step` must allocate nothing.
struct Counting;
static ALLOCS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
thread_local! {
    static COUNT_HERE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        if COUNT_HERE.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        }
        unsafe { std::alloc::System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(p, l) }
    }
}
#[global_allocator]
static A: Counting = Counting;

/// Two sensors on the same modal path: an accelerometer, and a microphone with a noise
/// floor and a 16-bit ADC (so every part of the chain runs).
fn accelerometer_and_noisy_microphone() -> Vec<SensorSpec> {
    let mut specs = vec![spec("a", TransferPath::Modal(model())), spec("b", TransferPath::Modal(model()))];
    specs[1].kind = SensorKind::Microphone;
    specs[1].chain = ChainSpec { noise_rms: 0.01, adc_bits: 16, ..ChainSpec::default() };
    specs
}

#[test]
fn stepping_the_bank_does_not_allocate() {
    let specs = accelerometer_and_noisy_microphone();
    let mut bank = SensorBank::new(&specs, FS, 10).expect("bank");
    let mut out = [0.0; 2];
    COUNT_HERE.with(|c| c.set(true));
    let before = ALLOCS.load(std::sync::atomic::Ordering::SeqCst);
    for n in 0..20_000 {
        let t = n as f64 / FS;
        bank.step(&[(TAU * 300.0 * t).sin(); 6], TAU * 300.0 * t, &mut out);
        let _ = bank.levels(1);
    }
    // In blocks, as the node steps it (one tick's samples, and more than BLOCK).
    let forces = [[0.5; 6]; 100];
    let phases: [f64; 100] = std::array::from_fn(|k| 0.01 * k as f64);
    let mut outs = [0.0; 200];
    for len in [26, 100] {
        bank.step_block(&forces[..len], &phases[..len], &mut outs[..2 * len]);
    }
    bank.reset();
    bank.step(&[1.0; 6], 0.0, &mut out);
    let after = ALLOCS.load(std::sync::atomic::Ordering::SeqCst);
    COUNT_HERE.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations in step/step_block/levels/reset");
    assert!(bank.levels(1).windows == 0);
}

/// A housing-like model: 8 modes from 150 Hz to 9.2 kHz, 2–3 % damping, every input
/// coupled, some participations negative (so inputs' responses have antiresonances).
fn model() -> ModalPath {
    let f = [150.0, 410.0, 980.0, 1900.0, 3300.0, 5100.0, 7400.0, 9200.0];
    ModalPath {
        frequency_hz: f.to_vec(),
        damping_ratio: vec![0.03, 0.025, 0.02, 0.02, 0.02, 0.02, 0.02, 0.02],
        input_participation: (0..f.len())
            .map(|k| std::array::from_fn(|j| 0.04 + 0.05 * ((3 * k + 5 * j) % 7) as f64 / 6.0))
            .collect(),
        output_participation: vec![0.12, -0.2, 0.3, 0.15, -0.25, 0.2, 0.1, 0.18],
    }
}

/// H_j(jω) of a modal model, its closed form (Ewins §2.4), coded here again.
fn closed_form(m: &ModalPath, j: usize, f: f64) -> Complex64 {
    let s = Complex64::new(0.0, TAU * f);
    (0..m.frequency_hz.len())
        .map(|k| {
            let w = TAU * m.frequency_hz[k];
            m.output_participation[k] * m.input_participation[k][j] * s * s
                / (s * s + 2.0 * m.damping_ratio[k] * w * s + w * w)
        })
        .sum()
}

fn spec(name: &str, path: TransferPath) -> SensorSpec {
    SensorSpec {
        name: name.into(),
        kind: SensorKind::Accelerometer,
        path,
        chain: ChainSpec::default(),
        orders: OrderSpec::default(),
        a_weighting: None,
    }
}

/// The steady response of sensor 0 to a unit sine force at `f` Hz into input `j`,
/// as a phasor against the input at the time the output belongs to (the bank's
/// delay removed). `f` must be a whole number of Hz (1 s windows hold whole cycles).
fn measured(bank: &mut SensorBank, j: usize, f: f64) -> Complex64 {
    bank.reset();
    let d = bank.delay_samples() as f64;
    let settle = (bank.settling_time() * FS).ceil() as usize + 2 * FS as usize;
    let window = FS as usize;
    let mut out = [0.0];
    let mut x = Complex64::new(0.0, 0.0);
    for n in 0..settle + window {
        let t = n as f64 / FS;
        let mut forces = [0.0; 6];
        forces[j] = (TAU * f * t).sin();
        bank.step(&forces, 0.0, &mut out);
        if n >= settle {
            // The input's phasor is −j e^{jωt}: sin ωt = Im e^{jωt}.
            let tin = (n as f64 - d) / FS;
            x += out[0] * Complex64::from_polar(1.0, -TAU * f * tin);
        }
    }
    // y = |H| sin(ωt + φ) gives Σ y e^{−jωt} = (N/2) (−j) H.
    x * 2.0 / window as f64 / Complex64::new(0.0, -1.0)
}

/// 12 frequencies from 50 Hz to 10 kHz, on and between resonances.
const FREQS: [f64; 12] = [50.0, 151.0, 300.0, 980.0, 1500.0, 2500.0, 3300.0, 5000.0, 6200.0, 7400.0, 9200.0, 10000.0];

/// Asserts and returns (|amplitude error|, |phase error| in degrees).
fn assert_close(got: Complex64, want: Complex64, what: &str, amp_tol: f64, deg_tol: f64) -> (f64, f64) {
    let r = got / want;
    assert!(
        (r.norm() - 1.0).abs() < amp_tol && r.arg().to_degrees().abs() < deg_tol,
        "{what}: |H| off by {:.4} %, phase by {:.4}° (got {got}, want {want})",
        100.0 * (r.norm() - 1.0),
        r.arg().to_degrees()
    );
    ((r.norm() - 1.0).abs(), r.arg().to_degrees().abs())
}

#[test]
fn the_modal_path_follows_its_frf_within_half_a_percent_and_degree() {
    let m = model();
    let mut bank = SensorBank::new(&[spec("acc", TransferPath::Modal(m.clone()))], FS, 10).expect("bank");
    let rep = bank.report(0);
    eprintln!("modal path: {:?}", rep);
    assert!(rep.discretisation.amplitude < 0.005 && rep.discretisation.phase_deg < 0.5, "{rep:?}");
    let mut worst = (0.0f64, 0.0f64);
    for j in [0, 4] {
        for f in FREQS {
            let e = assert_close(
                measured(&mut bank, j, f),
                closed_form(&m, j, f),
                &format!("input {j} at {f} Hz"),
                0.005,
                0.5,
            );
            worst = (worst.0.max(e.0), worst.1.max(e.1));
        }
    }
    eprintln!("modal path, sine in at 12 frequencies: worst {:.4} % / {:.4}°", 100.0 * worst.0, worst.1);
}

fn frf_of(m: &ModalPath, f: &[f64], source: &str) -> frf::Frf {
    frf::Frf {
        source_name: source.into(),
        frequency_hz: f.to_vec(),
        values: f.iter().map(|x| std::array::from_fn(|j| closed_form(m, j, *x))).collect(),
        lines: (0..f.len()).map(|i| [i + 1; 6]).collect(),
    }
}

#[test]
fn the_frf_path_follows_its_data_within_half_a_percent_and_degree() {
    let m = model();
    let f: Vec<f64> = (0..=1100).map(|k| 20.0 + 10.0 * k as f64).collect();
    let path = TransferPath::Frf(FrfPath { data: frf_of(&m, &f, "synthetic"), poles: 16, max_residual: 0.005 });
    let mut bank = SensorBank::new(&[spec("acc", path)], FS, 10).expect("bank");
    let rep = bank.report(0);
    eprintln!("FRF path: {:?}", rep);
    let mut worst = (0.0f64, 0.0f64);
    for j in [1, 3] {
        for fr in FREQS {
            let want = closed_form(&m, j, fr);
            let e = assert_close(measured(&mut bank, j, fr), want, &format!("input {j} at {fr} Hz"), 0.005, 0.5);
            worst = (worst.0.max(e.0), worst.1.max(e.1));
        }
    }
    eprintln!("FRF path, sine in at 12 frequencies: worst {:.4} % / {:.4}°", 100.0 * worst.0, worst.1);
}

#[test]
fn superposition_of_the_inputs_holds_to_round_off() {
    let mut bank = SensorBank::new(&[spec("acc", TransferPath::Modal(model()))], FS, 10).expect("bank");
    // Six different forces: a static load plus tones and a chirp per input.
    let force = |j: usize, n: usize| {
        let t = n as f64 / FS;
        1000.0 * (j as f64 + 1.0)
            + 300.0 * (TAU * (97.0 + 413.0 * j as f64) * t).sin()
            + 50.0 * (TAU * 3000.0 * t * t).cos()
    };
    let n = 20_000;
    let run = |bank: &mut SensorBank, which: Option<usize>| -> Vec<f64> {
        bank.reset();
        let mut out = [0.0];
        (0..n)
            .map(|k| {
                let forces: [f64; 6] =
                    std::array::from_fn(|j| if which.is_none_or(|w| w == j) { force(j, k) } else { 0.0 });
                bank.step(&forces, 0.0, &mut out);
                out[0]
            })
            .collect()
    };
    let all = run(&mut bank, None);
    let parts: Vec<Vec<f64>> = (0..6).map(|j| run(&mut bank, Some(j))).collect();
    let scale = all.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(scale > 1.0, "the forces excite the sensor: {scale}");
    let worst = (0..n).map(|k| (all[k] - parts.iter().map(|p| p[k]).sum::<f64>()).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-11 * scale, "superposition off by {worst:e} of {scale:e}");
}

fn python_uff(path: &std::path::Path, m: &ModalPath) {
    let spec = serde_json::json!({
        "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio,
        "input_participation": m.input_participation, "output_participation": m.output_participation,
        "f_lo": 20, "f_hi": 11000, "df": 10,
    });
    let out = Command::new(common::python())
        .arg(common::peer_dir().join("write_uff58.py"))
        .arg(path)
        .arg(spec.to_string())
        .output()
        .expect("run python");
    assert!(out.status.success(), "write_uff58.py: {}", String::from_utf8_lossy(&out.stderr));
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sensors");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir.join(name)
}

/// A pyuff file loads through the params, and the realised path reproduces the file's
/// values within the fit's stated residual (measured by a sine at each checked point).
#[test]
fn a_pyuff_uff58_file_loads_and_is_reproduced_within_its_residual() {
    let m = model();
    let uff = tmp("housing.uff");
    python_uff(&uff, &m);
    let text = std::fs::read_to_string(&uff).expect("read uff");
    let data = frf::parse_uff58(&text, "housing.uff", UffNodes::default()).expect("parse");
    assert_eq!(data.frequency_hz.len(), 1099);
    let params = tmp("frf_params.yaml");
    std::fs::write(
        &params,
        "/**:\n  ros__parameters:\n    sensors:\n      names: [acc]\n      acc:\n        kind: accelerometer\n        path: frf\n        frf:\n          file: housing.uff\n          poles: 16\n          max_residual: 0.005\n",
    )
    .expect("write params");
    let map = config::load_map(Some(&params), "hypoid_dynamics").expect("params");
    let specs = config::sensor_specs(&map, params.parent()).expect("specs");
    let mut bank = SensorBank::new(&specs, FS, 10).expect("bank");
    let rep = bank.report(0);
    eprintln!("pyuff FRF path: {rep:?}");
    assert!(rep.fit_residual < 0.005, "{rep:?}");
    // Every 97th data point up to 10 kHz (all on whole Hz), inputs 2 and 5.
    let mut checked = 0;
    for j in [2, 5] {
        for i in (3..data.frequency_hz.len()).step_by(97) {
            let f = data.frequency_hz[i];
            if f > 10000.0 {
                break;
            }
            let got = measured(&mut bank, j, f);
            let want = data.values[i][j];
            let e = (got - want).norm() / want.norm();
            // The sine measurement itself is exact to ~1e-6 (whole cycles, settled).
            assert!(e <= rep.fit_residual + 1e-5, "input {j} at {f} Hz: {e:e} > residual {:e}", rep.fit_residual);
            checked += 1;
        }
    }
    assert!(checked >= 20);
}

/// Truncations, corrupt numbers, a non-monotone axis and wrong datasets all give
/// `file:line:` errors (a line inside the file), never a panic or a silent load.
#[test]
fn malformed_uff_files_give_file_and_line_errors() {
    let m = model();
    let uff = tmp("mutate.uff");
    python_uff(&uff, &m);
    let good = std::fs::read_to_string(&uff).expect("read");
    let lines: Vec<&str> = good.lines().collect();
    let n = lines.len();
    let join = |v: &[String]| v.join("\n") + "\n";
    let owned: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    let mut mutants: Vec<(String, String)> = vec![];
    // Mutants whose error must point at one line (1-based).
    let mut at_line: Vec<(String, usize)> = vec![];
    for cut in [1, 2, 7, 9, 12, 14, 500, n / 2, n - 2] {
        mutants.push((format!("truncated to {cut} lines"), join(&owned[..cut])));
    }
    // Cut mid-line too.
    mutants.push(("truncated mid-line".into(), good[..good.len() / 3].to_string()));
    let first_data = 13; // index (0-based) of the first data row of the first dataset
                         // Replace one number of a data line (its frequency, re or im).
    for (what, token, bad) in [
        ("corrupt frequency", 0, "2.2x0000e+02"),
        ("corrupt real part", 1, "-1.2.3e-01"),
        ("corrupt exponent", 2, "4.0e+0-1"),
        ("NaN value", 1, "NaN"),
        ("infinite value", 2, "inf"),
    ] {
        let mut v = owned.clone();
        let mut toks: Vec<String> = v[first_data + 20].split_whitespace().map(str::to_string).collect();
        toks[token] = bad.to_string();
        v[first_data + 20] = format!("  {}", toks.join("  "));
        mutants.push((what.into(), join(&v)));
        at_line.push((what.to_string(), first_data + 21));
    }
    let mut v = owned.clone();
    v.swap(first_data + 30, first_data + 31);
    mutants.push(("frequencies out of order".into(), join(&v)));
    // The second of the two swapped rows is the one that does not increase.
    at_line.push(("frequencies out of order".into(), first_data + 32));
    let mut v = owned.clone();
    v[7] = v[7].replacen("    4 ", "    1 ", 1);
    mutants.push(("function type 1 (time response)".into(), join(&v)));
    let mut v = owned.clone();
    v[1] = v[1].replacen("58", "55", 1);
    v.iter_mut().filter(|l| l.trim() == "58").for_each(|l| *l = "    55".into());
    mutants.push(("dataset 55 instead of 58".into(), join(&v)));
    let mut v = owned.clone();
    v[8] = v[8].replacen("         6", "         4", 1);
    mutants.push(("real ordinate data".into(), join(&v)));
    let mut v = owned.clone();
    v[8] = v[8].replacen("      1099", "      1100", 1);
    mutants.push(("point count off by one".into(), join(&v)));
    let mut v = owned.clone();
    v[10] = v[10].replacen("        12", "         8", 1);
    mutants.push(("displacement, not acceleration".into(), join(&v)));
    for (what, text) in &mutants {
        let r = std::panic::catch_unwind(|| frf::parse_uff58(text, "mutate.uff", UffNodes::default()));
        let e = match r {
            Ok(Err(e)) => e,
            Ok(Ok(_)) => panic!("{what}: loaded"),
            Err(_) => panic!("{what}: panicked"),
        };
        let s = e.to_string();
        assert!(s.starts_with("mutate.uff:") && e.line >= 1 && e.line <= n + 1, "{what}: {s}");
        if let Some((_, l)) = at_line.iter().find(|(w, _)| w == what) {
            assert_eq!(e.line, *l, "{what}: {s}");
        }
        eprintln!("{what}: {s}");
    }
}

/// The bank's order levels against rustfft of the same waveform over the same whole
/// pinion revolution, from the model itself at a speed of 512 samples a revolution.
#[test]
fn order_levels_equal_an_fft_over_whole_cycles() {
    use hypoid_model::dynamics::GearPair;
    use hypoid_model::simulator::{SimConfig, Simulator};
    let map = config::default_map();
    let p = config::model_params(&map).expect("params");
    let pair = GearPair::new(&p).expect("pair");
    let speed = TAU * FS / 512.0; // 50 rev/s: 512 samples per pinion revolution
    let kind = config::model_kind(&map).expect("model");
    let cfg =
        SimConfig { kind, torque: 226.0, speed, sample_rate: FS, control: config::step_control(&map).expect("solver") };
    let mut sim = Simulator::new(pair, cfg).expect("sim");
    let mut s = spec("acc", TransferPath::Modal(model()));
    s.orders = OrderSpec { mesh_orders: vec![1.0, 2.0, 3.0], shaft_orders: vec![1.0, 2.0], window_revolutions: 2 };
    let mut bank = SensorBank::new(&[s], FS, 10).expect("bank");
    let mut wave = vec![];
    let mut out = [0.0];
    sim.advance(0.6, |smp| {
        // The model has mesh orders only: add a pinion runout (1× and 2× shaft order, as
        // an eccentric pinion would) so the shaft orders have content too.
        let shaft = smp.mesh_phase / 10.0;
        let runout = 150.0 * (shaft + 0.3).cos() + 40.0 * (2.0 * shaft - 1.1).cos();
        let f = [
            smp.pinion_bearing[0] + runout,
            smp.pinion_bearing[1],
            smp.pinion_bearing[2] + 0.5 * runout,
            smp.gear_bearing[0],
            smp.gear_bearing[1],
            smp.gear_bearing[2],
        ];
        bank.step(&f, smp.mesh_phase, &mut out);
        wave.push(out[0]);
    })
    .expect("simulate");
    let lv = bank.levels(0);
    assert!(lv.windows >= 10, "{lv:?}");
    assert_eq!(lv.window_samples, 1024, "two revolutions of 512 samples: {lv:?}");
    let a = lv.window_first_sample as usize;
    let x: Vec<Complex64> = wave[a..a + 1024].iter().map(|v| Complex64::new(*v, 0.0)).collect();
    let mut buf = x.clone();
    rustfft::FftPlanner::new().plan_fft_forward(1024).process(&mut buf);
    let rms_bin = |k: usize| buf[k].norm() * 2.0 / 1024.0 / std::f64::consts::SQRT_2;
    for o in &lv.orders[..lv.order_count] {
        let bin = (o.shaft_order * 2.0).round() as usize; // 2 revolutions in the window
        let want = rms_bin(bin);
        eprintln!(
            "shaft order {}: tracked {:.6e}, FFT {:.6e} ({:+.2e})",
            o.shaft_order,
            o.rms,
            want,
            o.rms / want - 1.0
        );
        assert!(want > 1e-3, "order {} has content: {want:e}", o.shaft_order);
        assert!((o.rms / want - 1.0).abs() < 0.005, "shaft order {}: {} against FFT {}", o.shaft_order, o.rms, want);
    }
    let rms = (wave[a..a + 1024].iter().map(|v| v * v).sum::<f64>() / 1024.0).sqrt();
    assert!((lv.rms / rms - 1.0).abs() < 1e-9, "{} against {rms}", lv.rms);
}

/// A path from pinion x that is a pure gain above its one mode (1 unit/N well above
/// 20 Hz), for the level tests.
fn pure_gain_path() -> ModalPath {
    ModalPath {
        frequency_hz: vec![20.0],
        damping_ratio: vec![0.5],
        input_participation: vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]],
        output_participation: vec![1.0],
    }
}

/// The microphone level is A-weighted dB re 20 µPa: a 1 kHz tone (0 dB weighting)
/// of 1 Pa RMS reads 94.0 dB(A), a 100 Hz tone 19.1 dB less (IEC 61672-1 Table 3).
#[test]
fn microphone_levels_are_a_weighted() {
    let m = pure_gain_path();
    let mut s = spec("mic", TransferPath::Modal(m.clone()));
    s.kind = SensorKind::Microphone;
    s.orders = OrderSpec { mesh_orders: vec![1.0], shaft_orders: vec![], window_revolutions: 1 };
    let mut bank = SensorBank::new(&[s], FS, 10).expect("bank");
    for f in [1000.0, 100.0] {
        let a_db = hypoid_sensors::weighting::a_db(f);
        bank.reset();
        let h = closed_form(&m, 0, f).norm();
        let amp = std::f64::consts::SQRT_2 / h; // 1 Pa RMS at the microphone
        let mut out = [0.0];
        // Mesh frequency = the tone: one window per 10 cycles.
        for n in 0..(2.0 * FS) as usize {
            let t = n as f64 / FS;
            bank.step(&[amp * (TAU * f * t).sin(), 0.0, 0.0, 0.0, 0.0, 0.0], TAU * f * t, &mut out);
        }
        let lv = bank.levels(0);
        assert!((lv.rms - 1.0).abs() < 0.01, "{f} Hz: {lv:?}");
        let want = 20.0 * (1.0f64 / 20e-6).log10() + a_db;
        assert!((lv.level_db - want).abs() < 0.1, "{f} Hz: {} dB(A) against {want}", lv.level_db);
        assert!((lv.orders[0].rms - 1.0).abs() < 0.01, "{f} Hz: mesh order 1 {:?}", lv.orders[0]);
    }
}

/// A-weighting follows the sensor's `a_weighting`: by default microphones only. Without
/// it `a_weighted_rms` is NaN and `level_db` is of the reading itself (a 100 Hz tone of
/// 1 Pa RMS reads 94.0 dB, not 74.9 dB(A)); an accelerometer that asks for it gets
/// the weighted RMS a microphone with the same path gets.
#[test]
fn a_weighting_is_for_microphones_unless_asked() {
    let m = pure_gain_path();
    let sensor = |name: &str, kind: SensorKind, a_weighting: Option<bool>| SensorSpec {
        kind,
        a_weighting,
        orders: OrderSpec { mesh_orders: vec![1.0], shaft_orders: vec![], window_revolutions: 1 },
        ..spec(name, TransferPath::Modal(m.clone()))
    };
    let specs = [
        sensor("acc", SensorKind::Accelerometer, None),
        sensor("acc_a", SensorKind::Accelerometer, Some(true)),
        sensor("mic", SensorKind::Microphone, None),
        sensor("mic_z", SensorKind::Microphone, Some(false)),
    ];
    assert_eq!(specs.iter().map(SensorSpec::a_weighted).collect::<Vec<_>>(), [false, true, true, false]);
    let mut bank = SensorBank::new(&specs, FS, 10).expect("bank");
    let f = 100.0;
    let amp = std::f64::consts::SQRT_2 / closed_form(&m, 0, f).norm(); // 1 unit RMS
    let mut out = [0.0; 4];
    for n in 0..(2.0 * FS) as usize {
        let t = n as f64 / FS;
        bank.step(&[amp * (TAU * f * t).sin(), 0.0, 0.0, 0.0, 0.0, 0.0], TAU * f * t, &mut out);
    }
    let lv: Vec<_> = (0..4).map(|i| bank.levels(i)).collect();
    for l in &lv {
        assert!((l.rms - 1.0).abs() < 0.01 && l.windows > 0, "{l:?}");
    }
    let a = 10f64.powf(hypoid_sensors::weighting::a_db(f) / 20.0);
    assert!(lv[0].a_weighted_rms.is_nan() && lv[3].a_weighted_rms.is_nan(), "{lv:?}");
    for l in [&lv[1], &lv[2]] {
        assert!((l.a_weighted_rms / a - 1.0).abs() < 0.02, "{} against {a}", l.a_weighted_rms);
    }
    assert_eq!(lv[1].a_weighted_rms, lv[2].a_weighted_rms, "the same path and weighting");
    // 1 m/s² re 1 µm/s²: 120 dB; weighted: 120 + A(100 Hz).
    assert!((lv[0].level_db - 120.0).abs() < 0.1, "{}", lv[0].level_db);
    assert!((lv[1].level_db - (120.0 + 20.0 * a.log10())).abs() < 0.1, "{}", lv[1].level_db);
    assert!((lv[3].level_db - 94.0).abs() < 0.1, "{}", lv[3].level_db);
    assert!((lv[2].level_db - (94.0 + 20.0 * a.log10())).abs() < 0.1, "{}", lv[2].level_db);
}

/// An accelerometer waterfall from the example params is one command.
#[test]
fn waterfall_of_an_accelerometer_from_the_example_params() {
    let out = tmp("waterfall");
    let params = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/axle_housing_sensors.yaml");
    let o = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args([
            "waterfall",
            "--torque",
            "226",
            "--from-rpm",
            "2000",
            "--to-rpm",
            "3000",
            "--steps",
            "3",
            "--json",
            "--quiet",
        ])
        .args(["--output", "sensor:acc_pinion", "--params"])
        .arg(&params)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(doc["unit"], "m/s²");
    assert_eq!(doc["output"], "sensor:acc_pinion");
    let amp = doc["amplitude"].as_array().expect("amplitude");
    assert_eq!(amp.len(), 3);
    // Mesh order 1 (bin 8) is there and finite.
    for a in amp {
        let v = a[8].as_f64().expect("number");
        assert!(v.is_finite() && v > 0.0, "{a}");
    }
    assert!(out.join("waterfall_order.png").exists());
    // An unknown sensor is a usage error naming it.
    let o = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(["waterfall", "--torque", "226", "--from-rpm", "2000", "--to-rpm", "3000", "--output", "sensor:nope"])
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope"));
}

/// The example params' three sensors load and realise within the bounds; their
/// measured accuracy is printed for the README.
#[test]
fn the_example_sensors_realise_within_half_a_percent() {
    let params = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/axle_housing_sensors.yaml");
    let map = config::load_map(Some(&params), "hypoid_dynamics").expect("params");
    let specs = config::sensor_specs(&map, params.parent()).expect("specs");
    assert_eq!(specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["acc_pinion", "acc_gear", "mic"]);
    let bank = SensorBank::new(&specs, FS, 10).expect("bank");
    for i in 0..bank.len() {
        let r = bank.report(i);
        eprintln!("{}: {:?}", bank.name(i), r);
        assert!(r.discretisation.amplitude < 0.005 && r.discretisation.phase_deg < 0.5, "{}: {r:?}", bank.name(i));
    }
    assert_eq!(bank.kind(2), SensorKind::Microphone);
    assert_eq!(bank.kind(2).unit(), "Pa");
}

/// Sample n of six bearing forces with a static part and tones across the band (N), and
/// its mesh phase (rad, 333.3 Hz).
fn mixed_input(n: usize) -> ([f64; 6], f64) {
    let t = n as f64 / FS;
    let f = [
        1000.0 + 300.0 * (TAU * 333.3 * t).sin(),
        -200.0 * (TAU * 1210.0 * t).cos(),
        50.0 * (TAU * 7300.0 * t).sin(),
        800.0,
        -100.0 * (TAU * 95.0 * t).sin(),
        20.0 * (TAU * 4400.0 * t).cos(),
    ];
    (f, TAU * 333.3 * t)
}

/// Levels as text, to compare them exactly (Debug prints the shortest repr that reads
/// back, so equal text is equal values) with NaN equal to NaN (an accelerometer's
/// `a_weighted_rms`).
fn levels_bits(l: hypoid_sensors::SensorLevels) -> String {
    format!("{l:?}")
}

/// The AVX2 build of the stepping loop gives the baseline build's values bit for bit
/// (the same on a CPU without AVX2, where both are the baseline).
#[test]
fn the_wide_and_the_baseline_step_agree_exactly() {
    let specs = accelerometer_and_noisy_microphone();
    let mut wide = SensorBank::new(&specs, FS, 10).expect("bank");
    let mut base = SensorBank::new(&specs, FS, 10).expect("bank");
    wide.set_wide(true);
    base.set_wide(false);
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    for n in 0..30_000 {
        let (f, phase) = mixed_input(n);
        wide.step(&f, phase, &mut a);
        base.step(&f, phase, &mut b);
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "sample {n}");
    }
    for i in 0..2 {
        assert_eq!(levels_bits(wide.levels(i)), levels_bits(base.levels(i)));
        assert!(wide.levels(i).windows > 0);
    }
}

/// Stepping in blocks of any length (the node's ticks, pieces longer than the bank's
/// BLOCK, single samples) gives the values of stepping sample by sample, bit for bit,
/// in the AVX2 and in the baseline build, and the same levels.
#[test]
fn blocks_of_any_length_equal_single_steps() {
    let specs = accelerometer_and_noisy_microphone();
    let input = mixed_input;
    let total = 30_000;
    let mut single = SensorBank::new(&specs, FS, 10).expect("bank");
    let mut want = vec![[0.0; 2]; total];
    for (n, w) in want.iter_mut().enumerate() {
        let (f, p) = input(n);
        single.step(&f, p, w);
    }
    for wide in [true, false] {
        let mut bank = SensorBank::new(&specs, FS, 10).expect("bank");
        bank.set_wide(wide);
        // Lengths cycling through 1, 25, 26, 63, 64, 65, 200 (> BLOCK, taken in pieces).
        let lengths = [1, 25, 26, 63, 64, 65, 200];
        let (mut n, mut i) = (0, 0);
        while n < total {
            let len = lengths[i % lengths.len()].min(total - n);
            i += 1;
            let (forces, phases): (Vec<[f64; 6]>, Vec<f64>) = (n..n + len).map(input).unzip();
            let mut out = vec![0.0; 2 * len];
            bank.step_block(&forces, &phases, &mut out);
            for k in 0..len {
                for s in 0..2 {
                    assert_eq!(
                        out[s * len + k].to_bits(),
                        want[n + k][s].to_bits(),
                        "wide {wide}, sample {}, sensor {s}",
                        n + k
                    );
                }
            }
            n += len;
        }
        for s in 0..2 {
            assert_eq!(levels_bits(bank.levels(s)), levels_bits(single.levels(s)), "wide {wide}");
            assert!(bank.levels(s).windows > 0);
        }
    }
}
