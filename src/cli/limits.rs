//! Up-front checks of the offline subcommands' arguments: every number is checked
//! before any work starts (exit 2, the message names the argument and the limit).
//!
//! Physical limits are the node's command limits, read from the same parameters
//! (`limits.max_speed`, `limits.max_torque`, `limits.max_acceleration`, from the params
//! file and `-p name:=value`), so a value the node would reject is rejected here too and
//! raised the same way. Work limits bound what one command may allocate or compute, so
//! no argument can ask for terabytes or hours: they are the constants below.

use std::path::Path;

use super::CliError;
use hypoid_config::{ParamMap, Reader};
use hypoid_node::node_params::Limits;

/// Steps of one sweep branch.
pub const MAX_SWEEP_POINTS: usize = 10_000;
/// Model time one command may simulate, s: about 2–6 minutes of one core at the
/// 20–60× real time `bench` measures (sweeps show progress bars on a terminal).
pub const MAX_MODEL_SECONDS: f64 = 7200.0;
/// Mesh cycles one spectrum records (128 samples each, about 16 kB per cycle).
pub const MAX_SPECTRUM_CYCLES: usize = 4096;
/// Speeds of one waterfall.
pub const MAX_WATERFALL_STEPS: usize = 1000;
/// Samples `simulate` writes (CSV rows or waveform samples): about 1.5 GB of CSV.
pub const MAX_OUTPUT_SAMPLES: f64 = 1.0e7;
/// Output sample rate, Hz (the node's bound on `sample_rate_hz`).
pub const MAX_SAMPLE_RATE_HZ: f64 = 1.0e6;
/// Playback rates of `replay` (a slower rate would take days for a short bag).
pub const REPLAY_RATES: (f64, f64) = (1e-3, 1e6);
/// Timed runs of `bench` per case.
pub const MAX_BENCH_REPEAT: usize = 1000;

fn usage(msg: String) -> CliError {
    CliError::usage(msg)
}

/// A number for a message: up to 6 significant digits, an exponent when far from 1.
pub fn g(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e7).contains(&a) {
        let digits = (5 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            _ => s,
        }
    }
}

/// A finite number.
pub fn finite(name: &str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(usage(format!("{name} must be a finite number, got {}", g(v))))
    }
}

/// A finite number > 0.
pub fn positive(name: &str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(usage(format!("{name} must be a finite number > 0, got {}", g(v))))
    }
}

/// A finite number ≥ 0.
pub fn non_negative(name: &str, v: f64) -> Result<f64, CliError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(usage(format!("{name} must be a finite number ≥ 0, got {}", g(v))))
    }
}

/// A finite number in [lo, hi].
pub fn within(name: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, CliError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(usage(format!("{name} must be in {}–{}{unit}, got {}{unit}", g(lo), g(hi), g(v))))
    }
}

/// An output sample rate (Hz): > 0 and at most [`MAX_SAMPLE_RATE_HZ`].
pub fn sample_rate(name: &str, v: f64) -> Result<f64, CliError> {
    positive(name, v)?;
    if v > MAX_SAMPLE_RATE_HZ {
        return Err(usage(format!("{name} {} Hz is above the limit of {} Hz", g(v), g(MAX_SAMPLE_RATE_HZ))));
    }
    Ok(v)
}

/// An integer in [lo, hi]; `what` names the limit.
pub fn count(name: &str, v: usize, lo: usize, hi: usize, what: &str) -> Result<usize, CliError> {
    if v >= lo && v <= hi {
        Ok(v)
    } else if v < lo {
        Err(usage(format!("{name} must be ≥ {lo}, got {v}")))
    } else {
        Err(usage(format!("{name} {v} is above the limit of {hi} ({what})")))
    }
}

/// Environment variable that lowers (never raises) the work limit, e.g. for tests.
pub const WORK_LIMIT_ENV: &str = "HYPOID_DYNAMICS_MAX_MODEL_SECONDS";

