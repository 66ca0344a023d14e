//! `hypoid_dynamics tca` as a user runs it: the JSON keys scripts read, the plots and
//! the CSV, and bad `tca.*` parameters named in the error.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hypoid_dynamics"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("tca");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    dir.join(name)
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = bin().arg("tca").arg("--json").args(args).output().expect("run");
    assert!(o.status.success(), "tca failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON document")
}

#[test]
fn tca_json_carries_the_mean_point_and_te() {
    let plots = tmp("plots");
    let csv = tmp("contact.csv");
    let v = json(&["--plot", plots.to_str().expect("utf-8"), "--csv", csv.to_str().expect("utf-8")]);
    for key in [
        "transmission_ratio",
        "unloaded_te_pp_arcsec",
        "spiral_angle_deg",
        "pressure_angle_deg",
        "gear_spiral_angle_deg",
        "lambda1_m",
        "lambda2_m",
    ] {
        assert!(v[key].as_f64().is_some_and(f64::is_finite), "`{key}`: {}", v[key]);
    }
    let ratio = v["transmission_ratio"].as_f64().unwrap_or(f64::NAN);
    assert!((ratio - 4.3).abs() < 1e-9 * 4.3, "cycle-mean ratio {ratio}");
    let spiral = v["spiral_angle_deg"].as_f64().unwrap_or(f64::NAN);
    let pressure = v["pressure_angle_deg"].as_f64().unwrap_or(f64::NAN);
    assert!((30.0..60.0).contains(&spiral) && (10.0..30.0).contains(&pressure), "{spiral} {pressure}");
    assert_eq!(v["failures_inside"].as_u64(), Some(0));
    // The default pinion is the synthesized one: its local design met, no edge contact,
    // TE about the predesigned 8 arcsec (the synthesis fixes TE″ at the mean point only).
    assert_eq!(v["pinion_variant"].as_str(), Some("synthesized"));
    assert!(v["synthesis"]["scaled_residual"].as_f64().is_some_and(|r| r < 1e-6), "{}", v["synthesis"]);
    assert_eq!(v["synthesis"]["derived"].as_array().map(Vec::len), Some(5));
    assert_eq!(v["edge_contact_positions"].as_u64(), Some(0));
    let te = v["unloaded_te_pp_arcsec"].as_f64().unwrap_or(f64::NAN);
    assert!((te - 8.0).abs() < 2.0, "TE p-p {te} arcsec against the predesigned 8");
    let angle = v["path_angle_deg"].as_f64().unwrap_or(f64::NAN);
    assert!((10.0..35.0).contains(&angle), "path at {angle}° is not the rising diagonal");
    // λ2/λ1 = z2/z1 where the pair's TE is flat (n·v12 = 0): the tilted formate pinion.
    let t = json(&["-p", "tca.pinion_variant:=tilted_formate"]);
    let (l1, l2) = (t["lambda1_m"].as_f64().unwrap_or(0.0), t["lambda2_m"].as_f64().unwrap_or(0.0));
    assert!((l2 / l1 - 4.3).abs() < 1e-6, "λ2/λ1 = {}", l2 / l1);
    for stem in ["tca_te", "tca_gear_tooth", "tca_pinion_tooth"] {
        assert!(plots.join(format!("{stem}.png")).exists() && plots.join(format!("{stem}.svg")).exists(), "{stem}");
    }
    let text = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(text.lines().filter(|l| !l.starts_with('#')).count(), 1 + 401, "header + 2 cycles × 200 + 1 rows");
}

#[test]
fn tca_coast_side_is_synthesized_and_meshes() {
    let v = json(&["-p", "tca.flank:=coast"]);
    assert_eq!(v["flank"].as_str(), Some("coast"));
    assert_eq!(v["edge_contact_positions"].as_u64(), Some(0));
    assert_eq!(v["analysed_flank_is_forward_drive"].as_bool(), Some(false));
    let ratio = v["transmission_ratio"].as_f64().unwrap_or(f64::NAN);
    assert!((ratio - 4.3).abs() < 1e-9 * 4.3, "cycle-mean ratio {ratio}");
    let te = v["unloaded_te_pp_arcsec"].as_f64().unwrap_or(f64::NAN);
    assert!((te - 8.0).abs() < 2.0, "coast TE p-p {te}");
    assert_eq!(v["synthesis"]["derived"].as_array().map(Vec::len), Some(7));
}

#[test]
fn tca_conjugate_variant_has_no_te() {
    let v = json(&["-p", "tca.pinion_variant:=conjugate"]);
    let te = v["unloaded_te_pp_arcsec"].as_f64().unwrap_or(f64::NAN);
    assert!(te < 0.1, "conjugate TE {te} arcsec");
}

#[test]
fn tca_bad_parameters_name_the_key() {
    for (key, value, needle) in [
        ("tca.pinion_variant", "helixform", "expected conjugate"),
        ("tca.flank", "both", "expected drive or coast"),
        ("tca.elastic_approach", "-1", "must be > 0"),
        ("tca.gear.blade_angle", "2.0", "must be in"),
        ("tca.synthesis.mean_height", "0.02", "must be below the whole depth"),
        ("tca.synthesis.path_angle", "2.0", "must be in"),
        ("tca.synthesis.te_amplitude", "0", "must be > 0"),
        ("tca.synthesis.coast_path_angle", "-3", "must be in"),
    ] {
        let o = bin().args(["tca", "-p", &format!("{key}:={value}")]).output().expect("run");
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{key}: {e}");
        assert!(e.contains(key) && e.contains(needle) && !e.contains("panicked"), "{key}: {e}");
    }
}

/// `gear_set.pinion_spiral_angle` and `pressure_angle` are [TCA]: what the surfaces give
/// at the blank's mean point (mean section, pitch height), where the `tilted_formate`
/// pinion touches the gear.
#[test]
fn gear_set_angles_are_what_tca_gives_at_the_pitch_height() {
    let p = hypoid_config::default_params().expect("default params");
    let v = json(&["-p", "tca.pinion_variant:=tilted_formate"]);
    let spiral = v["spiral_angle_deg"].as_f64().unwrap_or(f64::NAN).to_radians();
    let pressure = v["pressure_angle_deg"].as_f64().unwrap_or(f64::NAN).to_radians();
    // The params carry 7 decimals of a radian.
    assert!((p.blank.pinion_spiral_angle - spiral).abs() < 1e-7, "{} vs tca {spiral}", p.blank.pinion_spiral_angle);
    assert!((p.blank.pressure_angle - pressure).abs() < 1e-7, "{} vs tca {pressure}", p.blank.pressure_angle);
}
