//! Offline NVH analyses: sweeps, spectra, waterfalls (CLI outputs) and the LTI sweep
//! against the frequency-domain solution.

use std::path::PathBuf;
use std::process::Command;

use hypoid_analysis::sweep::{frequencies, sweep, SweepConfig};
use hypoid_config as config;
use hypoid_model::dynamics::{GearPair, ModelKind};
use hypoid_model::modal::{harmonic_response, linear_model};
use hypoid_model::simulator::SimConfig;

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("nvh").join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn lti_sweep_equals_frequency_domain() {
    let map = config::default_map();
    let pair = GearPair::new(&config::model_params(&map).expect("params")).expect("geometry");
    let torque = 226.0;
    let cfg = SweepConfig {
        sim: SimConfig {
            kind: ModelKind::Lti,
            torque,
            speed: 100.0,
            sample_rate: 1000.0,
            control: config::step_control(&map).expect("solver"),
        },
        mesh_hz: frequencies(150.0, 1950.0, 100.0),
        settle_cycles: 400.0,
        record_cycles: 40.0,
        samples_per_cycle: 64.0,
        lte_harmonics: None,
        stiffness: None,
    };
    let pts = sweep(&pair, &cfg, |_| {}).expect("sweep");
    let mesh = pair.mesh.at_torque(torque);
    let lm = linear_model(&pair, &mesh);
    for p in &pts {
        // RMS over the LTE harmonics r = 1..3 at r·ωm (linear: they superpose).
        let mut ms = 0.0;
        for r in 1..=mesh.lte.harmonics {
            let amp = mesh.lte.amplitude(r);
            let w = std::f64::consts::TAU * p.mesh_hz * r as f64;
            ms += 0.5 * harmonic_response(&lm, w, amp).mesh_force.norm_sqr();
        }
        let fd = ms.sqrt();
        // Half-open recording windows (no phase counted twice): 5e-5 here; 4.5e-4 when
        // both ends of the window were kept.
        assert!(
            (p.force_rms - fd).abs() < 1e-4 * fd,
            "{} Hz: sweep {} vs frequency domain {fd}",
            p.mesh_hz,
            p.force_rms
        );
    }
}

#[test]
fn sweep_spectrum_waterfall_write_their_files() {
    let bin = env!("CARGO_BIN_EXE_hypoid_dynamics");
    let d = tmp("sweep");
    let o = Command::new(bin)
        .args([
            "sweep", "--torque", "113", "--from", "1350", "--to", "1550", "--step", "20", "--quiet", "--json", "--out",
        ])
        .arg(&d)
        .output()
        .expect("sweep");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let s = &v["sweeps"][0];
    assert_eq!(s["torque_nm"].as_f64(), Some(113.0));
    let bands = s["separated_bands_hz"]["down"].as_array().expect("separated bands");
    assert!(!bands.is_empty(), "113 N·m separates near the top mode: {s}");
    assert_eq!(s["max_back_side_fraction"].as_f64(), Some(0.0));
    for f in
        ["sweep.csv", "sweep.json", "mesh_force_rms.png", "mesh_force_rms.svg", "separated_fraction.png", "dte_rms.svg"]
    {
        let m = std::fs::metadata(d.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(m.len() > 500, "{f} too small");
    }
    let csv = std::fs::read_to_string(d.join("sweep.csv")).expect("csv");
    assert!(csv.starts_with("torque [N*m],direction,mesh_frequency [Hz]"));
    assert_eq!(csv.lines().count(), 1 + 2 * 11);

    // Fig. 10's comparison in one command: several models side by side.
    let d = tmp("sweep_models");
    let o = Command::new(bin)
        .args(["sweep", "--torque", "509", "--from", "330", "--to", "350", "--step", "10", "--direction", "up"])
        .args(["--model", "nltv,nlti,lti", "--quiet", "--json", "--out"])
        .arg(&d)
        .output()
        .expect("sweep");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let models: Vec<&str> =
        v["sweeps"].as_array().expect("sweeps").iter().filter_map(|s| s["model"].as_str()).collect();
    assert_eq!(models, ["nltv", "nlti", "lti"]);
    let rms = |i: usize| v["sweeps"][i]["up"][1]["force_rms"].as_f64().unwrap_or(0.0);
    assert!(rms(0) > rms(1), "NLTV above NLTI at 340 Hz, 509 N·m: {} vs {}", rms(0), rms(1));
    let csv = std::fs::read_to_string(d.join("sweep.csv")).expect("csv");
    assert!(csv.lines().next().is_some_and(|h| h.ends_with(",model")));
    assert_eq!(csv.lines().filter(|l| l.ends_with(",nltv")).count(), 3);

    let d = tmp("spectrum");
    let o = Command::new(bin)
        .args(["spectrum", "--torque", "226", "--mesh-hz", "580", "--output", "dte", "--json", "--out"])
        .arg(&d)
        .output()
        .expect("spectrum");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    let a: Vec<f64> =
        v["orders"].as_array().expect("orders").iter().map(|x| x["amplitude"].as_f64().unwrap_or(0.0)).collect();
    // Fig. 17: at 580 Hz and 226 N·m the 3rd mesh harmonic is strong (3·580 Hz is near mode 9).
    assert!(a[2] > 0.5 * a[0], "3× mesh {} vs 1× {}", a[2], a[0]);
    assert!(d.join("spectrum_order.png").exists() && d.join("spectrum_frequency.svg").exists());

    let d = tmp("waterfall");
    let o = Command::new(bin)
        .args([
            "waterfall",
            "--torque",
            "509",
            "--from-rpm",
            "2000",
            "--to-rpm",
            "6000",
            "--steps",
            "6",
            "--quiet",
            "--out",
        ])
        .arg(&d)
        .output()
        .expect("waterfall");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("waterfall_order.png").exists() && d.join("waterfall.csv").exists());
    for bad in [
        vec!["sweep", "--torque", "113", "--from", "0", "--to", "10", "--step", "1"],
        vec!["spectrum", "--torque", "100"],
        vec!["waterfall", "--torque", "1", "--from-rpm", "1", "--to-rpm", "2", "--output", "x"],
    ] {
        let o = Command::new(bin).args(&bad).output().expect("run");
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}