/// The work limit, s of model time: [`MAX_MODEL_SECONDS`], or less when
/// `HYPOID_DYNAMICS_MAX_MODEL_SECONDS` gives a smaller positive number.
pub fn max_model_seconds() -> f64 {
    std::env::var(WORK_LIMIT_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .map_or(MAX_MODEL_SECONDS, |v| v.min(MAX_MODEL_SECONDS))
}

/// The model time a command would simulate, against the work limit; `how` says what to
/// change.
pub fn work(what: &str, model_seconds: f64, how: &str) -> Result<(), CliError> {
    let max = max_model_seconds();
    if model_seconds.is_finite() && model_seconds <= max {
        Ok(())
    } else {
        Err(usage(format!(
            "{what} would simulate {} s of model time, above the work limit of {} s per command: {how}",
            g(model_seconds),
            g(max)
        )))
    }
}

/// `--out FILE`: its extension must be one of `exts` (what is written in each).
pub fn out_extension(name: &str, path: &Path, exts: &[(&str, &str)]) -> Result<(), CliError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if exts.iter().any(|(e, _)| e.eq_ignore_ascii_case(ext)) {
        return Ok(());
    }
    let known: Vec<String> = exts.iter().map(|(e, what)| format!(".{e} ({what})")).collect();
    Err(usage(format!("{name} {}: unknown file type; give {}", path.display(), known.join(" or "))))
}

/// The same file: equal paths after resolving links, or (both existing) the same device
/// and inode, so hard links count too.
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if let (Ok(x), Ok(y)) = (a.canonicalize(), b.canonicalize()) {
        if x == y {
            return true;
        }
    }
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuse to write `out` over one of the command's inputs (name, path).
pub fn not_an_input(out_name: &str, out: &Path, inputs: &[(String, std::path::PathBuf)]) -> Result<(), CliError> {
    match inputs.iter().find(|(_, i)| same_file(i, out)) {
        Some((name, i)) => Err(usage(format!(
            "{out_name} {} is the input {name} {}: writing it would destroy what is read; give another file",
            out.display(),
            i.display()
        ))),
        None => Ok(()),
    }
}

/// The node's command limits and the gear set's tooth count, to check operating points.
#[derive(Debug, Clone, Copy)]
pub struct OperatingLimits {
    pub limits: Limits,
    /// Pinion teeth (mesh frequency = z1 · speed / 2π).
    z1: f64,
    /// Highest torque level of the mesh parameters, N·m (km and LTE are held beyond it).
    top_level: f64,
    /// Lowest and highest km of the mesh levels, N/m.
    km_levels: (f64, f64),
}

/// `--km` may lie this factor below the softest or above the stiffest mesh level: a far
/// stiffer mesh makes the explicit solver's steps vanishingly small.
pub const KM_FACTOR: f64 = 10.0;

/// `-p limits.x:=v`: how to raise a limit.
fn raise(key: &str, v: f64) -> String {
    let v = if v.abs() >= 10.0 { v.abs().ceil() } else { v.abs() };
    format!("raise it with `-p {key}:={v}` or in a params file (--params)")
}

impl OperatingLimits {
    pub fn of(map: &ParamMap, p: &hypoid_model::params::ModelParams) -> Result<OperatingLimits, CliError> {
        let r = Reader::new(map);
        let limits = Limits {
            max_speed: r.positive("limits.max_speed")?,
            max_torque: r.positive("limits.max_torque")?,
            max_acceleration: r.positive("limits.max_acceleration")?,
        };
        let top_level = p.mesh.levels.iter().map(|l| l.torque.abs()).fold(0.0, f64::max);
        let km_levels =
            p.mesh.levels.iter().fold((f64::INFINITY, 0.0_f64), |(a, b), l| (a.min(l.stiffness), b.max(l.stiffness)));
        Ok(OperatingLimits { limits, z1: p.blank.pinion_teeth as f64, top_level, km_levels })
    }

