//! Virtual sensors in the node (issue 15): the example housing's three sensors over
//! Cyclone DDS (a third-party peer) and in the recording (PyPI `mcap` +
//! `mcap-ros2-support`). The sensor signals are checked against the library's own
//! sensor bank run offline on the bearing forces the peer received in the model's
//! waveform: the node must deliver exactly that, on the same sample grid, stamped at
//! the time of the forces it comes from.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use hypoid_config as config;
use hypoid_sensors::SensorBank;

const PARAMS: &str = "params/axle_housing_sensors.yaml";
const SENSORS: [&str; 3] = ["acc_pinion", "acc_gear", "mic"];

/// Noise and ADC off: the offline bank must then reproduce the node's readings to
/// round-off (with them on, the seeded noise would need the run from its first sample).
fn overrides() -> Vec<(String, String)> {
    SENSORS
        .iter()
        .flat_map(|s| {
            [(format!("sensors.{s}.noise_rms"), "0.0".to_string()), (format!("sensors.{s}.adc_bits"), "0".to_string())]
        })
        .collect()
}

fn bag_dir() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("sensors_node");
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn contiguous(blocks: &[(u64, u64)]) -> Vec<(u64, u64)> {
    blocks.windows(2).filter(|w| w[1].0 != w[0].0 + w[0].1).map(|w| (w[0].0 + w[0].1, w[1].0)).collect()
}