    /// A pinion torque (N·m): finite, |T| ≤ `limits.max_torque`; `loaded`: ≠ 0 (the
    /// steady-state analyses are about a loaded flank).
    pub fn torque(&self, name: &str, t: f64, loaded: bool) -> Result<f64, CliError> {
        finite(name, t)?;
        let max = self.limits.max_torque;
        if t.abs() > max {
            return Err(usage(format!(
                "{name} {} N·m: |torque| must be ≤ limits.max_torque = {max} N·m; {}",
                g(t),
                raise("limits.max_torque", t)
            )));
        }
        if loaded && t == 0.0 {
            return Err(usage(format!(
                "{name} 0 N·m: this analysis needs a loaded flank, give a drive (> 0) or coast (< 0) torque; at 0 N·m the \
                 teeth are free in the backlash (`simulate` runs it)"
            )));
        }
        if t.abs() > self.top_level {
            eprintln!(
                "hypoid_dynamics: note: {name} {} N·m is beyond the highest mesh level ({} N·m): km and LTE are held \
                 at that level",
                g(t),
                self.top_level
            );
        }
        Ok(t)
    }

    /// A pinion speed (rad/s): finite, |ω| ≤ `limits.max_speed`.
    pub fn speed(&self, name: &str, w: f64) -> Result<f64, CliError> {
        finite(name, w)?;
        let max = self.limits.max_speed;
        if w.abs() > max {
            return Err(usage(format!(
                "{name}: pinion speed {} rad/s ({} rpm): |speed| must be ≤ limits.max_speed = {max} rad/s ({:.0} rpm); {}",
                g(w),
                g(w * 60.0 / std::f64::consts::TAU),
                max * 60.0 / std::f64::consts::TAU,
                raise("limits.max_speed", w)
            )));
        }
        Ok(w)
    }

    /// Pinion speed (rad/s) of a mesh frequency (Hz).
    pub fn speed_of(&self, mesh_hz: f64) -> f64 {
        std::f64::consts::TAU * mesh_hz / self.z1
    }

    /// Mesh frequency (Hz) of a pinion speed (rad/s).
    pub fn mesh_hz_of(&self, speed: f64) -> f64 {
        self.z1 * speed / std::f64::consts::TAU
    }

    /// A mesh frequency (Hz): > 0, its pinion speed within `limits.max_speed`.
    pub fn mesh_hz(&self, name: &str, f: f64) -> Result<f64, CliError> {
        positive(name, f)?;
        let w = self.speed_of(f);
        let max = self.limits.max_speed;
        if w > max {
            return Err(usage(format!(
                "{name} {} Hz: that mesh frequency is a pinion speed of {} rad/s, above limits.max_speed = {max} \
                 rad/s (mesh frequencies up to {:.1} Hz); {}",
                g(f),
                g(w),
                self.mesh_hz_of(max),
                raise("limits.max_speed", w)
            )));
        }
        Ok(f)
    }

    /// A pinion speed in rpm: > 0 and within `limits.max_speed`.
    pub fn rpm(&self, name: &str, rpm: f64) -> Result<f64, CliError> {
        positive(name, rpm)?;
        self.speed(name, rpm * std::f64::consts::TAU / 60.0)?;
        Ok(rpm)
    }

    /// A constant mesh stiffness (N/m) within [`KM_FACTOR`] of the params' levels.
    pub fn km(&self, name: &str, k: f64) -> Result<f64, CliError> {
        let (lo, hi) = (self.km_levels.0 / KM_FACTOR, self.km_levels.1 * KM_FACTOR);
        if k.is_finite() && k >= lo && k <= hi {
            return Ok(k);
        }
        Err(usage(format!(
            "{name} must be in {}–{} N/m ({KM_FACTOR}× below the softest to {KM_FACTOR}× above the stiffest \
             mesh.levels stiffness), got {} N/m",
            g(lo),
            g(hi),
            g(k)
        )))
    }