#[test]
fn sensor_signals_reach_a_cyclone_peer_and_the_recording_as_the_library_computes_them() {
    let domain = common::free_domain();
    let bag = bag_dir();
    let mut args: Vec<String> = ["node", "--ros-args", "--params-file", PARAMS, "-p", "record.enabled:=true", "-p"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(format!("record.path:={}", bag.display()));
    for (k, v) in overrides() {
        args.push("-p".into());
        args.push(format!("{k}:={v}"));
    }
    let node = Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
        .args(&args)
        .envs(common::node_env(domain))
        .env("RUST_LOG", "info,rustdds=error,rustdds::network::udp_listener=off,ros2_client=warn")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("node");
    let mut peer_args = vec!["--wait-discovery", "15", "--duration", "2.5", "--waveform-all"];
    for s in SENSORS {
        peer_args.extend(["--sensor", s]);
    }
    let r = common::run_peer(domain, peer_args, Duration::from_secs(90));
    let _ = Command::new("kill").arg("-INT").arg(node.id().to_string()).status();
    let t0 = Instant::now();
    let mut node = node;
    while t0.elapsed() < Duration::from_secs(15) && matches!(node.try_wait(), Ok(None)) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = node.kill();
    let out = node.wait_with_output().expect("node output");
    let log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(0), "{log}");

    // The model's waveform as the peer received it: forces by grid index, and stamps.
    let wave = r["topics"]["waveform"]["blocks"].as_array().cloned().unwrap_or_default();
    assert!(wave.len() > 150, "waveform blocks received: {}", wave.len());
    let mut forces: std::collections::BTreeMap<u64, [f64; 6]> = Default::default();
    let mut wave_stamp: std::collections::BTreeMap<u64, f64> = Default::default();
    for b in &wave {
        let first = b["first_index"].as_u64().unwrap_or(0);
        wave_stamp.insert(first, b["stamp"].as_f64().unwrap_or(f64::NAN));
        let cols: Vec<Vec<f64>> = [
            "pinion_bearing_force_x",
            "pinion_bearing_force_y",
            "pinion_bearing_force_z",
            "gear_bearing_force_x",
            "gear_bearing_force_y",
            "gear_bearing_force_z",
        ]
        .iter()
        .map(|k| common::f64s(&b[*k]))
        .collect();
        let n = cols.iter().map(Vec::len).min().unwrap_or(0);
        for (k, i) in (first..first + n as u64).enumerate() {
            forces.insert(i, std::array::from_fn(|c| cols[c][k]));
        }
    }

    // The library's bank, built from the same parameters.
    let mut map = config::load_map(Some(Path::new(PARAMS)), "hypoid_dynamics").expect("params");
    let mut given = config::ParamMap::new();
    for (k, v) in overrides() {
        given.insert(k.clone(), config::parse_override_value(&k, &v).expect("override"));
    }
    config::merge_into(&mut map, given).expect("merge");
    let specs = config::sensor_specs(&map, None).expect("sensor specs");
    let mut bank = SensorBank::new(&specs, 25600.0, 10).expect("bank");
    // settling_time is the slowest decay to e^-7; three of them leave e^-21 (1e-9) of
    // the cold start's mismatch.
    let settle = (3.0 * bank.settling_time() * 25600.0).ceil() as u64;
    let delay = bank.delay_samples() as u64;
    // Offline readings by grid index, from the first received sample on: the bank's
    // output k belongs to input k - delay.
    let (&first, _) = forces.iter().next().expect("forces");
    let mut offline: Vec<Vec<(u64, f64)>> = vec![vec![]; SENSORS.len()];
    let mut y = vec![0.0; SENSORS.len()];
    for (expect, (&i, f)) in (first..).zip(&forces) {
        if i != expect {
            break; // the peer's waveform had a gap: compare what came before it
        }
        bank.step(f, 0.0, &mut y);
        let k = i - first;
        if k >= delay {
            for s in 0..SENSORS.len() {
                offline[s].push((i - delay, y[s]));
            }
        }
    }

    let mut compared = 0usize;
    for (s, name) in SENSORS.iter().enumerate() {
        let w = &r["topics"][format!("sensors/{name}/waveform")];
        let blocks = w["blocks"].as_array().cloned().unwrap_or_default();
        assert!(blocks.len() > 150, "{name}: {} waveform blocks", blocks.len());
        assert_eq!(w["nonfinite"].as_u64(), Some(0), "{name}: non-finite samples");
        let idx: Vec<(u64, u64)> =
            blocks.iter().filter_map(|b| Some((b["first_index"].as_u64()?, b["length"].as_u64()?))).collect();
        assert!(contiguous(&idx).is_empty(), "{name}: gaps at the peer {:?}", contiguous(&idx));
        let unit = if *name == "mic" { "Pa" } else { "m/s^2" };
        let mut by_index: std::collections::HashMap<u64, f64> = Default::default();
        for b in &blocks {
            assert_eq!(b["name"], *name);
            assert_eq!(b["unit"], unit);
            assert_eq!(b["sample_rate"].as_f64(), Some(25600.0));
            let fi = b["first_index"].as_u64().unwrap_or(0);
            // Stamped at the time of the forces it comes from: the model's block of the
            // same first index has the same stamp.
            if let Some(ws) = wave_stamp.get(&fi) {
                let ss = b["stamp"].as_f64().unwrap_or(f64::NAN);
                assert!((ss - ws).abs() < 1e-6, "{name}: block {fi} stamped {ss}, the forces' block {ws}");
            }
            for (k, v) in common::f64s(&b["samples"]).into_iter().enumerate() {
                by_index.insert(fi + k as u64, v);
            }
        }
        // After the offline bank has settled from its cold start, the node's readings are
        // the bank's on the forces of the same grid indices.
        // The sensor's blocks trail the forces' block of the same samples by a hand-off
        // (the realisation's delay): the peer may stop after a forces block whose sensor
        // block had not yet arrived, so compare up to the last sensor sample received.
        let last_received = by_index.keys().max().copied().unwrap_or(0);
        let tail: Vec<&(u64, f64)> = offline[s].iter().skip(settle as usize).filter(|x| x.0 <= last_received).collect();
        assert!(tail.len() > 25600, "{name}: {} samples to compare after {settle} of settling", tail.len());
        let rms = (tail.iter().map(|x| x.1 * x.1).sum::<f64>() / tail.len() as f64).sqrt();
        assert!(rms > 0.0);
        let mut worst = 0.0f64;
        for &&(i, v) in &tail {
            let got = by_index.get(&i).unwrap_or_else(|| panic!("{name}: sample {i} not received"));
            worst = worst.max((got - v).abs());
            compared += 1;
        }
        eprintln!(
            "measured: {name} rms {rms:.4e} {unit}, worst |node - offline bank| {worst:.2e} over {} samples",
            tail.len()
        );
        assert!(worst <= 1e-6 * rms, "{name}: node and library differ by {worst} (rms {rms})");

        // Levels: one a window (one pinion revolution), at the 2000 rpm default:
        // 30 ms windows, mesh order 1 at 333.3 Hz.
        let l = &r["topics"][format!("sensors/{name}/levels")];
        let n = l["count"].as_u64().unwrap_or(0);
        assert!(n > 50, "{name}: {n} levels messages in 2.5 s");
        let dur = common::f64s(&l["window_duration"]);
        let last = dur.last().copied().unwrap_or(0.0);
        assert!((last - 0.03).abs() < 0.03 * 0.01, "{name}: window {last} s");
        let f1 = l["order_frequency"].as_array().and_then(|a| a.last()).and_then(|v| v[0].as_f64()).unwrap_or(0.0);
        assert!((f1 - 2000.0 / 60.0 * 10.0).abs() < 0.5, "{name}: mesh order 1 at {f1} Hz");
        let lrms = common::f64s(&l["rms"]);
        assert!(lrms.iter().all(|x| *x > 0.0), "{name}: levels rms {lrms:?}");
        // A-weighted: the microphone, not the accelerometers (NaN on the wire, which the
        // peer turns into null and counts).
        let aw = l["a_weighted_rms"].as_array().cloned().unwrap_or_default();
        assert_eq!(aw.len() as u64, n, "{name}: a_weighted_rms of every message");
        if *name == "mic" {
            assert!(aw.iter().all(|x| x.as_f64().is_some_and(|x| x > 0.0)), "{name}: {aw:?}");
        } else {
            assert!(aw.iter().all(|x| x.is_null()) && l["nonfinite"].as_u64() == Some(n), "{name}: {aw:?}");
        }
        let db = common::f64s(&l["level_db"]);
        assert!(db.iter().filter(|x| x.is_finite()).count() as u64 == n, "{name}: level_db {db:?}");
    }
    assert!(compared > 3 * 25600);

    // The recording: every sensor topic, typed, contiguous, as many as the node counted.
    let d = common::read_bag(&bag.join("sensors_node_0.mcap"));
    let counts = common::node_counts(&log);
    for name in SENSORS {
        for (what, ty) in [("waveform", "hypoid_msgs/msg/SensorWaveform"), ("levels", "hypoid_msgs/msg/SensorLevels")] {
            let topic = format!("/hypoid_dynamics/sensors/{name}/{what}");
            assert_eq!(d["topics"][&topic]["type"], ty, "{topic}");
            let node_n = counts.iter().find(|(k, _)| *k == topic).map(|x| x.1);
            assert!(node_n.unwrap_or(0) > 0, "{topic}: node count {node_n:?}");
            assert_eq!(d["topics"][&topic]["count"].as_u64(), node_n, "{topic}: bag vs node counter");
        }
        let rows =
            d["sensors"][format!("/hypoid_dynamics/sensors/{name}/waveform")].as_array().cloned().unwrap_or_default();
        let mut idx: Vec<(u64, u64)> = rows.iter().filter_map(|x| Some((x[0].as_u64()?, x[1].as_u64()?))).collect();
        idx.sort();
        assert_eq!(idx.first().map(|x| x.0), Some(0), "{name}: the recording starts at sample 0");
        assert!(contiguous(&idx).is_empty(), "{name}: gaps in the recording {:?}", contiguous(&idx));
    }
}