    /// A speed ramp's acceleration (rad/s²) within `limits.max_acceleration`.
    pub fn acceleration(&self, what: &str, a: f64) -> Result<f64, CliError> {
        let max = self.limits.max_acceleration;
        if !(a.is_finite() && a.abs() <= max) {
            return Err(usage(format!(
                "{what}: {} rad/s², above limits.max_acceleration = {max} rad/s²; lengthen --duration or {}",
                g(a),
                raise("limits.max_acceleration", a)
            )));
        }
        Ok(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> OperatingLimits {
        let map = hypoid_config::default_map();
        OperatingLimits::of(&map, &hypoid_config::model_params(&map).expect("params")).expect("limits")
    }

    #[test]
    fn limits_come_from_the_parameters() {
        let mut map = hypoid_config::default_map();
        let l = lim();
        assert!(l.torque("--torque", 1000.0, true).is_ok() && l.torque("--torque", -1000.0, true).is_ok());
        let e = l.torque("--torque", 1000.5, true).unwrap_err();
        assert!(e.code == 2 && e.message.contains("limits.max_torque = 1000"), "{}", e.message);
        assert!(l.torque("--torque", 0.0, true).is_err() && l.torque("--torque", 0.0, false).is_ok());
        map.insert("limits.max_torque".into(), hypoid_config::ParamValue::Double(2000.0));
        let l2 = OperatingLimits::of(&map, &hypoid_config::model_params(&map).expect("params")).expect("limits");
        assert!(l2.torque("--torque", 1500.0, true).is_ok());
        // 1000 rad/s at 10 teeth: 1591.5 Hz.
        assert!(l.mesh_hz("--to", 1591.0).is_ok());
        let e = l.mesh_hz("--to", 1592.0).unwrap_err().message;
        assert!(e.contains("limits.max_speed = 1000") && e.contains("1591.5 Hz"), "{e}");
        for bad in [f64::NAN, f64::INFINITY, -1.0, 0.0] {
            assert!(l.mesh_hz("--from", bad).is_err(), "{bad}");
        }
        assert!(l.acceleration("ramp", 999.0).is_ok() && l.acceleration("ramp", 1001.0).is_err());
    }

    #[test]
    fn same_file_sees_through_paths_and_links() {
        let dir = std::env::temp_dir().join(format!("hd_same_file_{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).expect("dir");
        let a = dir.join("a.mcap");
        std::fs::write(&a, b"x").expect("write");
        let _ = std::fs::remove_file(dir.join("link.mcap"));
        let _ = std::fs::remove_file(dir.join("hard.mcap"));
        std::os::unix::fs::symlink(&a, dir.join("link.mcap")).expect("symlink");
        std::fs::hard_link(&a, dir.join("hard.mcap")).expect("hard link");
        for b in [dir.join("sub/../a.mcap"), dir.join("link.mcap"), dir.join("hard.mcap")] {
            assert!(same_file(&a, &b), "{}", b.display());
        }
        std::fs::write(dir.join("b.mcap"), b"x").expect("write");
        for b in [dir.join("b.mcap"), dir.join("missing.mcap")] {
            assert!(!same_file(&a, &b), "{}", b.display());
        }
        let e = not_an_input("--out", &dir.join("link.mcap"), &[("BAG".into(), a.clone())]).unwrap_err();
        assert!(e.code == 2 && e.message.contains("is the input BAG"), "{}", e.message);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn message_numbers_are_short() {
        let cases = [
            (1e-9, "1e-9"),
            (104719755.11965977, "1.0472e8"),
            (8000.0, "8000"),
            (1256.6370614359173, "1256.64"),
            (-0.5, "-0.5"),
            (f64::NAN, "NaN"),
            (0.0, "0"),
        ];
        for (v, want) in cases {
            assert_eq!(g(v), want, "{v}");
        }
    }

    #[test]
    fn number_checks_name_the_argument() {
        assert!(count("--cycles", 5000, 4, MAX_SPECTRUM_CYCLES, "x").unwrap_err().message.contains("4096"));
        assert!(work("w", f64::NAN, "h").is_err() && work("w", 1.0, "h").is_ok());
        assert!(within("--rate", 1e-9, 1e-3, 1e6, "").unwrap_err().message.starts_with("--rate"));
        assert!(out_extension("--out", Path::new("x.txt"), &[("csv", "CSV")]).is_err());
        assert!(out_extension("--out", Path::new("x.CSV"), &[("csv", "CSV")]).is_ok());
    }
}
